"""Tests for the experiment runner, the plots and tables, and LSTD (scripts/reproduce.py, plot_results.py, lstd.py)."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"
sys.path.insert(0, str(SCRIPTS))

import experiments  # noqa: E402
import lstd  # noqa: E402
import plot_results  # noqa: E402
import reproduce  # noqa: E402

TINY = ("B-spline o2 s1 (4)", "tiles 4")


def tiny_grid() -> list[experiments.Config]:
    """MountainCar-v0, two fixed bases of table 3.4, two episodes."""
    return reproduce.select("ch3", ["MountainCar-v0"], list(TINY), episodes=2)


def read_all(results: Path) -> pd.DataFrame:
    return pd.concat([pd.read_csv(p) for p in sorted(results.rglob("*.csv"))], ignore_index=True)


@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    results = tmp_path_factory.mktemp("results")
    ran, skipped = reproduce.run_all(tiny_grid(), runs=2, results=results, workers=2, progress=False)
    assert (ran, skipped) == (4, 0)
    return results


def test_grids_cover_the_thesis_experiments() -> None:
    """Table 3.4's 19 bases on the five domains; 6/24/20 adaptive configs; car at 3 scales x 2; 10 sweep dims."""
    counts = {e: len(experiments.grid(e)) for e in experiments.EXPERIMENTS}
    assert counts == {"ch3": 19 * 5, "ch5": 6 * 5, "ch6": 8 * 5, "ch7": 4 * 5, "car": 6, "scaling": 10}
    sweep = experiments.grid("scaling")
    assert [c.protocol.env_kwargs["n_lanes"] + 1 for c in sweep] == list(range(10, 101, 10))
    assert all(c.protocol.episodes == 20 and c.protocol.max_episode_steps == 1000 for c in sweep)
    assert all(c.protocol.episodes == 100 and c.protocol.adaptive_episodes == 20 for c in experiments.grid("ch7"))
    assert all(c.algorithm_kwargs["trace_decay"] == 0.9 for c in experiments.grid("ch5"))
    grouped = [label for labels in experiments.CH3_GROUPS.values() for label in labels]
    assert sorted(grouped) == sorted(experiments.CH3_BASES)
    with pytest.raises(ValueError, match="valid"):
        experiments.grid("ch4")


def test_tile_bases_start_with_2j_plus_2_tiles_per_dimension() -> None:
    """Section 5.4: at scale j every tile basis has 2^j + 2 tiles per dimension -- fixed (16 = 4^2, 36 = 6^2 on a
    2-D domain), AWR (the full tensor product, 16) and IBFDD (the 2 x 4 or 2 x 6 one-dimensional atoms)."""
    from sb3_mawb.adaptation.factory import make_adaptive_basis

    configs = {c.label: c.extractor_kwargs for c in experiments.grid("ch5") + experiments.grid("ch6")}
    sizes = {}
    for label in ("tiles AWR s1", "IBFDD tiles s1", "IBFDD tiles s2"):
        kwargs = {k: v for k, v in configs[label].items() if k != "basis"}
        sizes[label] = make_adaptive_basis(2, configs[label]["basis"], **kwargs).n_basis
    assert sizes == {"tiles AWR s1": 16, "IBFDD tiles s1": 8, "IBFDD tiles s2": 12}
    assert configs["tiles fixed s1"]["n_tiles"] == 4 and configs["tiles fixed s2"]["n_tiles"] == 6
    assert configs["IFDD s1"]["n_tiles"] == 4 and configs["IFDD+ s2"]["n_tiles"] == 6


def test_files_columns_and_values(tiny_results: Path) -> None:
    files = sorted(tiny_results.rglob("*.csv"))
    assert len(files) == 4
    df = read_all(tiny_results)
    assert list(df.columns) == list(reproduce.COLUMNS)
    assert len(df) == 2 * 2 * 2
    assert set(df["config"]) == set(TINY)
    assert sorted(df.groupby(["config", "seed"])["episode"].apply(list).tolist()) == [[0, 1]] * 4
    # MountainCar-v0: reward -1 per step, so the return is minus the length, capped at 200 by registration
    assert (df["return"] == -df["length"]).all()
    assert ((df["return"] <= 0) & (df["return"] >= -200)).all()
    # both bases have 4 x 4 = 16 functions on the 2-D domain
    assert (df["n_basis"] == 16).all()
    assert (df.groupby(["config", "seed"])["wall_time"].diff().dropna() > 0).all()


def test_resumable_skips_and_leaves_files_identical(tiny_results: Path) -> None:
    before = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in tiny_results.rglob("*.csv")}
    ran, skipped = reproduce.run_all(tiny_grid(), runs=2, results=tiny_results, workers=2, progress=False)
    assert (ran, skipped) == (0, 4)
    after = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in tiny_results.rglob("*.csv")}
    assert after == before
    assert not list(tiny_results.rglob("*.tmp"))


def test_same_seed_same_returns(tiny_results: Path, tmp_path: Path) -> None:
    config = tiny_grid()[0]
    reproduce.run_task(config, 1, str(tmp_path))
    again = pd.read_csv(reproduce.task_path(tmp_path, config, 1))
    first = pd.read_csv(reproduce.task_path(tiny_results, config, 1))
    cols = ["episode", "return", "length", "n_basis"]
    pd.testing.assert_frame_equal(again[cols], first[cols])
    # seeds depend on the configuration and the index, deterministically
    assert reproduce.task_seed(config, 1) == reproduce.task_seed(tiny_grid()[0], 1)
    assert len({reproduce.task_seed(c, i) for c in tiny_grid() for i in range(2)}) == 4


def test_adaptive_basis_frozen_after_its_phase(tmp_path: Path) -> None:
    """MAWB on Mountain Car: the basis grows in the 3 adaptive episodes and keeps its size in the 3 frozen ones."""
    base = reproduce.select("ch7", ["MountainCar-v0"], ["MAWB s1"])[0]
    config = experiments.Config(
        base.experiment, base.domain, base.label, base.algorithm_kwargs, base.extractor_kwargs,
        experiments.Protocol(episodes=6, adaptive_episodes=3),
    )  # fmt: skip
    df = pd.read_csv(reproduce.run_task(config, 0, str(tmp_path)))
    sizes = df["n_basis"].tolist()
    assert len(sizes) == 6
    assert sizes[2] > 8  # the initial MAWB s1 basis: 4 order-2 B-splines per dimension, not combined
    assert sizes[2:] == [sizes[2]] * 4


def test_select_rejects_unknown_names() -> None:
    with pytest.raises(ValueError, match="no domain"):
        reproduce.select("ch3", ["CartPole-v1"])
    with pytest.raises(ValueError, match="no config"):
        reproduce.select("ch3", ["MountainCar-v0"], ["B-spline o9"])


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed (pip install '.[ray]')")
def test_ray_backend_matches_local(tiny_results: Path, tmp_path: Path) -> None:
    import ray

    start = time.perf_counter()
    try:
        ran, skipped = reproduce.run_all(
            tiny_grid(), runs=2, results=tmp_path, workers=2, backend="ray", progress=False
        )
    finally:
        ray.shutdown()
    assert (ran, skipped) == (4, 0)
    cols = ["config", "seed", "episode", "return", "length", "n_basis"]
    local = read_all(tiny_results).sort_values(cols).reset_index(drop=True)
    remote = read_all(tmp_path).sort_values(cols).reset_index(drop=True)
    pd.testing.assert_frame_equal(remote[cols], local[cols])
    assert time.perf_counter() - start < 300


def test_plot_results_figures_and_tables(tiny_results: Path, tmp_path: Path) -> None:
    out = tmp_path / "img"
    tables = tmp_path / "tables.md"
    plot_results.main(["--results", str(tiny_results), "--out", str(out), "--tables", str(tables), "--last", "2"])
    assert [p.name for p in out.glob("*.png")] == ["ch3_MountainCar-v0_4_per_dimension_returns.png"]
    assert (out / "ch3_MountainCar-v0_4_per_dimension_returns.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = tables.read_text()
    df = read_all(tiny_results)
    per_run = df[df["config"] == "tiles 4"].groupby("seed")["return"].mean()
    expected = f"{per_run.mean():.1f} ± {per_run.std(ddof=1) / np.sqrt(2):.1f} (2)"
    assert f"| tiles 4 | {expected} |" in text


def test_verdict_and_scaling_fit() -> None:
    better, diff, se = plot_results.verdict(np.array([-100.0, -102.0]), np.array([-150.0, -148.0]))
    assert better == "better" and diff == pytest.approx(48.0) and se == pytest.approx(np.sqrt(2 * 2 / 2))
    assert plot_results.verdict(np.array([1.0, 3.0]), np.array([2.0, 2.5]))[0] == "inconclusive"
    # time = 0.5 D^2 exactly -> exponent 2
    rows = [
        ("scaling", "NLaneCar-v0", f"MAWB s0 {d}D", s, 19, -1.0 * d, 10, 5, 0.5 * d**2)
        for d in (10, 20, 40)
        for s in (0, 1)
    ]
    df = pd.DataFrame(rows, columns=reproduce.COLUMNS)
    per, exponent = plot_results.scaling_fit(df)
    assert exponent == pytest.approx(2.0, abs=1e-9)
    assert per["final_return"].tolist() == [-10.0, -20.0, -40.0]


def test_comparison_verdict_names_the_subject_and_sizes_table(tmp_path: Path) -> None:
    # ch7 MAWB s1 vs IBFDD s1 on one domain, 2 seeds x 2 episodes; the last episode counts (--last 1)
    rows = [
        ("ch7", "MountainCar-v0", label, s, e, base + 2.0 * s + e, 200, n + 10 * e, 1.0)
        for label, base, n in (("MAWB s1", -100.0, 40), ("IBFDD s1", -150.0, 20))
        for s in (0, 1)
        for e in (0, 1)
    ]
    df = pd.DataFrame(rows, columns=reproduce.COLUMNS)
    table = plot_results.table_comparisons(df, last=1)
    # A = [-99, -97], B = [-149, -147]: difference 50, s.e. sqrt(2/2 + 2/2) = 1.41
    assert "| MAWB vs. IBFDD (s1) | MountainCar-v0 | MAWB better | -98.0 ± 1.0 | -148.0 ± 1.0 | 50.0 ± 1.4 |" in table
    sizes = plot_results.table_sizes(df)
    # the basis size after episode 1: MAWB 50 in both runs, IBFDD 30
    assert "| MAWB s1 | 50 ± 0 |" in sizes and "| IBFDD s1 | 30 ± 0 |" in sizes
    # two configurations (<= 6): one panel figure for the experiment
    assert [p.name for p in plot_results.plot_panels(df, tmp_path)] == ["ch7_panels.png"]
    assert (tmp_path / "ch7_panels.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lstd_solves_the_ridge_system_and_a_known_chain() -> None:
    rng = np.random.default_rng(0)
    phi = rng.random((50, 6))
    phi_next = rng.random((50, 6))
    r = -rng.random(50)
    res = lstd.lstd(phi, r, phi_next, gamma=0.9, ridge=0.01)
    a = phi.T @ (phi - 0.9 * phi_next)
    np.testing.assert_allclose((a + 0.01 * np.eye(6)) @ res.weights, phi.T @ r, atol=1e-9)
    # a deterministic 5-state chain 0 -> 1 -> ... -> 4 -> end, reward -1, one-hot features: V(i) = -(5 - i)
    eye = np.eye(5)
    chain = lstd.lstd(eye, -np.ones(5), np.vstack([eye[1:], np.zeros(5)]), gamma=1.0, ridge=0.0)
    np.testing.assert_allclose(chain.weights, [-5, -4, -3, -2, -1], atol=1e-12)
    assert chain.td_residual == pytest.approx(0.0, abs=1e-12)


def test_lstd_table_small_sample() -> None:
    table = lstd.lstd_table(["MountainCar-v0"], n_samples=300, chain_length=50)
    assert set(table) == {("MountainCar-v0", label) for label in lstd.LSTD_BASES}
    for res in table.values():
        assert np.isfinite(res.td_residual) and res.td_residual > 0
        assert np.isfinite(res.weights).all() and res.gamma in (1.0, 0.99)
    samples = lstd.collect("MountainCar-v0", n_samples=120, chain_length=50)
    assert samples.states.shape == (120, 2) and (samples.rewards == -1).all()
    assert ((samples.states >= 0) & (samples.states <= 1)).all()
    assert "| MountainCar-v0 |" in lstd.markdown(table, ["MountainCar-v0"])
