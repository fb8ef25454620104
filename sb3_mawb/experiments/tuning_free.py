"""The tuning-free MAWB benchmark: default growth against the hand-set results, its throughput, and the step sizes.

Three parts, each printed as markdown tables with a verdict per target:

- ``growth``: ``basis="mawb"`` with its defaults (``split_tolerance``, ``conjunction_tolerance`` and
  ``max_basis_size`` "auto"; extractor keywords only ``basis`` and ``scale``) on every domain, the thesis'
  protocol (20 adaptive + 80 frozen episodes, :data:`~sb3_mawb.experiments.grids.ADAPTIVE_PROTOCOL`), against the
  hand-set MAWB / IBFDD and the fixed basis of the same scale in docs/RESULTS.md; the 19-lane car's basis size;
  the 99-lane car (20 x 1000 steps adapting throughout, the scaling grid's protocol) timed, with its peak memory,
  one fresh process per run.
- ``throughput``: steps/s of adapting default MAWB against the ``DummyVecEnv(Monitor)`` random-action limit, as
  :mod:`sb3_mawb.experiments.throughput` measures them.
- ``step``: alpha bounds, ``step_size="auto"`` and a sweep of constant step sizes on fixed bases (400 episodes,
  epsilon 0, the mean of the last 10).

Runs are written by :func:`~sb3_mawb.experiments.run_all` as one per-episode CSV each under the results folder;
finished runs are skipped, so an interrupted benchmark resumes where it stopped.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import resource
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import partial
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_mawb.experiments.grids import (
    ADAPTIVE_PROTOCOL,
    CAR_LANES,
    CAR_SARSA_KWARGS,
    CH3_ENTRIES,
    GRIDS,
    SARSA_KWARGS,
    Config,
    Protocol,
)
from sb3_mawb.experiments.runner import make_model, run_all, run_task, task_path
from sb3_mawb.experiments.stats import mean_se
from sb3_mawb.experiments.stats import two_se_rule as welch
from sb3_mawb.experiments.throughput import learn_rate, vecenv_rate

#: the small domains of the growth table: the thesis' five and gymnasium's 6-D Acrobot
SMALL_DOMAINS = ("MountainCar-v0", "Acrobot-v1", "Acrobot4D-v0", "DiscontinuousRoom-v0", "MountainCar3D-v0",
                 "Pinball-v0")  # fmt: skip
#: scales of the small domains (the thesis' "from scale 1"; docs/RESULTS.md also has scale 2)
SMALL_SCALES = (1,)
#: scales of the 19-lane car (section 7.4.6)
CAR_SCALES = (0, 1, 2)
#: lanes of the large car task: 100 state dimensions, the largest of the scaling sweep
BIG_CAR_LANES = 99
#: the targets: the 19-lane car's functions, the 99-lane car's time and memory, the throughput ratio
MAX_CAR_FUNCTIONS = 6000
MAX_BIG_CAR_SECONDS = 60.0
MAX_BIG_CAR_MIB = 1024.0
MIN_THROUGHPUT_RATIO = 0.25
#: episodes averaged for the growth table's return (docs/RESULTS.md's "last 5"), and for the step-size table
LAST_GROWTH, LAST_STEP = 5, 10
#: the step-size table: fixed bases (ids of table 3.4's entries), domains, episodes, constant step sizes swept
STEP_BASES = ("bspline_o2_s2", "bspline_o4_s2", "fourier_o3")
STEP_DOMAINS = ("MountainCar-v0", "Acrobot4D-v0")
STEP_EPISODES = 400
CONSTANT_STEPS = (0.3, 0.1, 0.03, 0.01, 0.003, 0.001)

Ref = tuple[str, float, float, float]  # (label and table, mean return of the last 5 episodes, its s.e., functions)

#: hand-set results of docs/RESULTS.md, mean return of the last 5 of 100 episodes ± s.e. over 10 runs, and the
#: mean functions at the end: (domain, scale) -> MAWB / IBFDD results at that scale. Scales 1 and 2 from the
#: tables "ch7: mean return over the last 5 episodes" and "ch7: number of basis functions" (section "Chapter 7:
#: MAWB vs IBFDD": MAWB split 5.0 / conjunction 0.2, IBFDD 0.2) and "ch6: mean return over the last 5 episodes" /
#: "ch6: number of basis functions" (section "Chapter 6: IBFDD vs IFDD": IBFDD on B-splines and on tiles); scales
#: 0-2 of the car from "car: mean return over the last 5 episodes" and "car: number of basis functions" (section
#: "The 19-lane car task": split 2.0, conjunction 1.0). Pinball at scale 1, "(pinball)": the published map, from the
#: section "Pinball on the published map: the adaptive references" (version 0.1's scale-2 rows were the former map's
#: and are left out).
HAND_SET: dict[tuple[str, int], list[Ref]] = {
    ("Acrobot4D-v0", 1): [("MAWB s1 (ch7)", -162.2, 17.9, 4351), ("IBFDD s1 (ch7)", -118.9, 4.5, 229),
                          ("IBFDD B-spline s1 (ch6)", -121.2, 9.1, 245), ("IBFDD tiles s1 (ch6)", -198.3, 36.5, 162)],
    ("DiscontinuousRoom-v0", 1): [("MAWB s1 (ch7)", -49.2, 1.7, 170), ("IBFDD s1 (ch7)", -857.0, 93.1, 22),
                                  ("IBFDD B-spline s1 (ch6)", -902.4, 50.7, 22),
                                  ("IBFDD tiles s1 (ch6)", -114.8, 9.5, 23)],
    ("MountainCar-v0", 1): [("MAWB s1 (ch7)", -140.6, 4.6, 119), ("IBFDD s1 (ch7)", -156.0, 8.3, 18),
                            ("IBFDD B-spline s1 (ch6)", -163.3, 6.8, 19), ("IBFDD tiles s1 (ch6)", -200.0, 0.0, 11)],
    ("MountainCar3D-v0", 1): [("MAWB s1 (ch7)", -325.5, 21.3, 3399), ("IBFDD s1 (ch7)", -398.6, 11.6, 335),
                              ("IBFDD B-spline s1 (ch6)", -342.9, 24.2, 323),
                              ("IBFDD tiles s1 (ch6)", -827.2, 169.6, 351)],
    ("Pinball-v0", 1): [("MAWB s1 per-action (pinball)", 8979.3, 87.5, 53284),
                        ("MAWB s1 shared (pinball)", 8805.1, 140.2, 61392),
                        ("IBFDD tiles s1 (pinball)", 8598.4, 190.7, 587),
                        ("IBFDD B-spline s1 (pinball)", 7462.1, 294.5, 614),
                        ("IBFDD s1 shared (pinball)", 5534.5, 1150.7, 612)],
    ("Acrobot4D-v0", 2): [("MAWB s2 (ch7)", -128.8, 12.1, 693), ("IBFDD s2 (ch7)", -132.6, 20.1, 444),
                          ("IBFDD B-spline s2 (ch6)", -115.5, 7.1, 426), ("IBFDD tiles s2 (ch6)", -243.1, 38.0, 188)],
    ("DiscontinuousRoom-v0", 2): [("MAWB s2 (ch7)", -55.2, 7.2, 110), ("IBFDD s2 (ch7)", -363.8, 139.1, 43),
                                  ("IBFDD B-spline s2 (ch6)", -513.6, 130.9, 43),
                                  ("IBFDD tiles s2 (ch6)", -104.9, 14.4, 35)],
    ("MountainCar-v0", 2): [("MAWB s2 (ch7)", -151.4, 3.4, 31), ("IBFDD s2 (ch7)", -148.1, 1.3, 30),
                            ("IBFDD B-spline s2 (ch6)", -150.0, 4.1, 32), ("IBFDD tiles s2 (ch6)", -165.8, 7.1, 28)],
    ("MountainCar3D-v0", 2): [("MAWB s2 (ch7)", -306.0, 10.3, 1145), ("IBFDD s2 (ch7)", -350.9, 30.7, 806),
                              ("IBFDD B-spline s2 (ch6)", -410.1, 53.3, 866),
                              ("IBFDD tiles s2 (ch6)", -331.9, 28.4, 311)],
    ("Pinball-v0", 2): [],
    ("NLaneCar-v0", 0): [("MAWB s0 (car)", -46.5, 64.7, 814), ("IBFDD s0 (car)", -684.5, 42.9, 61)],
    ("NLaneCar-v0", 1): [("MAWB s1 (car)", -209.3, 48.7, 45939), ("IBFDD s1 (car)", -439.2, 41.0, 11748)],
    ("NLaneCar-v0", 2): [("MAWB s2 (car)", -206.5, 45.1, 588), ("IBFDD s2 (car)", -381.9, 45.6, 270)],
}  # fmt: skip
#: chapter 7 in the thesis mode (one basis per action, tuned tolerances; docs/RESULTS.md "Chapter 7", its first
#: section: 30 runs on Mountain Car, the Room, Acrobot4D-v0, 3D Mountain Car and Pinball's published map)
for (_domain, _scale), _refs in {
    ("Acrobot4D-v0", 1): [("MAWB s1", -184.8, 15.6, 4981), ("IBFDD s1", -175.7, 19.9, 192)],
    ("DiscontinuousRoom-v0", 1): [("MAWB s1", -439.6, 83.0, 195), ("IBFDD s1", -1000.0, 0.0, 43)],
    ("MountainCar-v0", 1): [("MAWB s1", -165.3, 3.5, 78), ("IBFDD s1", -177.1, 4.0, 32)],
    ("MountainCar3D-v0", 1): [("MAWB s1", -363.0, 11.0, 10553), ("IBFDD s1", -529.4, 155.2, 519)],
    ("Pinball-v0", 1): [("MAWB s1", 8356.2, 146.8, 7482), ("IBFDD s1", 5287.3, 432.5, 307)],
    ("Acrobot4D-v0", 2): [("MAWB s2", -131.7, 6.3, 3488), ("IBFDD s2", -118.6, 5.8, 522)],
    ("DiscontinuousRoom-v0", 2): [("MAWB s2", -292.7, 67.3, 130), ("IBFDD s2", -856.8, 59.4, 67)],
    ("MountainCar-v0", 2): [("MAWB s2", -153.1, 2.5, 71), ("IBFDD s2", -151.6, 1.9, 64)],
    ("MountainCar3D-v0", 2): [("MAWB s2", -297.8, 10.6, 3535), ("IBFDD s2", -377.8, 20.7, 1198)],
    ("Pinball-v0", 2): [("MAWB s2", 8610.2, 136.7, 6557), ("IBFDD s2", 7877.6, 632.6, 1475)],
}.items():
    HAND_SET[_domain, _scale] += [(f"{label} (ch7 thesis mode)", m, se, n) for label, m, se, n in _refs]
#: the fixed order-2 B-spline basis of the same scale, docs/RESULTS.md section "Chapter 5: AWR", thesis mode (a fixed
#: basis is the same in both modes), tables "ch5: mean return over the last 5 episodes" and "ch5: number of basis
#: functions" (B-spline fixed s1 / s2, same protocol; 30 runs but on 3D Mountain Car, 10; Pinball on the published map).
#: None on the car: a fixed basis there has 3^20 or more functions, and on Acrobot-v1 nothing was run.
FIXED: dict[tuple[str, int], Ref] = {
    ("Acrobot4D-v0", 1): ("B-spline fixed s1 (ch5)", -119.6, 5.5, 256),
    ("DiscontinuousRoom-v0", 1): ("B-spline fixed s1 (ch5)", -847.5, 44.4, 16),
    ("MountainCar-v0", 1): ("B-spline fixed s1 (ch5)", -160.6, 3.4, 16),
    ("MountainCar3D-v0", 1): ("B-spline fixed s1 (ch5)", -292.7, 10.6, 256),
    ("Pinball-v0", 1): ("B-spline fixed s1 (ch5)", 6650.5, 623.5, 256),
    ("Acrobot4D-v0", 2): ("B-spline fixed s2 (ch5)", -124.3, 6.9, 1296),
    ("DiscontinuousRoom-v0", 2): ("B-spline fixed s2 (ch5)", -62.8, 6.5, 36),
    ("MountainCar-v0", 2): ("B-spline fixed s2 (ch5)", -146.9, 2.7, 36),
    ("MountainCar3D-v0", 2): ("B-spline fixed s2 (ch5)", -279.8, 26.1, 1296),
    ("Pinball-v0", 2): ("B-spline fixed s2 (ch5)", 8803.7, 119.9, 1296),
}
#: the hand-set 100-dimensional car, docs/RESULTS.md section "Scaling with dimension" (split 2.0, conjunction 1.0,
#: 10 runs): wall time (s) ± s.e., peak memory (MiB), functions, return of episode 20 ± s.e.
BIG_CAR_REF: dict[str, Any] = dict(seconds=(26.0, 1.6), peak_mib=397.0, functions=3573, final_return=(-840.0, 121.0))


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of the growth table: its configuration, the scale, and the episodes averaged for the return.

    :param config: the configuration run by ``sb3_mawb.experiments``.
    :param scale: the initial scale of the basis.
    :param last: episodes at the end of each run averaged for its return.
    """

    config: Config
    scale: int
    last: int


def quick_protocol(protocol: Protocol, quick: bool) -> Protocol:
    """``protocol``, or with ``quick`` 3 episodes (2 adaptive) of at most 100 steps: a smoke run of the benchmark."""
    if not quick:
        return protocol
    return dataclasses.replace(protocol, episodes=3, adaptive_episodes=min(protocol.adaptive_episodes, 2),
                               max_episode_steps=100)  # fmt: skip


def growth_rows(
    quick: bool, scales: Sequence[int], domains: Sequence[str] | None, step_size: str = "alpha_bounds",
    budget: int | None = None,
) -> list[Row]:  # fmt: skip
    """The growth table's configurations: default MAWB on the small domains at ``scales`` and on the 19-lane car
    at scales 0, 1, 2 (:data:`ADAPTIVE_PROTOCOL`), and on the 99-lane car (the scaling grid's protocol).

    :param quick: shorten every protocol (:func:`quick_protocol`).
    :param scales: scales of the small domains.
    :param domains: keep only these gymnasium ids (None: all).
    :param step_size: the learner's step size; another than the thesis' alpha bounds runs as its own experiment
        (``growth-auto``).
    :param budget: ``max_basis_size`` instead of the default ``"auto"`` budget, as its own experiment
        (``growth-budget1536``).
    """
    experiment = ("growth-quick" if quick else "growth") + ("" if step_size == "alpha_bounds" else f"-{step_size}")
    experiment += "" if budget is None else f"-budget{budget}"
    cap = {} if budget is None else dict(max_basis_size=budget)
    protocol = quick_protocol(ADAPTIVE_PROTOCOL, quick)
    sarsa, car_sarsa = ({**kw, "step_size": step_size} for kw in (SARSA_KWARGS, CAR_SARSA_KWARGS))
    rows = [
        Row(Config(experiment, d, f"default MAWB s{j}", dict(sarsa), dict(basis="mawb", scale=j, **cap), protocol,
                   f"default_mawb_s{j}"), j, LAST_GROWTH)
        for d in SMALL_DOMAINS for j in scales
    ]  # fmt: skip
    car = dataclasses.replace(protocol, env_kwargs=dict(n_lanes=CAR_LANES))
    rows += [
        Row(Config(experiment, "NLaneCar-v0", f"default MAWB s{j}", dict(car_sarsa),
                   dict(basis="mawb", scale=j, **cap), car, f"default_mawb_s{j}"), j, LAST_GROWTH)
        for j in CAR_SCALES
    ]  # fmt: skip
    scaling = GRIDS["scaling"]
    big = next(p for e in scaling.entries if (p := e.protocol) and p.env_kwargs["n_lanes"] == BIG_CAR_LANES)
    if quick:
        big = dataclasses.replace(big, episodes=2, adaptive_episodes=2, max_episode_steps=200)
    rows.append(
        Row(Config(experiment, "NLaneCar-v0", f"default MAWB s0 ({BIG_CAR_LANES} lanes)",
                   {**scaling.algorithm_kwargs, "step_size": step_size}, dict(basis="mawb", scale=0, **cap), big,
                   f"default_mawb_s0_{BIG_CAR_LANES + 1}d"), 0, 1)
    )  # fmt: skip
    return [r for r in rows if not domains or r.config.domain in domains]


def is_big_car(config: Config) -> bool:
    """Whether ``config`` is the 99-lane car (timed, one fresh process per run)."""
    return config.protocol.env_kwargs.get("n_lanes") == BIG_CAR_LANES


def step_configs(quick: bool, domains: Sequence[str] | None) -> list[tuple[str, str, Config]]:
    """The step-size table's configurations as (basis label, rule, configuration): each basis of
    :data:`STEP_BASES` on each of :data:`STEP_DOMAINS` with alpha bounds, ``"auto"`` and each constant of
    :data:`CONSTANT_STEPS`; epsilon 0, 400 episodes.

    :param quick: shorten the protocol (:func:`quick_protocol`).
    :param domains: keep only these gymnasium ids (None: all).
    """
    experiment = "step-quick" if quick else "step"
    protocol = quick_protocol(Protocol(episodes=STEP_EPISODES), quick)
    entries = {e.id: e for e in CH3_ENTRIES}
    rules: list[tuple[str, dict[str, Any]]] = [
        ("alpha bounds", dict(step_size="alpha_bounds", learning_rate=1.0)),
        ("auto", dict(step_size="auto")),
        *[(f"constant {lr:g}", dict(step_size="constant", learning_rate=lr)) for lr in CONSTANT_STEPS],
    ]
    return [
        (entries[b].label, rule,
         Config(experiment, d, f"{entries[b].label} {rule}", {**SARSA_KWARGS, "exploration_rate": 0.0, **kw},
                dict(entries[b].kwargs), protocol, f"{b}_{rule.replace(' ', '_')}"))
        for d in STEP_DOMAINS if not domains or d in domains
        for b in STEP_BASES
        for rule, kw in rules
    ]  # fmt: skip


def meta_path(results: Path, config: Config, index: int, suffix: str) -> Path:
    """A side file of a run next to its CSV: ``.json`` (time and memory of a 99-lane run), ``.diverged``."""
    return task_path(results, config, index).with_suffix(suffix)


def big_car_task(config: Config, index: int, results: str) -> dict[str, float]:
    """Run ``index`` of the 99-lane car in this (fresh) process, timed after the compiled kernels are loaded as in
    the scaling benchmark; write and return its wall time and this process' peak resident memory.

    :param config: the 99-lane configuration.
    :param index: the run's index.
    :param results: the results folder.
    """
    meta = meta_path(Path(results), config, index, ".json")
    if meta.exists():
        return json.loads(meta.read_text())
    task_path(Path(results), config, index).unlink(missing_ok=True)  # an untimed run is redone
    make_model(config, 0).learn(200)
    start = time.perf_counter()
    run_task(config, index, results)
    out = dict(seconds=time.perf_counter() - start,
               peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)  # fmt: skip
    meta.write_text(json.dumps(out))
    return out


def step_task(config: Config, index: int, results: str) -> None:
    """Run ``index`` of a step-size configuration; a run that diverges (``FloatingPointError``, a constant step
    size too large for the basis) leaves a ``.diverged`` file with the learner's message instead of a CSV.

    :param config: the configuration.
    :param index: the run's index.
    :param results: the results folder.
    """
    marker = meta_path(Path(results), config, index, ".diverged")
    if marker.exists():
        return
    try:
        run_task(config, index, results)
    except FloatingPointError as error:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(str(error))


def run_tasks(
    fn: Callable[[Config, int, str], object],
    tasks: list[tuple[Config, int]],
    results: Path,
    workers: int,
    fresh: bool,
) -> None:
    """``fn(config, index, results)`` for every task in ``workers`` processes (with ``fresh``: a new spawned
    process per task, so its peak memory is its own). ``run_all`` does this for runs that cannot fail; the 99-lane
    car needs its own process and the step-size sweep tolerates divergence.

    :param fn: :func:`big_car_task` or :func:`step_task`.
    :param tasks: (configuration, run index) pairs.
    :param results: the results folder.
    :param workers: parallel processes.
    :param fresh: one spawned process per task.
    """
    if not tasks:
        return
    kwargs: dict[str, Any] = dict(mp_context=get_context("spawn"), max_tasks_per_child=1) if fresh else {}
    with ProcessPoolExecutor(workers, **kwargs) as pool:
        futures = [pool.submit(fn, c, i, str(results)) for c, i in tasks]
        for done, future in enumerate(as_completed(futures), 1):
            future.result()
            if done == len(tasks) or done % max(1, len(tasks) // 10) == 0:
                print(f"  {done}/{len(tasks)} runs", flush=True)


@dataclasses.dataclass
class Summary:
    """The finished runs of one configuration: per-run returns (mean of the last episodes), functions and wall
    times at the end; ``diverged`` counts runs that stopped with a diverged update."""

    returns: np.ndarray
    functions: np.ndarray
    seconds: np.ndarray
    diverged: int = 0

    @property
    def mean(self) -> float:
        """The mean return over runs (nan without runs)."""
        return mean_se(self.returns)[0] if len(self.returns) else math.nan

    @property
    def se(self) -> float:
        """The standard error of :attr:`mean` (0 for one run)."""
        return mean_se(self.returns)[1] if len(self.returns) else 0.0


def summarise(results: Path, config: Config, runs: int, last: int) -> Summary:
    """Read the runs ``< runs`` of ``config`` that are finished.

    :param results: the results folder.
    :param config: the configuration.
    :param runs: run indices 0 .. runs - 1.
    :param last: episodes at the end of each run averaged for its return.
    """
    rets, sizes, secs, diverged = [], [], [], 0
    for i in range(runs):
        path = task_path(results, config, i)
        if path.exists():
            with open(path, newline="") as fh:
                episodes = list(csv.DictReader(fh))
            rets.append(np.mean([float(e["return"]) for e in episodes[-last:]]))
            sizes.append(float(episodes[-1]["n_basis"]))
            secs.append(float(episodes[-1]["wall_time"]))
        elif meta_path(results, config, i, ".diverged").exists():
            diverged += 1
    return Summary(np.array(rets, float), np.array(sizes, float), np.array(secs, float), diverged)


def fmt(mean: float, se: float) -> str:
    """``mean ± se`` with one decimal (``-`` for nan)."""
    return "-" if not math.isfinite(mean) else f"{mean:.1f} ± {se:.1f}"


def fmt_values(values: np.ndarray) -> str:
    """``mean ± s.e.`` of ``values`` (``-`` if empty)."""
    return fmt(*mean_se(values)[:2]) if len(values) else "-"


def big_car_line(results: Path, config: Config, runs: int, s: Summary) -> str:
    """The 99-lane car's table row: return of the last episode, functions, wall time and peak memory per run
    (from :func:`big_car_task`'s side files), the hand-set run and the two targets' verdicts."""
    metas = [json.loads(p.read_text()) for i in range(runs) if (p := meta_path(results, config, i, ".json")).exists()]
    secs = np.array([m["seconds"] for m in metas])
    mib = np.array([m["peak_mib"] for m in metas])
    ok_t = "-" if not metas else "pass" if secs.max() <= MAX_BIG_CAR_SECONDS else "FAIL"
    ok_m = "-" if not metas else "pass" if mib.max() <= MAX_BIG_CAR_MIB else "FAIL"
    word = welch(s.mean, s.se, *BIG_CAR_REF["final_return"])[0] if len(s.returns) else "-"
    size = f"{s.functions.mean():.0f} / {s.functions.max():.0f}" if len(s.returns) else "-"
    per_run = ", ".join(f"{t:.1f} s / {m:.0f} MiB" for t, m in zip(secs, mib, strict=True))
    ref = (f"{fmt(*BIG_CAR_REF['seconds'])} s, {BIG_CAR_REF['peak_mib']:.0f} MiB, {BIG_CAR_REF['functions']:,} fn, "
           f"return {fmt(*BIG_CAR_REF['final_return'])}")  # fmt: skip
    peak = f"{mib.max():.0f}" if metas else "-"
    return (f"| {len(metas)} | {fmt(s.mean, s.se)} | {size} | {fmt_values(secs)} | {peak} | {per_run} | {ref} | "
            f"{word} | {ok_t} | {ok_m} |")  # fmt: skip


def growth_tables(rows: list[Row], results: Path, runs: int) -> str:
    """The growth table (return against the hand-set results), the 19-lane car's sizes and the 99-lane car's
    time and memory, with their verdicts."""
    out = [
        f"### Default MAWB against the hand-set results (mean return of the last {LAST_GROWTH} episodes ± s.e.)\n",
        "| domain | scale | runs | return | functions (mean / max) | wall time (s) | best hand-set MAWB/IBFDD | "
        "matches it (2 s.e.) | fixed basis | beats it (2 s.e.) |",
        "|---|---:|---:|---:|---:|---:|---|---|---|---|",
    ]
    car_lines, big_lines = [], []
    for row in rows:
        c = row.config
        s = summarise(results, c, runs, row.last)
        n = len(s.returns)
        size = f"{s.functions.mean():.0f} / {s.functions.max():.0f}" if n else "-"
        if is_big_car(c):
            big_lines.append(big_car_line(results, c, runs, s))
            continue
        refs = HAND_SET.get((c.domain, row.scale), [])
        best = max(refs, key=lambda r: r[1]) if refs else None
        fixed = FIXED.get((c.domain, row.scale))
        if best and n:
            word, diff, se = welch(s.mean, s.se, best[1], best[2])
            match = f"{'pass' if word != 'worse' else 'FAIL'} ({word}, {diff:+.1f} ± {se:.1f})"
        else:
            match = "n/a" if not best else "-"
        if fixed and n:
            word, diff, se = welch(s.mean, s.se, fixed[1], fixed[2])
            beat = f"{'pass' if word == 'better' else 'FAIL' if word == 'worse' else 'not shown'} ({word}, " \
                   f"{diff:+.1f} ± {se:.1f})"  # fmt: skip
        else:
            beat = "n/a" if not fixed else "-"
        best_txt = f"{best[0]}: {fmt(best[1], best[2])}, {best[3]:,.0f} fn" if best else "none run"
        fixed_txt = f"{fixed[0]}: {fmt(fixed[1], fixed[2])}, {fixed[3]:,.0f} fn" if fixed else "none run"
        wall = fmt_values(s.seconds)
        label = f"{c.domain} ({c.protocol.env_kwargs['n_lanes']} lanes)" if c.protocol.env_kwargs else c.domain
        out.append(f"| {label} | {row.scale} | {n} | {fmt(s.mean, s.se)} | {size} | {wall} | {best_txt} | {match} | "
                   f"{fixed_txt} | {beat} |")  # fmt: skip
        if c.domain == "NLaneCar-v0":
            verdict = "-" if not n else "pass" if s.functions.max() < MAX_CAR_FUNCTIONS else "FAIL"
            car_lines.append(f"| {row.scale} | {n} | {size} | {verdict} |")
    if car_lines:
        out += ["", f"### The 19-lane car: functions at the end, counted over actions (target: < {MAX_CAR_FUNCTIONS:,} "
                "in every run)\n", "| scale | runs | functions (mean / max) | verdict |", "|---:|---:|---:|---|",
                *car_lines]  # fmt: skip
    if big_lines:
        out += ["", f"### The {BIG_CAR_LANES}-lane car: 20 x 1000 steps adapting throughout, one fresh process per run "
                f"(targets: <= {MAX_BIG_CAR_SECONDS:.0f} s and <= {MAX_BIG_CAR_MIB:.0f} MiB in every run)\n",
                "| runs | return of the last episode | functions (mean / max) | wall time (s) | peak RSS (MiB, max) | "
                "per run | hand-set (docs/RESULTS.md, scaling, 100 dims) | return vs hand-set | time | memory |",
                "|---:|---:|---:|---:|---:|---|---|---|---|---|", *big_lines]  # fmt: skip
    return "\n".join(out)


def env_spec(config: Config) -> gym.envs.registration.EnvSpec:
    """The registered spec of ``config``'s domain with its protocol's keywords and episode cap (for
    :func:`~sb3_mawb.experiments.throughput.vecenv_rate`, which calls ``gymnasium.make`` on it)."""
    spec = gym.spec(config.domain)
    cap = config.protocol.max_episode_steps or spec.max_episode_steps
    return dataclasses.replace(spec, kwargs={**spec.kwargs, **config.protocol.env_kwargs}, max_episode_steps=cap)


def throughput_table(rows: list[Row], steps: int, repeats: int) -> str:
    """Steps/s of adapting default MAWB against the VecEnv limit on each configuration of the growth table:
    the throughput benchmark's warm-up ``learn(min(1000, steps))`` then ``learn(steps)`` timed, interleaved with the
    random-action ``DummyVecEnv(Monitor)`` loop, median of ``repeats``."""
    out = [
        f"### Throughput: adapting default MAWB against the VecEnv limit ({steps} steps, median of {repeats}; target: "
        f">= {MIN_THROUGHPUT_RATIO}x)\n",
        "| domain | scale | VecEnv limit (steps/s) | MAWB (steps/s) | ratio | functions at the end | verdict |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for row in rows:
        c = row.config
        limits, rates, sizes = [], [], []
        for _ in range(repeats):
            limits.append(vecenv_rate(env_spec(c), steps, 0))
            rate, size = learn_rate(partial(make_model, c, 0), steps)
            rates.append(rate)
            sizes.append(size)
        limit, rate = float(np.median(limits)), float(np.median(rates))
        label = f"{c.domain} ({c.protocol.env_kwargs['n_lanes']} lanes)" if c.protocol.env_kwargs else c.domain
        ratio = rate / limit
        out.append(f"| {label} | {row.scale} | {limit:,.0f} | {rate:,.0f} | {ratio:.2f} | {int(np.median(sizes))} | "
                   f"{'pass' if ratio >= MIN_THROUGHPUT_RATIO else 'FAIL'} |")  # fmt: skip
        print(out[-1], flush=True)
    return "\n".join(out)


def step_tables(configs: list[tuple[str, str, Config]], results: Path, runs: int) -> str:
    """The step-size verdicts (auto against the best constant and against alpha bounds) and the whole sweep."""
    groups: dict[tuple[str, str], dict[str, Summary]] = {}
    for basis, rule, c in configs:
        groups.setdefault((c.domain, basis), {})[rule] = summarise(results, c, runs, LAST_STEP)
    head = [
        f"### Step sizes on fixed bases (epsilon 0, mean return of the last {LAST_STEP} episodes ± s.e.)\n",
        "| domain | basis | alpha bounds | auto | best constant | auto within 2 s.e. of the best constant | "
        "alpha bounds behind the best constant | auto beats alpha bounds there |",
        "|---|---|---:|---:|---:|---|---|---|",
    ]
    sweep = ["", "### The whole sweep (diverged: runs stopped by a diverged update)\n",
             "| domain | basis | " + " | ".join(f"constant {lr:g}" for lr in CONSTANT_STEPS) + " |",
             "|---|---|" + "---:|" * len(CONSTANT_STEPS)]  # fmt: skip
    for (domain, basis), rules in groups.items():
        ab, auto = rules["alpha bounds"], rules["auto"]
        constants = {lr: rules[f"constant {lr:g}"] for lr in CONSTANT_STEPS}
        usable = {lr: s for lr, s in constants.items() if len(s.returns) and not s.diverged}
        best_lr = max(usable, key=lambda lr: usable[lr].mean) if usable else None
        cells = [fmt(ab.mean, ab.se), fmt(auto.mean, auto.se)]
        if best_lr is None or not len(auto.returns):
            cells += ["-", "-", "-", "-"]
        else:
            best = usable[best_lr]
            cells.append(f"{fmt(best.mean, best.se)} ({best_lr:g})")
            word, diff, se = welch(auto.mean, auto.se, best.mean, best.se)
            cells.append(f"{'pass' if word != 'worse' else 'FAIL'} ({word}, {diff:+.1f} ± {se:.1f})")
            behind = welch(best.mean, best.se, ab.mean, ab.se)[0] == "better"
            cells.append("yes" if behind else "no")
            if behind:
                word, diff, se = welch(auto.mean, auto.se, ab.mean, ab.se)
                cells.append(f"{'pass' if word == 'better' else 'FAIL'} ({word}, {diff:+.1f} ± {se:.1f})")
            else:
                cells.append("n/a")
        head.append(f"| {domain} | {basis} | " + " | ".join(cells) + " |")
        sweep.append(f"| {domain} | {basis} | " + " | ".join(
            fmt(s.mean, s.se) + (f" (diverged {s.diverged})" if s.diverged else "") for s in constants.values()
        ) + " |")  # fmt: skip
    return "\n".join(head + sweep)


#: the benchmark's parts, in the order they run
PARTS = ("growth", "throughput", "step")
#: every domain of the growth and step parts
KNOWN_DOMAINS = (*SMALL_DOMAINS, "NLaneCar-v0")


def benchmark(
    out: Path, runs: int = 10, workers: int = 2, parts: Sequence[str] = PARTS, scales: Sequence[int] = SMALL_SCALES,
    domains: Sequence[str] | None = None, step_size: str = "alpha_bounds", budget: int | None = None,
    throughput_steps: int = 5000, throughput_repeats: int = 3, quick: bool = False,
) -> str:  # fmt: skip
    """Run the benchmark's ``parts`` (finished runs are read, not run again) and return their tables.

    :param out: the results folder (one per-episode CSV per run).
    :param runs: runs per configuration.
    :param workers: parallel processes.
    :param parts: some of :data:`PARTS`.
    :param scales: scales of the small domains (the thesis' 1; docs/RESULTS.md also has 2).
    :param domains: a subset of :data:`KNOWN_DOMAINS` (None: all).
    :param step_size: the step size of the growth and throughput parts (``"alpha_bounds"``, the thesis' and the
        library's default, or ``"auto"``).
    :param budget: ``max_basis_size`` of the growth part instead of the default budget (a probe of the budget: the
        table then compares it, not the defaults).
    :param throughput_steps: timed steps per throughput measurement.
    :param throughput_repeats: throughput measurements per row (their median counts).
    :param quick: a smoke run: every protocol cut to a few short episodes, results in ``*-quick`` folders.
    """
    if runs < 1 or workers < 1:
        raise ValueError(f"runs and workers must be >= 1, got {runs} and {workers}.")
    if set(parts) - set(PARTS):
        raise ValueError(f"Unknown parts {sorted(set(parts) - set(PARTS))}; valid: {list(PARTS)}.")
    if domains and set(domains) - set(KNOWN_DOMAINS):
        raise ValueError(f"Unknown domains {sorted(set(domains) - set(KNOWN_DOMAINS))}; valid: {list(KNOWN_DOMAINS)}.")
    if budget is not None and budget < 1:
        raise ValueError(f"The growth budget must be >= 1 functions, got {budget}.")
    results = Path(out).resolve()
    rows = growth_rows(quick, scales, domains, step_size, budget)
    tables = ["**A quick run: every protocol cut to a few short episodes; the verdicts below mean nothing.**"] * quick
    if "growth" in parts:
        start = time.perf_counter()
        ran, skipped = run_all([r.config for r in rows if not is_big_car(r.config)], runs, results, workers,
                               progress=False)  # fmt: skip
        big = [(r.config, i) for r in rows if is_big_car(r.config) for i in range(runs)
               if not meta_path(results, r.config, i, ".json").exists()]  # fmt: skip
        run_tasks(big_car_task, big, results, workers, fresh=True)
        print(f"growth: {ran + len(big)} runs in {time.perf_counter() - start:.0f} s, {skipped} finished before",
              flush=True)  # fmt: skip
        tables.append(growth_tables(rows, results, runs))
    if "throughput" in parts:
        steps = 500 if quick else throughput_steps
        tables.append(throughput_table(rows, steps, 1 if quick else throughput_repeats))
    if "step" in parts:
        configs = step_configs(quick, domains)
        todo = [
            (c, i)
            for _, _, c in configs
            for i in range(runs)
            if not task_path(results, c, i).exists() and not meta_path(results, c, i, ".diverged").exists()
        ]
        start = time.perf_counter()
        run_tasks(step_task, todo, results, workers, fresh=False)
        print(f"step: {len(todo)} runs in {time.perf_counter() - start:.0f} s", flush=True)
        tables.append(step_tables(configs, results, runs))
    return "\n\n".join(tables) + f"\n\nresults: {results}"
