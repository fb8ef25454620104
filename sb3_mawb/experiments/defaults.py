"""Defaults on tasks nobody tuned for: our learners with no keyword (but bounds) and SB3's DQN, curves and verdicts."""

from __future__ import annotations

import importlib
import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

import sb3_mawb.envs  # noqa: F401  (registers the thesis' domains)
from sb3_mawb.callbacks import AdaptationSchedule
from sb3_mawb.envs.wrappers import DiscreteActions
from sb3_mawb.sarsa.exploration import EpsilonSchedule
from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

#: the marks of the learning curve (environment steps)
MARKS = (5_000, 10_000, 25_000, 50_000)
#: episodes averaged at each mark
LAST_EPISODES = 10
#: standard errors of the targets' margins
MARGIN_SE = 2.0
#: CartPole-v1's unbounded velocities, bounded where its episodes stay (the pole falls at 0.21 rad, the cart at 2.4)
CARTPOLE_BOUNDS = ([-2.4, -3.0, -0.21, -3.5], [2.4, 3.0, 0.21, 3.5])


@dataclass(frozen=True)
class Task:
    """One benchmark task.

    :param env_id: the gymnasium id.
    :param half: ``"choose"`` (the defaults were chosen on it) or ``"held-out"`` (they were not).
    :param rewards: the sign of its rewards, ``"cost"`` (-1 a step and the like) or ``"positive"``.
    :param source: the package the task comes from.
    :param bounds: observation bounds for the bases when the task's Box has infinite ones.
    :param env_kwargs: keywords for ``gymnasium.make``.
    :param discrete_actions: wrap a Box action space in :class:`DiscreteActions` with this many choices (0: no).
    :param module: the module whose import registers ``env_id`` with gymnasium (empty: gymnasium or sb3_mawb).
    :param steps: the step budget of a run (every learner the same); a task slower than the others may get less.
    """

    env_id: str
    half: str
    rewards: str
    source: str
    bounds: tuple[list[float], list[float]] | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    discrete_actions: int = 0
    module: str = ""
    steps: int = MARKS[-1]

    def make(self) -> gym.Env:
        """A fresh environment of this task (with gymnasium's registered episode cap), its observation flattened
        into the vector the bounds describe (highway-env's Kinematics is a vehicles x features array)."""
        if self.module:
            importlib.import_module(self.module)
        env = gym.make(self.env_id, **self.env_kwargs)
        if len(env.observation_space.shape or ()) > 1:
            env = gym.wrappers.FlattenObservation(env)
        return DiscreteActions(env, self.discrete_actions) if self.discrete_actions else env


#: highway-env's observation cut to the x, y of the car and the nearest other (normalised into [-1, 1]): bounds and
#: ``gymnasium.make`` keywords (its 5 x 5 default is beyond a tensor-product basis)
SMALL_KINEMATICS = (
    ([-1.0] * 4, [1.0] * 4),
    dict(config=dict(observation=dict(type="Kinematics", vehicles_count=2, features=["x", "y"]))),
)
#: the step budget of a highway-env task: its Python simulation takes 20-35 ms a step here, 50 times a classic task's
HIGHWAY_STEPS = 5_000
#: the benchmark's tasks, split up front: the defaults are chosen on the "choose" half only
TASKS: dict[str, Task] = {
    "CartPole-v1": Task("CartPole-v1", "choose", "positive", "gymnasium", CARTPOLE_BOUNDS),
    "MountainCar-v0": Task("MountainCar-v0", "choose", "cost", "gymnasium (thesis)"),
    "Acrobot-v1": Task("Acrobot-v1", "choose", "cost", "gymnasium"),
    "DiscontinuousRoom-v0": Task("DiscontinuousRoom-v0", "choose", "cost", "sb3_mawb (thesis)"),
    "highway-fast-v0": Task(
        "highway-fast-v0",
        "choose",
        "positive",
        "highway-env",
        *SMALL_KINEMATICS,
        module="highway_env",
        steps=HIGHWAY_STEPS,
    ),
    "Acrobot4D-v0": Task("Acrobot4D-v0", "held-out", "cost", "sb3_mawb (thesis)"),
    "Pinball-v0": Task("Pinball-v0", "held-out", "cost, +10,000 at the goal", "sb3_mawb (thesis)"),
    "MountainCar3D-v0": Task("MountainCar3D-v0", "held-out", "cost", "sb3_mawb (thesis)"),
    "Pendulum-v1": Task("Pendulum-v1", "held-out", "cost", "gymnasium", discrete_actions=3),
    "merge-v0": Task(
        "merge-v0", "held-out", "positive", "highway-env", *SMALL_KINEMATICS, module="highway_env", steps=HIGHWAY_STEPS
    ),
}

#: our learners, each with no keyword but the task's bounds: name -> features_extractor_kwargs
BASES: dict[str, dict[str, Any]] = {
    "MAWB": dict(basis="mawb"),
    "AWR": dict(basis="awr"),
    "IBFDD": dict(basis="ibfdd"),
    "B-spline o2 s2": dict(basis="fixed", family="bspline", order=2, scale=2),
    "Fourier o3": dict(basis="fixed", family="fourier", order=3),
}
#: the fixed bases among :data:`BASES` (MAWB is compared with the best of them)
FIXED = ("B-spline o2 s2", "Fourier o3")
#: the learners of :data:`BASES` whose basis splits, so that their default step size is ``"auto"``
#: (``RuleBasis.default_step_size``): their alpha-bounds runs are the variant ``"alpha bounds"``
SPLITTING = ("MAWB", "AWR")
#: the thesis' settings (section 3.5.1), the defaults before this benchmark
THESIS_SARSA = dict(gamma=1.0, exploration_rate=0.05, step_size="alpha_bounds", learning_rate=1.0)
#: algorithm variants measured on the "choose" half to pick the defaults: name -> AdaptiveLinearSarsa keywords
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "thesis": THESIS_SARSA,
    "gamma 1": dict(gamma=1.0),
    "gamma 0.99": dict(gamma=0.99),
    "gamma 0.996": dict(gamma=0.996),
    "gamma 0.998": dict(gamma=0.998),
    "epsilon 0.05": dict(exploration_rate=0.05),
    "decay 1k": dict(exploration_rate=EpsilonSchedule(1.0, 0.05, 1_000)),
    "decay 20k": dict(exploration_rate=EpsilonSchedule(1.0, 0.05, 20_000)),
    "auto": dict(step_size="auto"),
    "alpha bounds": dict(step_size="alpha_bounds"),
    "auto start 0.01": dict(step_size="auto", auto_step_start=0.01),
    "auto start 0.3": dict(step_size="auto", auto_step_start=0.3),
    "auto start 1": dict(step_size="auto", auto_step_start=1.0),
    "recipe": {},
}
#: variants that train with a callback: the README's recipe, ``AdaptationSchedule()`` (adapt, then freeze)
RECIPES = ("recipe",)


def rl_zoo_dqn(env_id: str) -> dict[str, Any] | None:
    """rl-zoo3's tuned DQN hyperparameters for ``env_id`` from the installed package's ``hyperparams/dqn.yml``
    (None when it has none), as ``DQN`` keywords (``n_timesteps`` dropped: the benchmark sets the budget).

    :param env_id: the gymnasium id.
    """
    import rl_zoo3
    import yaml

    table = yaml.safe_load((Path(rl_zoo3.__file__).parent / "hyperparams" / "dqn.yml").read_text())
    if env_id not in table:
        return None
    params = {k: v for k, v in table[env_id].items() if k not in ("n_timesteps", "policy", "normalize", "n_envs")}
    if "policy_kwargs" in params:
        params["policy_kwargs"] = eval(params["policy_kwargs"], {"dict": dict})  # rl-zoo3 evaluates it likewise
    return params


class EpisodeEnds(BaseCallback):
    """Record ``(environment step, return)`` of every finished episode (from the Monitor's ``info["episode"]``)."""

    def __init__(self) -> None:
        super().__init__()
        self.ends: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.ends.append((self.num_timesteps, float(info["episode"]["r"])))
        return True


def make_learner(task: Task, learner: str, variant: str, seed: int) -> BaseAlgorithm:
    """The model of one run: ``"random"`` is not a model (see :func:`run_random`); ``"DQN"`` / ``"DQN rl-zoo3"``
    are SB3's DQN with its defaults / rl-zoo3's tuned hyperparameters; any name of :data:`BASES` is
    :class:`AdaptiveLinearSarsa` with that basis, the task's bounds and the variant's keywords.

    :param task: the task.
    :param learner: a name of :data:`BASES`, ``"DQN"`` or ``"DQN rl-zoo3"``.
    :param variant: a name of :data:`VARIANTS` (ours only).
    :param seed: the seed.
    """
    env = task.make()
    if learner.startswith("DQN"):
        import torch
        from stable_baselines3 import DQN

        torch.set_num_threads(1)  # one worker, one core: torch's default threads fight over a busy machine's cores

        params = {} if learner == "DQN" else rl_zoo_dqn(task.env_id)
        if params is None:
            raise ValueError(f"rl-zoo3 has no tuned DQN for {task.env_id}.")
        return DQN("MlpPolicy", env, seed=seed, **params)
    fe_kwargs = dict(BASES[learner])
    if task.bounds is not None:
        fe_kwargs["observation_bounds"] = task.bounds
    return AdaptiveLinearSarsa(
        "WaveletPolicy", env, seed=seed, policy_kwargs=dict(features_extractor_kwargs=fe_kwargs), **VARIANTS[variant]
    )


def run_random(task: Task, steps: int, seed: int) -> list[tuple[int, float]]:
    """The uniformly random policy's episode ends ``(step, return)`` over ``steps`` steps.

    :param task: the task.
    :param steps: the step budget.
    :param seed: seeds the environment and the action space.
    """
    env = task.make()
    env.reset(seed=seed)
    env.action_space.seed(seed)
    ends, ret = [], 0.0
    for step in range(1, steps + 1):
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        ret += float(reward)
        if terminated or truncated:
            ends.append((step, ret))
            ret = 0.0
            env.reset()
    return ends


def run(task_name: str, learner: str, variant: str, seed: int, steps: int) -> dict[str, Any]:
    """One run: its episode ends, basis size and wall time, as one results row.

    :param task_name: a name of :data:`TASKS`.
    :param learner: ``"random"``, ``"DQN"``, ``"DQN rl-zoo3"`` or a name of :data:`BASES`.
    :param variant: a name of :data:`VARIANTS`.
    :param seed: the seed.
    :param steps: the step budget.
    """
    task = TASKS[task_name]
    start = time.perf_counter()
    n_basis = 0
    if learner == "random":
        ends = run_random(task, steps, seed)
    else:
        model = make_learner(task, learner, variant, seed)
        recorder = EpisodeEnds()
        model.learn(steps, callback=[AdaptationSchedule(), recorder] if variant in RECIPES else recorder)
        ends = recorder.ends
        if isinstance(model, AdaptiveLinearSarsa):
            n_basis = int(model.basis.n_basis)
    return dict(
        task=task_name, learner=learner, variant=variant, seed=seed, steps=steps, ends=ends, n_basis=n_basis,
        wall=time.perf_counter() - start,
    )  # fmt: skip


def row_key(row: dict[str, Any]) -> tuple[str, str, str, int, int]:
    """The identity of a run: (task, learner, variant, seed, steps)."""
    return row["task"], row["learner"], row["variant"], int(row["seed"]), int(row["steps"])


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The runs of a results file (one JSON object a line; a torn last line is skipped)."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def run_missing(
    path: Path, jobs: Iterable[tuple[str, str, str, int, int]], progress: Callable[[dict[str, Any]], None] | None = None
) -> int:
    """Run every job ``(task, learner, variant, seed, steps)`` not yet in ``path``, appending each row when it
    finishes (an interrupted benchmark resumes where it stopped); return how many ran.

    :param path: the results file (JSON lines).
    :param jobs: the runs wanted.
    :param progress: called with each new row.
    """
    done = {row_key(r) for r in read_rows(path)}
    count = 0
    for job in jobs:
        if job in done:
            continue
        row = run(*job)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a") as fh:
            fh.write(json.dumps(row) + "\n")
        done.add(job)
        count += 1
        if progress is not None:
            progress(row)
    return count


def complete_seeds(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of the seeds every task of their (learner, variant) has: a benchmark stopped in the middle of a seed
    (it runs seed by seed) then has every cell of a learner at the same seeds.

    :param rows: the runs, as :func:`run` returns them.
    """
    seeds: dict[tuple[str, str], dict[str, set[int]]] = {}
    for row in rows:
        seeds.setdefault((row["learner"], row["variant"]), {}).setdefault(row["task"], set()).add(int(row["seed"]))
    common = {key: set.intersection(*per_task.values()) for key, per_task in seeds.items()}
    return [row for row in rows if int(row["seed"]) in common[row["learner"], row["variant"]]]


def at_mark(ends: Sequence[Sequence[float]], mark: int) -> float:
    """The mean return of the last :data:`LAST_EPISODES` episodes that ended by step ``mark`` (NaN: none did).

    :param ends: ``(step, return)`` of every finished episode, in order.
    :param mark: the step.
    """
    returns = [r for step, r in ends if step <= mark][-LAST_EPISODES:]
    return float(np.mean(returns)) if returns else math.nan


@dataclass(frozen=True)
class Cell:
    """One (task, learner, variant, mark) over seeds: the per-seed values and their mean and standard error."""

    values: tuple[float, ...]

    @property
    def mean(self) -> float:
        return float(np.mean(self.values)) if self.values else math.nan

    @property
    def se(self) -> float:
        n = len(self.values)
        return float(np.std(self.values, ddof=1) / math.sqrt(n)) if n > 1 else math.nan

    def __str__(self) -> str:
        return f"{self.mean:.1f} ± {self.se:.1f}" if self.values else ""


def cells(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, str, str, int], Cell]:
    """(task, learner, variant, mark) -> :class:`Cell`, over the seeds of ``rows`` whose budget reaches the mark
    (a mark no episode reached by is left out)."""
    values: dict[tuple[str, str, str, int], list[float]] = {}
    for row in rows:
        for mark in MARKS:
            if mark <= row["steps"]:
                v = at_mark(row["ends"], mark)
                if not math.isnan(v):
                    values.setdefault((row["task"], row["learner"], row["variant"], mark), []).append(v)
    return {k: Cell(tuple(v)) for k, v in values.items()}


def welch_p(a: Cell, b: Cell) -> float:
    """Welch's t-test p-value (two-sided) of two cells' means (NaN with fewer than 2 seeds each or no spread)."""
    from scipy.stats import ttest_ind

    if len(a.values) < 2 or len(b.values) < 2 or (np.ptp(a.values) == 0 and np.ptp(b.values) == 0):
        return math.nan
    return float(ttest_ind(a.values, b.values, equal_var=False).pvalue)


def beats(a: Cell, b: Cell) -> bool:
    """``a`` above ``b`` by :data:`MARGIN_SE` standard errors of the difference."""
    se = math.sqrt(np.nan_to_num(a.se) ** 2 + np.nan_to_num(b.se) ** 2)
    return a.mean - b.mean > MARGIN_SE * se


def within(a: Cell, b: Cell) -> bool:
    """``a`` no more than :data:`MARGIN_SE` standard errors of the difference below ``b`` (or above it)."""
    se = math.sqrt(np.nan_to_num(a.se) ** 2 + np.nan_to_num(b.se) ** 2)
    return a.mean >= b.mean - MARGIN_SE * se


def reached(table: dict[tuple[str, str, str, int], Cell]) -> list[int]:
    """The marks of :data:`MARKS` that some cell of ``table`` has."""
    return [m for m in MARKS if any(key[3] == m for key in table)]


def curve_table(table: dict[tuple[str, str, str, int], Cell], rows: Sequence[dict[str, Any]], variant: str) -> str:
    """A Markdown table per task: learner x mark (mean of the last 10 episodes ± s.e. over seeds), seeds, wall time
    and final basis size of one variant (random and DQN rows whatever the variant); marks no run reached are left
    out."""
    marks_run = reached(table)
    out = []
    for task in TASKS:
        present = {r["learner"] for r in rows if r["task"] == task}
        learners = [n for n in ("random", *BASES, "DQN", "DQN rl-zoo3") if n in present]
        if not learners:
            continue
        t = TASKS[task]
        out.append(f"\n**{task}** ({t.half} half, {t.rewards} rewards, {t.source})\n")
        out.append("| learner | " + " | ".join(f"{m // 1000}k" for m in marks_run) + " | seeds | s a run | functions |")
        out.append("|---|" + "---:|" * (len(marks_run) + 3))
        for name in learners:
            v = variant if name in BASES else "default"
            runs = [r for r in rows if (r["task"], r["learner"], r["variant"]) == (task, name, v)]
            if not runs:
                continue
            marks = " | ".join(str(table.get((task, name, v, m), "")) for m in marks_run)
            wall = np.mean([r["wall"] for r in runs])
            size = np.mean([r["n_basis"] for r in runs])
            out.append(f"| {name} | {marks} | {len(runs)} | {wall:.0f} | {size:.0f} |")
    return "\n".join(out)


def targets(table: dict[tuple[str, str, str, int], Cell], variant: str = "default") -> list[str]:
    """The benchmark's targets, one line each with its verdict (``met`` / ``NOT met`` / ``no data``)."""
    lines = []

    def verdict(name: str, checks: list[bool]) -> None:
        state = "no data" if not checks else "met" if all(checks) else "NOT met"
        lines.append(f"- {name}: {state} ({sum(checks)}/{len(checks)} comparisons)")

    checks = []
    for (task, learner, v, mark), cell in table.items():
        if learner in BASES and v == variant and (task, "random", "default", mark) in table:
            checks.append(beats(cell, table[task, "random", "default", mark]))
    verdict("every default learner beats the random policy by 2 s.e. at every mark", checks)
    checks = []
    for (task, learner, v, mark), cell in table.items():
        if learner == "MAWB" and v == variant:
            fixed = [table[task, f, v, mark] for f in FIXED if (task, f, v, mark) in table]
            if fixed:
                checks.append(within(cell, max(fixed, key=lambda c: c.mean)))
    verdict("default MAWB within 2 s.e. of the best fixed basis (or better) at every mark", checks)
    for v in (variant, *RECIPES):
        cart = [table[key] for m in MARKS if m <= 25_000 and (key := ("CartPole-v1", "MAWB", v, m)) in table]
        verdict(
            f"MAWB ({v}) reaches 475 on CartPole-v1 within 25,000 steps",
            [max(c.mean for c in cart) >= 475] if cart else [],
        )
    checks = []
    for (task, learner, v, mark), cell in table.items():
        auto, bounds = ("default", "alpha bounds") if learner in SPLITTING else ("auto", "default")
        if v == auto and (task, learner, bounds, mark) in table:
            checks.append(within(cell, table[task, learner, bounds, mark]))
    verdict('step_size="auto" within 2 s.e. of alpha bounds at every mark', checks)
    wins, tasks = 0, 0
    for task in TASKS:
        last = [m for m in MARKS if (task, "MAWB", variant, m) in table and (task, "DQN", "default", m) in table]
        if last:
            tasks += 1
            wins += table[task, "MAWB", variant, last[-1]].mean > table[task, "DQN", "default", last[-1]].mean
    state = "no data" if not tasks else "met" if wins >= 0.75 * tasks else "NOT met"
    lines.append(f"- default MAWB beats SB3 DQN (defaults) on >= 3/4 of the tasks: {state} ({wins}/{tasks} tasks)")
    better = []
    for task in TASKS:
        last = [
            m for m in MARKS if (task, "MAWB", variant, m) in table and (task, "DQN rl-zoo3", "default", m) in table
        ]
        if last:
            zoo, mawb = table[task, "DQN rl-zoo3", "default", last[-1]], table[task, "MAWB", variant, last[-1]]
            if beats(zoo, mawb):
                better.append(f"{task} ({zoo} against {mawb} at {last[-1] // 1000}k)")
    lines.append("- rl-zoo3's tuned DQN above default MAWB by 2 s.e. on: " + ("; ".join(better) or "no task"))
    return lines


def variant_table(
    table: dict[tuple[str, str, str, int], Cell], learners: Sequence[str], halves: Sequence[str] = ("choose",)
) -> str:
    """The choice of the defaults: every variant measured, per task of ``halves`` and learner, at every mark, with
    Welch's p against the chosen default (every variant present in ``table``, in order of appearance; a learner
    with no variant but the default is left out).

    :param table: the cells.
    :param learners: names of :data:`BASES`.
    :param halves: the halves of :data:`TASKS` shown (the defaults are chosen on ``"choose"``).
    """
    marks_run = reached(table)
    out = ["| task | learner | variant | " + " | ".join(f"{m // 1000}k" for m in marks_run) + " |",
           "|---|---|---|" + "---:|" * len(marks_run)]  # fmt: skip
    for task, t in TASKS.items():
        if t.half not in halves:
            continue
        for learner in learners:
            variants = dict.fromkeys(key[2] for key in table if key[:2] == (task, learner))
            for v in variants if len(variants) > 1 else ():
                marks = []
                for m in marks_run:
                    cell = table.get((task, learner, v, m))
                    base = table.get((task, learner, "default", m))
                    if cell is None:
                        marks.append("")
                        continue
                    p = welch_p(cell, base) if base is not None and v != "default" else math.nan
                    marks.append(str(cell) + ("" if math.isnan(p) else f" (p {p:.2f})"))
                if any(marks):
                    out.append(f"| {task} | {learner} | {v} | " + " | ".join(marks) + " |")
    return "\n".join(out)
