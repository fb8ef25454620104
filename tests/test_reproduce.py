"""Experiment grids, runner and report (sb3_mawb.experiments), LSTD, the grid listing, and the scripts reproduce.py
and plot_results."""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sb3_mawb import experiments
from sb3_mawb.experiments import grids, lstd, report, runner, stats
from sb3_mawb.experiments.reproduce import grid_listing

ROOT = Path(__file__).resolve().parent.parent


def load_script(name: str):  # noqa: ANN201 - a module
    """Import ``scripts/<name>.py`` by its path (the scripts are command lines, not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


plot_results = load_script("plot_results")

#: (id, label) of the two fixed bases of table 3.4 the small runs use
TINY_IDS = ("bspline_o2_s1", "tiles_4")
TINY = ("B-spline o2 s1 (4)", "tiles 4")


def tiny_grid() -> list[experiments.Config]:
    """MountainCar-v0, two fixed bases of table 3.4, two episodes."""
    return experiments.select("ch3", ["MountainCar-v0"], list(TINY_IDS), episodes=2)


def read_all(results: Path) -> pd.DataFrame:
    return pd.concat([pd.read_csv(p) for p in sorted(results.rglob("*.csv"))], ignore_index=True)


@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    results = tmp_path_factory.mktemp("results")
    ran, skipped = runner.run_all(tiny_grid(), runs=2, results=results, workers=2, progress=False)
    assert (ran, skipped) == (4, 0)
    return results


def test_grids_cover_the_thesis_experiments() -> None:
    """Table 3.4's 19 bases on the five domains; 6/24/20 adaptive configs; car at 3 scales x 2; 10 sweep dims; the
    per-action/shared comparisons double ch7 and the car; ch7 at half and twice the tuning targets on the three
    small domains; the tuning-free grid has 16 bases."""
    counts = {e: len(experiments.grid(e)) for e in experiments.EXPERIMENTS}
    assert counts == {
        "ch3": 19 * 5, "ch5": 6 * 5, "ch6": 8 * 5, "ch7": 4 * 5, "ch7_half_targets": 4 * 3, "ch7_twice_targets": 4 * 3,
        "ch7_tiles": 4 * 5, "car": 6,
        "ch7_modes": 2 * 4 * 5, "car_modes": 2 * 6, "scaling": 10, "tuning_free": 16 * 5,
        "car_tuning_free": 6, "scaling_tuning_free": 10,
    }  # fmt: skip
    sweep = experiments.grid("scaling")
    assert [c.protocol.env_kwargs["n_lanes"] + 1 for c in sweep] == list(range(10, 101, 10))
    assert all(c.protocol.episodes == 20 and c.protocol.max_episode_steps == 1000 for c in sweep)
    assert all(c.protocol.episodes == 100 and c.protocol.adaptive_episodes == 20 for c in experiments.grid("ch7"))
    assert all(c.algorithm_kwargs["trace_decay"] == 0.9 for c in experiments.grid("ch5"))
    grouped = [label for labels in grids.CH3_GROUPS.values() for label in labels]
    assert sorted(grouped) == sorted(e.label for e in grids.CH3_ENTRIES)
    with pytest.raises(ValueError, match="valid"):
        experiments.grid("ch4")


def test_tile_bases_start_with_2j_plus_2_tiles_per_dimension() -> None:
    """Section 5.4: at scale j every tile basis has 2^j + 2 tiles per dimension -- fixed (16 = 4^2, 36 = 6^2 on a
    2-D domain), AWR (the full tensor product, 16) and IBFDD and MAWB (the 2 x 4 or 2 x 6 one-dimensional atoms)."""
    from sb3_mawb.adaptation.factory import make_adaptive_basis

    grids_ = ("ch5", "ch6", "ch7_tiles")
    configs = {c.label: c.extractor_kwargs for g in grids_ for c in experiments.grid(g)}
    sizes = {}
    labels = ("tiles AWR s1", "IBFDD tiles s1", "IBFDD tiles s2", "MAWB tiles s1", "MAWB tiles s2")
    for label in labels:
        kwargs = {k: v for k, v in configs[label].items() if k != "basis"}
        sizes[label] = make_adaptive_basis(2, configs[label]["basis"], **kwargs).n_basis
    assert sizes == dict(zip(labels, (16, 8, 12, 8, 12), strict=True))
    # the labels' last domain: tile MAWB reuses tile AWR's tuned split tolerance
    assert configs["MAWB tiles s1"]["split_tolerance"] == configs["tiles AWR s1"]["split_tolerance"]
    assert configs["tiles fixed s1"]["n_tiles"] == 4 and configs["tiles fixed s2"]["n_tiles"] == 6
    assert configs["IFDD s1"]["n_tiles"] == 4 and configs["IFDD+ s2"]["n_tiles"] == 6


def test_files_columns_and_values(tiny_results: Path) -> None:
    files = sorted(tiny_results.rglob("*.csv"))
    assert len(files) == 4
    df = read_all(tiny_results)
    assert list(df.columns) == list(runner.COLUMNS)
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
    ran, skipped = runner.run_all(tiny_grid(), runs=2, results=tiny_results, workers=2, progress=False)
    assert (ran, skipped) == (0, 4)
    after = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in tiny_results.rglob("*.csv")}
    assert after == before
    assert not list(tiny_results.rglob("*.tmp"))


def test_same_seed_same_returns(tiny_results: Path, tmp_path: Path) -> None:
    config = tiny_grid()[0]
    runner.run_task(config, 1, str(tmp_path))
    again = pd.read_csv(runner.task_path(tmp_path, config, 1))
    first = pd.read_csv(runner.task_path(tiny_results, config, 1))
    cols = ["episode", "return", "length", "n_basis"]
    pd.testing.assert_frame_equal(again[cols], first[cols])
    # seeds depend on the configuration and the index, deterministically
    assert runner.task_seed(config, 1) == runner.task_seed(tiny_grid()[0], 1)
    assert len({runner.task_seed(c, i) for c in tiny_grid() for i in range(2)}) == 4


def test_adaptive_basis_frozen_after_its_phase(tmp_path: Path) -> None:
    """MAWB on Mountain Car: the basis grows in the 3 adaptive episodes and keeps its size in the 3 frozen ones."""
    base = experiments.select("ch7", ["MountainCar-v0"], ["mawb_s1"])[0]
    config = dataclasses.replace(base, protocol=experiments.Protocol(episodes=6, adaptive_episodes=3))
    df = pd.read_csv(runner.run_task(config, 0, str(tmp_path)))
    sizes = df["n_basis"].tolist()
    assert len(sizes) == 6
    assert sizes[2] > 8  # the initial MAWB s1 basis: 4 order-2 B-splines per dimension, not combined
    assert sizes[2:] == [sizes[2]] * 4


def test_select_rejects_unknown_names() -> None:
    with pytest.raises(ValueError, match="no domain"):
        experiments.select("ch3", ["CartPole-v1"])
    with pytest.raises(ValueError, match=r"no config\(s\) \['B-spline o9'\]; it has \['bspline_o2_s1', "):
        experiments.select("ch3", ["MountainCar-v0"], ["B-spline o9"])


def test_configs_have_plain_unique_ids_and_select_takes_ids_or_labels() -> None:
    for name in experiments.EXPERIMENTS:
        configs = experiments.grid(name)
        assert all(re.fullmatch(r"[a-z0-9_]+", c.id) for c in configs), name
        for domain in {c.domain for c in configs}:
            here = [c for c in configs if c.domain == domain]
            assert len({c.id for c in here}) == len({c.label for c in here}) == len(here)
    by_id = experiments.select("ch6", ["Pinball-v0"], ["ifddplus_s2", "ibfdd_bspline_s1"])
    by_label = experiments.select("ch6", ["Pinball-v0"], ["IFDD+ s2", "IBFDD B-spline s1"])
    assert by_id == by_label
    assert [c.label for c in by_id] == ["IBFDD B-spline s1", "IFDD+ s2"]  # grid order
    tuned = grids.tuned_tolerances()["Pinball-v0"]["ifddplus_s2"]["ifdd_threshold"]
    assert by_id[1].extractor_kwargs == dict(
        basis="ifdd+", family="tiles", n_tiles=6, per_action=True, ifdd_threshold=tuned
    )
    assert [c.id for c in experiments.grid("scaling")] == [f"mawb_s0_{d}d" for d in range(10, 101, 10)]


def test_grid_is_its_data_with_the_domains_tolerances() -> None:
    """NLaneCar-v0 overrides split 5.0 -> 2.0 and conjunction 0.2 -> 1.0 before tuning; the five domains take the
    tuned table's values, chapter 7 those of chapters 5 and 6 (AWR from scale 1, IBFDD at the same scale), the car
    its own MAWB's at each scale; every adaptive basis of the thesis' grids is per action."""
    assert grids.tolerances("NLaneCar-v0") == dict(split_tolerance=2.0, conjunction_tolerance=1.0, ifdd_threshold=1.0)
    car = {c.id: c for c in experiments.grid("car")}
    assert car["mawb_s0"].extractor_kwargs == dict(
        basis="mawb", family="bspline", order=2, scale=0, per_action=True, split_tolerance=2.0,
        conjunction_tolerance=1.0,
    )  # fmt: skip
    table = grids.tuned_tolerances()
    car_s1 = table["NLaneCar-v0"]["mawb_s1"]
    assert car["mawb_s1"].extractor_kwargs["split_tolerance"] == car_s1["split_tolerance"]
    assert car["ibfdd_s1"].extractor_kwargs == dict(
        basis="ibfdd", family="bspline", order=2, scale=1, per_action=True,
        conjunction_tolerance=car_s1["conjunction_tolerance"],
    )  # fmt: skip
    assert car["mawb_s1"].algorithm_kwargs["gamma"] == 0.99
    assert car["mawb_s1"].protocol == experiments.Protocol(100, 20, dict(n_lanes=19))
    assert set(table) == {*grids.DOMAINS, "NLaneCar-v0"}
    acro = table["Acrobot4D-v0"]
    ch7 = {(c.domain, c.id): c for c in experiments.grid("ch7")}
    assert ch7[("Acrobot4D-v0", "mawb_s2")].extractor_kwargs == dict(
        basis="mawb", family="bspline", order=2, scale=2, per_action=True,
        split_tolerance=acro["bspline_awr_s1"]["split_tolerance"],
        conjunction_tolerance=acro["ibfdd_bspline_s2"]["conjunction_tolerance"],
    )  # fmt: skip
    for name in ("ch5", "ch6", "ch7", "ch7_tiles", "scaling"):
        assert all(c.extractor_kwargs.get("per_action", True) for c in experiments.grid(name)), name
    ch6 = {(c.domain, c.id): c.extractor_kwargs for c in experiments.grid("ch6")}
    for (domain, id_), kwargs in ch6.items():
        ((name, value),) = table[domain][id_].items()
        assert kwargs[name] == value
    assert ch7[("Acrobot4D-v0", "mawb_s2")].algorithm_kwargs["gamma"] == 1.0
    # the seed is a function of the label key, as before the ids existed (results files stay resumable)
    assert ch7[("MountainCar-v0", "mawb_s1")].key == "ch7/MountainCar-v0/MAWB s1"


def test_grid_listing_names_every_configuration_id() -> None:
    """What ``scripts/reproduce.py --help`` lists below its options."""
    text = grid_listing()
    listing = " ".join(text.split())  # the listing is wrapped
    for c in experiments.grid("ch3") + experiments.grid("ch6") + experiments.grid("scaling"):
        assert f"{c.id} ({c.label})" in listing
    assert "  ch7: mawb_s1 (MAWB s1), ibfdd_s1 (IBFDD s1), mawb_s2 (MAWB s2), ibfdd_s2 (IBFDD s2)\n" in text + "\n"


def test_run_task_records_are_the_seeded_run(tmp_path: Path) -> None:
    """Run 0 of ch3's order-2 scale-1 B-splines on MountainCar-v0, 3 episodes: the records written before the
    runner moved into the package (returns -200, -190, -200; 16 functions)."""
    config = experiments.select("ch3", ["MountainCar-v0"], ["bspline_o2_s1"], episodes=3)[0]
    df = pd.read_csv(runner.run_task(config, 0, str(tmp_path)))
    assert df["return"].tolist() == [-200.0, -190.0, -200.0]
    assert df["length"].tolist() == [200, 190, 200] and (df["n_basis"] == 16).all()


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray is not installed (pip install '.[ray]')")
def test_ray_backend_matches_local(tiny_results: Path, tmp_path: Path) -> None:
    import ray

    try:
        ran, skipped = runner.run_all(tiny_grid(), runs=2, results=tmp_path, workers=2, backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert (ran, skipped) == (4, 0)
    cols = ["config", "seed", "episode", "return", "length", "n_basis"]
    local = read_all(tiny_results).sort_values(cols).reset_index(drop=True)
    remote = read_all(tmp_path).sort_values(cols).reset_index(drop=True)
    pd.testing.assert_frame_equal(remote[cols], local[cols])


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


def test_load_refuses_a_run_found_twice(tiny_results: Path, tmp_path: Path) -> None:
    # the same run in a second folder below the first (a short protocol kept inside the full one's folder)
    shutil.copytree(tiny_results, tmp_path / "results")
    shutil.copytree(tiny_results, tmp_path / "results" / "first2")
    with pytest.raises(ValueError, match="point --results at a folder that holds each run once"):
        report.load(tmp_path / "results")
    assert len(report.load(tmp_path / "results" / "first2")) == len(report.load(tiny_results))


def test_scaling_fit() -> None:
    # time = 0.5 D^2 exactly -> exponent 2
    rows = [
        ("scaling", "NLaneCar-v0", f"MAWB s0 {d}D", s, 19, -1.0 * d, 10, 5, 0.5 * d**2)
        for d in (10, 20, 40)
        for s in (0, 1)
    ]
    df = pd.DataFrame(rows, columns=runner.COLUMNS)
    per, exponent = report.scaling_fit(df)
    assert exponent == pytest.approx(2.0, abs=1e-9)
    assert per["final_return"].tolist() == [-10.0, -20.0, -40.0]


def test_comparison_table_reproduces_its_numbers_from_fixed_records(tmp_path: Path) -> None:
    # ch7 MAWB vs IBFDD at scales 1 and 2 on one domain, 4 seeds x 2 episodes; the last episode counts (--last 1)
    finals = {
        "MAWB s1": [-99.0, -97.0, -95.0, -93.0],  # mean -96, s^2 = 20/3
        "IBFDD s1": [-150.0, -148.0, -140.0, -146.0],  # mean -146, s^2 = 56/3
        "MAWB s2": [-120.0, -110.0, -130.0, -100.0],  # mean -115, s^2 = 500/3
        "IBFDD s2": [-118.0, -112.0, -125.0, -115.0],  # mean -117.5, s^2 = 94/3
    }
    rows = [
        ("ch7", "MountainCar-v0", label, s, e, value - 10.0 * (1 - e), 200, 40 + 10 * e, 1.0)
        for label, values in finals.items()
        for s, value in enumerate(values)
        for e in (0, 1)
    ]
    df = pd.DataFrame(rows, columns=runner.COLUMNS)
    table = report.table_comparisons(df, last=1)
    # s1: difference 50, s.e. sqrt((20/3 + 56/3) / 4) = sqrt(19/3) = 2.517, t = 19.87; Welch-Satterthwaite
    # df = (19/3)^2 / ((5/3)^2 / 3 + (14/3)^2 / 3) = 4.89
    s1 = stats.welch(np.array(finals["MAWB s1"]), np.array(finals["IBFDD s1"]))
    assert s1.se == pytest.approx(np.sqrt(19 / 3)) and s1.df == pytest.approx((19 / 3) ** 2 / ((25 + 196) / 27))
    s2 = stats.welch(np.array(finals["MAWB s2"]), np.array(finals["IBFDD s2"]))
    # Holm over the family of 2: the smaller p-value doubled, the larger kept (if not below the doubled one)
    assert s1.p_value < s2.p_value and 2 * s1.p_value < s2.p_value
    # P(MAWB s1 > IBFDD s1) = 1 (every run better); at s2, 9 of 16 pairs are wins and none ties: 9/16
    assert stats.probability_of_improvement(np.array(finals["MAWB s2"]), np.array(finals["IBFDD s2"]))[0] == 9 / 16
    poi_1 = stats.probability_of_improvement(np.array(finals["MAWB s1"]), np.array(finals["IBFDD s1"]))
    poi_2 = stats.probability_of_improvement(np.array(finals["MAWB s2"]), np.array(finals["IBFDD s2"]))
    assert (
        f"| MAWB vs. IBFDD (s1) | MountainCar-v0 | MAWB better | -96.0 ± 1.3 (4) | -146.0 ± 2.2 (4) | "
        f"50.0 [{s1.low:.1f}, {s1.high:.1f}] | 19.87 ({s1.df:.1f}) | {s1.p_value:.1e} | {2 * s1.p_value:.1e} | "
        f"1.00 [1.00, 1.00] |" in table
    )
    assert poi_1 == (1.0, 1.0, 1.0)
    assert (
        f"| MAWB vs. IBFDD (s2) | MountainCar-v0 | inconclusive | -115.0 ± 6.5 (4) | -117.5 ± 2.8 (4) | "
        f"2.5 [{s2.low:.1f}, {s2.high:.1f}] | {s2.statistic:.2f} ({s2.df:.1f}) | {s2.p_value:.3f} | "
        f"{s2.p_value:.3f} | 0.56 [{poi_2[1]:.2f}, {poi_2[2]:.2f}] |" in table
    )
    assert "Holm over the 2 comparisons at 0.05" in table
    # the IQM of 4 runs is the mean of the middle 2: MAWB s1 (-97 + -95) / 2
    assert "| MAWB s1 | -96.0 [" in report.table_iqm(df, last=1)
    sizes = report.table_sizes(df)
    # the basis size after episode 1: 50 in every run
    assert "| MAWB s1 | 50 ± 0 (4) |" in sizes and "| IBFDD s2 | 50 ± 0 (4) |" in sizes
    # four configurations (<= 6): one panel figure for the experiment; one IQM figure
    assert [p.name for p in report.plot_panels(df, tmp_path)] == ["ch7_panels.png"]
    assert (tmp_path / "ch7_panels.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in report.plot_iqm(df, tmp_path, last=1)] == ["ch7_iqm.png"]


def test_targets_table_reproduces_its_numbers_from_fixed_records() -> None:
    # ch7 at half, the rule's and twice the targets on one domain, 3 seeds x 2 episodes; the last episode counts
    finals = {  # (experiment, label): final returns; each target shifts MAWB s1 up by 10 and IBFDD s2 down by 5
        (experiment, label): [base + shift * k + 2.0 * s for s in range(3)]
        for k, experiment in enumerate(("ch7_half_targets", "ch7", "ch7_twice_targets"))
        for label, base, shift in (("MAWB s1", -120.0, 10.0), ("IBFDD s1", -130.0, 0.0),
                                   ("MAWB s2", -110.0, 0.0), ("IBFDD s2", -100.0, -5.0))
    }  # fmt: skip
    rows = [
        (experiment, "MountainCar-v0", label, s, e, value - 10.0 * (1 - e), 200, 30 + 10 * e + s, 1.0)
        for (experiment, label), values in finals.items()
        for s, value in enumerate(values)
        for e in (0, 1)
    ]
    table = report.table_targets(pd.DataFrame(rows, columns=runner.COLUMNS), last=1)
    lines = table.splitlines()
    # 2 comparisons x 3 targets, by comparison then target, smallest target first
    assert [line.split(" | ")[2] for line in lines[4:10]] == ["x0.5", "x1", "x2"] * 2
    # s1 at x2: MAWB -100, -98, -96 against IBFDD -130, -128, -126: +30, both s^2 = 4, s.e. sqrt(8 / 3), df 4;
    # Holm over the target's 2: p doubled, as it is the smaller (s2 at x2: -110 ... against -110 ...: 0, p = 1)
    s1 = stats.welch(
        np.array(finals[("ch7_twice_targets", "MAWB s1")]), np.array(finals[("ch7_twice_targets", "IBFDD s1")])
    )
    assert s1.diff == 30.0 and s1.se == pytest.approx(np.sqrt(8 / 3)) and s1.df == pytest.approx(4.0)
    assert lines[6] == (
        f"| MAWB vs. IBFDD (s1) | MountainCar-v0 | x2 | MAWB better | -98.0 ± 1.2 (3) | -128.0 ± 1.2 (3) | "
        f"30.0 [{s1.low:.1f}, {s1.high:.1f}] | {s1.statistic:.2f} (4.0) | {s1.p_value:.1e} | {2 * s1.p_value:.1e} | "
        "1.00 [1.00, 1.00] |"
    )
    assert lines[9].startswith("| MAWB vs. IBFDD (s2) | MountainCar-v0 | x2 | inconclusive | -108.0 ± 1.2 (3) | ")
    assert "| 0.0 [" in lines[9] and "| 0.00 (4.0) | 1.000 | 1.000 |" in lines[9]
    # then the configurations in the grid's order: each target's tolerances (the grids') and final sizes 40, 41, 42
    sizes = lines[lines.index("| domain | configuration | x0.5: tolerances, functions at the end | x1 | x2 |") + 2 :]
    assert [line.split(" | ")[1] for line in sizes] == ["MAWB s1", "IBFDD s1", "MAWB s2", "IBFDD s2"]
    tolerances = [
        " / ".join(f"{kw[k]:g}" for k in ("split_tolerance", "conjunction_tolerance") if k in kw)
        for kw in (experiments.select(e, ["MountainCar-v0"], ["MAWB s1"])[0].extractor_kwargs
                   for e in ("ch7_half_targets", "ch7", "ch7_twice_targets"))
    ]  # fmt: skip
    assert sizes[0] == "| MountainCar-v0 | MAWB s1 | " + " | ".join(f"{t}: 41 ± 1 (3)" for t in tolerances) + " |"
    # no run at another target: no table
    assert report.table_targets(pd.DataFrame([r for r in rows if r[0] == "ch7"], columns=runner.COLUMNS), 1) == ""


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
    # one-hot features represent V exactly, so the least-squares TD system has the same exact solution
    brm = lstd.lstd(eye, -np.ones(5), np.vstack([eye[1:], np.zeros(5)]), gamma=1.0, ridge=0.0, residual="brm")
    np.testing.assert_allclose(brm.weights, [-5, -4, -3, -2, -1], atol=1e-12)
    assert brm.td_residual == pytest.approx(0.0, abs=1e-12) and brm.relative_residual == pytest.approx(0, abs=1e-12)


def test_lstd_zero_and_least_squares_residuals_on_hand_made_samples() -> None:
    """w = 0 leaves ||r||; the least-squares TD system can only do better; a constant feature absorbs a mean."""
    rewards = np.array([-1.0, -5.0, -5.0, -1.0])  # Pinball's step costs: sqrt(1 + 25 + 25 + 1) = sqrt(52)
    phi = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.0]])
    phi_next = np.zeros_like(phi)  # every transition terminal: the TD system is phi w = r
    zero = lstd.lstd(phi, rewards, phi_next, gamma=1.0, residual="zero")
    assert zero.td_residual == pytest.approx(np.sqrt(52.0)) and zero.relative_residual == pytest.approx(1.0)
    assert (zero.weights == 0).all() and zero.residual == "zero"
    brm = lstd.lstd(phi, rewards, phi_next, gamma=1.0, ridge=0.0, residual="brm")
    np.testing.assert_allclose(brm.weights, np.linalg.lstsq(phi, rewards, rcond=None)[0], atol=1e-12)
    assert brm.td_residual < zero.td_residual
    # terminal transitions make LSTD and the least-squares TD system the same normal equations
    td = lstd.lstd(phi, rewards, phi_next, gamma=1.0, ridge=0.0, residual="td")
    np.testing.assert_allclose(td.weights, brm.weights, atol=1e-12)
    # a chain of 3 states, one constant feature, gamma 1: r = 2, 4, 6 with s' = s (phi - phi' = 0) leaves ||r||
    # under every w, and the ridge picks w = 0
    ones = np.ones((3, 1))
    same = lstd.lstd(ones, np.array([2.0, 4.0, 6.0]), ones, gamma=1.0, ridge=0.01, residual="brm")
    assert same.td_residual == pytest.approx(np.sqrt(56.0)) and same.weights == pytest.approx([0.0])
    with pytest.raises(ValueError, match="residual must be one of"):
        lstd.lstd(phi, rewards, phi_next, gamma=1.0, residual="bellman")


def test_lstd_state_action_features_put_each_sample_in_its_action_block() -> None:
    from sb3_mawb.bases import make_fixed_basis

    samples = lstd.collect("MountainCar-v0", n_samples=30, chain_length=10)
    basis = make_fixed_basis(2, **lstd.LSTD_BASES["B-splines"])
    phi_s, next_s = lstd.features(basis, samples, "state")
    phi, phi_next = lstd.features(basis, samples, "state_action")
    assert samples.n_actions == 3 and phi.shape == phi_next.shape == (30, 3 * 36)
    for i, a in enumerate(samples.actions):
        blocks = phi[i].reshape(3, 36)
        np.testing.assert_array_equal(blocks[a], phi_s[i])
        assert not np.delete(blocks, a, axis=0).any()
        # the random policy's expectation over the next action: a third of the state features in every block
        np.testing.assert_allclose(phi_next[i].reshape(3, 36), np.tile(next_s[i] / 3, (3, 1)), atol=1e-15)
    with pytest.raises(ValueError, match="features must be one of"):
        lstd.features(basis, samples, "action")


def test_lstd_table_small_sample() -> None:
    table = lstd.lstd_table(["MountainCar-v0"], n_samples=300, chain_length=50)
    assert set(table) == {("MountainCar-v0", label) for label in lstd.LSTD_BASES}
    for res in table.values():
        assert np.isfinite(res.td_residual) and res.td_residual > 0
        # the least-squares TD system (the default) can only do better than w = 0: ||r|| = sqrt(300)
        assert np.isfinite(res.weights).all() and res.gamma == 1.0 and res.residual == "brm"
        assert res.td_residual <= np.sqrt(300) + 1e-9
    samples = lstd.collect("MountainCar-v0", n_samples=120, chain_length=50)
    assert samples.states.shape == (120, 2) and (samples.rewards == -1).all()
    assert ((samples.states >= 0) & (samples.states <= 1)).all()
    row = " | ".join(f"{table[('MountainCar-v0', label)].td_residual:.2f}" for label in lstd.LSTD_BASES)
    assert lstd.markdown(table, ["MountainCar-v0"]).splitlines()[2] == f"| MountainCar-v0 | {row} |"


def test_plot_results_default_output_is_not_docs(
    tiny_results: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without --out the figures go to results/plots/ (untracked), never into the published docs/img/."""
    monkeypatch.chdir(tmp_path)
    plot_results.main(["--results", str(tiny_results), "--last", "2"])
    assert [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.png")] == [
        "results/plots/ch3_MountainCar-v0_4_per_dimension_returns.png"
    ]
    assert not (tmp_path / "docs").exists()


def test_learn_episodes_stops_after_n_episodes_with_a_real_bound() -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_mawb import AdaptiveLinearSarsa
    from sb3_mawb.callbacks import EpisodeRecorder

    class Progress(BaseCallback):
        """Keep the learner's timestep bound as the callbacks see it."""

        def _on_training_start(self) -> None:
            self.bound = self.model._total_timesteps

        def _on_step(self) -> bool:
            return True

    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=dict(features_extractor_kwargs=dict(scale=1))
    )
    recorder, progress = EpisodeRecorder(), Progress()
    assert experiments.learn_episodes(model, 3, [recorder, progress]) is model
    assert progress.bound == 3 * 200  # 3 episodes x MountainCar-v0's registered cap
    assert len(recorder.rows) == 3 and model.num_timesteps == sum(row[2] for row in recorder.rows)
    with pytest.raises(ValueError, match="n_episodes must be an integer >= 1, got 0"):
        experiments.learn_episodes(model, 0)


def test_learn_episodes_refuses_an_uncapped_env() -> None:
    import gymnasium as gym

    from sb3_mawb import AdaptiveLinearSarsa

    env = gym.make("MountainCar-v0", max_episode_steps=None).unwrapped  # no TimeLimit: episodes may never end
    model = AdaptiveLinearSarsa("WaveletPolicy", env, policy_kwargs=dict(features_extractor_kwargs=dict(scale=0)))
    with pytest.raises(ValueError, match="no episode cap.*max_episode_steps=N"):
        experiments.learn_episodes(model, 2)


def test_lstd_features_are_the_basis_dense_evaluation() -> None:
    """The LSTD matrices are ``Basis.dense``: each row holds the values of the functions active at that state."""
    from sb3_mawb.bases import make_fixed_basis

    samples = lstd.collect("MountainCar-v0", n_samples=40, chain_length=20)
    basis = make_fixed_basis(2, **lstd.LSTD_BASES["B-splines"])
    phi = basis.dense(samples.states)
    assert phi.shape == (40, 36)
    for row, s in zip(phi, samples.states, strict=True):
        idx, val = basis.active(s)
        np.testing.assert_array_equal(row[idx], val)
        assert np.count_nonzero(row) == np.count_nonzero(val)


def test_first_episode_dip_and_instability_tables() -> None:
    # ch3: the first two episodes of three runs per basis; Fourier falls by 600, 500 and 550, tiles climb by 100, 50
    # and 75. Fourier's dip: mean 550, s.e. 50 / sqrt(3) = 28.9, t = 19.05 on 2 degrees of freedom, one-sided
    # p = 0.0014, Holm over the table's 2 cells 0.0027: a dip; tiles' mean is below 0
    ch3 = [
        ("ch3", "DiscontinuousRoom-v0", label, s, e, ret, 1000, 36, 1.0)
        for label, runs in (
            ("Fourier o3 (4)", ((-400, -1000), (-400, -900), (-400, -950))),
            ("tiles 4", ((-600, -500), (-600, -550), (-600, -525))),
        )
        for s, pair in enumerate(runs)
        for e, ret in enumerate(pair)
    ]
    # ch7: 40 episodes, frozen from episode 21; run 0 has one drop to 0 in its 20 frozen episodes (5 %), run 1 none
    ch7 = [
        ("ch7", "MountainCar-v0", "MAWB s1", s, e, 0.0 if (s, e) == (0, 30) else 10.0, 200, 40, 1.0)
        for s in (0, 1)
        for e in range(40)
    ]
    df = pd.DataFrame(ch3 + ch7, columns=runner.COLUMNS)
    dip = report.table_first_episode_dip(df)
    assert "| Fourier o3 (4) | 550.0 ± 28.9 (3) dip |" in dip and "| tiles 4 | -75.0 ± 14.4 (3) |" in dip
    # two of Fourier's runs alone: t = 11 on 1 degree of freedom, p = 0.029, Holm 0.058: no dip
    assert "| Fourier o3 (4) | 550.0 ± 50.0 (2) |" in report.table_first_episode_dip(df[df["seed"] < 2])
    unstable = report.table_instability(df)
    assert "### ch7: % of frozen episodes (episode > 20)" in unstable and "ch3" not in unstable
    assert "| MAWB s1 | 2.5 ± 2.5 (2) |" in unstable
    # runs cut to one episode (reproduce.py --episodes 1; a frozen phase of one episode) have no dip or instability
    short = df[df["episode"] == 0].assign(episode=lambda d: d["episode"] + 20 * (d["experiment"] == "ch7"))
    assert report.table_first_episode_dip(short) == "" and report.table_instability(short) == ""


def test_tuning_free_grid_sets_no_tolerance_and_no_mode() -> None:
    """The tuning-free grid is what a user who sets no keyword runs: the adaptive bases of chapters 5-7 with only
    ``basis``, the family and the scale (tolerances, budget and mode at their defaults), beside the fixed
    B-splines; every comparison names two of its labels."""
    configs = experiments.select("tuning_free", ["Acrobot4D-v0"])
    kwargs = {c.id: c.extractor_kwargs for c in configs}
    assert list(kwargs) == [
        "bspline_fixed_s1", "bspline_fixed_s2", "bspline_awr_s1", "ifdd_s1", "ibfdd_s1", "mawb_s1", "ifdd_s2",
        "ibfdd_s2", "mawb_s2", "tiles_awr_s1", "ifddplus_s1", "ibfdd_tiles_s1", "mawb_tiles_s1", "ifddplus_s2",
        "ibfdd_tiles_s2", "mawb_tiles_s2",
    ]  # fmt: skip
    assert kwargs["mawb_tiles_s2"] == dict(basis="mawb", family="tiles", n_tiles=6, scale=0)
    assert kwargs["mawb_s2"] == dict(basis="mawb", family="bspline", order=2, scale=2)
    assert kwargs["ifdd_s1"] == dict(basis="ifdd", family="tiles", n_tiles=4)
    for kw in kwargs.values():
        assert not set(kw) & {"split_tolerance", "conjunction_tolerance", "ifdd_threshold", "per_action",
                              "max_basis_size"}  # fmt: skip
    labels = {c.label for c in configs}
    assert all({a, b} <= labels for _, a, b in grids.COMPARISONS["tuning_free"])
    assert configs[0].protocol == grids.ADAPTIVE_PROTOCOL and configs[0].algorithm_kwargs == grids.SARSA_KWARGS
    # the car and the scaling sweep likewise: the thesis-mode grids' entries, protocols and gamma, no keyword
    for name, plain in (("car", "car_tuning_free"), ("scaling", "scaling_tuning_free")):
        thesis, free = experiments.grid(name), experiments.grid(plain)
        assert [c.id for c in thesis] == [c.id for c in free]
        for t, f in zip(thesis, free, strict=True):
            assert f.extractor_kwargs == dict(basis=t.extractor_kwargs["basis"], family="bspline", order=2,
                                              scale=t.extractor_kwargs["scale"])  # fmt: skip
            assert (f.protocol, f.algorithm_kwargs) == (t.protocol, t.algorithm_kwargs)
