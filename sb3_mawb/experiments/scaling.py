"""The scaling sweep on the n-lane car (section 7.4.6, figures 7.15-7.16): timed runs, the env alone, references."""

from __future__ import annotations

import json
import resource
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_mawb.envs.car import IDLE, scripted_action
from sb3_mawb.experiments.grids import Config, grid
from sb3_mawb.experiments.runner import make_model, task_seed
from sb3_mawb.experiments.throughput import bare_rate, clock
from sb3_mawb.experiments.training import episode_cap, learn_episodes

#: timings of the environment alone in each timed run, one before the learner and the rest after it: the learner's
#: seconds are divided by the environment's at the median of their rates (a single timing after the learner moved
#: the ratio by a third from one run of the same code to the next)
ENV_TIMINGS = 3
#: the two forms of the sweep: the thesis' (one basis per action, the car's tuned tolerances) and the defaults
MODES = {"thesis": "scaling", "default": "scaling_tuning_free"}
#: a reference driver: ``(observation, env) -> action``
Driver = Callable[[np.ndarray, gym.Env], int]
#: the reference policies every width is measured against: the scripted driver (the ceiling), a driver that never
#: changes lanes (the floor a learner must beat) and uniformly random actions
REFERENCES: dict[str, Driver] = {
    "scripted": lambda obs, env: scripted_action(obs, env.get_wrapper_attr("n_lanes")),
    "never changing lanes": lambda obs, env: IDLE,
    "random": lambda obs, env: int(env.action_space.sample()),
}


def sweep(mode: str, dims: Iterable[int] | None = None) -> list[Config]:
    """The sweep's configurations of ``mode`` (a key of :data:`MODES`), one per width, optionally only ``dims``.

    :param mode: ``"thesis"`` or ``"default"``.
    :param dims: state dimensions to keep (``n_lanes + 1``: 10, 20, ..., 100); all when None.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {list(MODES)}, got {mode!r}.")
    keep = None if dims is None else set(dims)
    return [c for c in grid(MODES[mode]) if keep is None or c.protocol.env_kwargs["n_lanes"] + 1 in keep]


def drive(n_lanes: int, policy: Driver, seed: int) -> dict[str, float]:
    """One episode (1,000 steps, the registered cap) of ``policy`` on ``NLaneCar-v0`` with ``n_lanes`` lanes: its
    return, steps on a shoulder, collisions, lane changes and mean lane coordinate (0 left shoulder, 1 right).

    :param n_lanes: the road lanes.
    :param policy: a :data:`Driver`.
    :param seed: seeds the env and its action space.
    """
    env = gym.make("NLaneCar-v0", n_lanes=n_lanes)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    total, shoulder, collisions, changes, positions = 0.0, 0, 0, 0, []
    done = False
    while not done:
        action = int(policy(obs, env))
        obs, reward, terminated, truncated, info = env.step(action)
        lane = int(round(obs[-1] * (n_lanes + 1)))
        total += float(reward)
        shoulder += lane in (0, n_lanes + 1)
        collisions += int(info["collision"])
        changes += action != IDLE
        positions.append(obs[-1])
        done = terminated or truncated
    position = float(np.mean(positions))
    return dict(ret=total, shoulder=shoulder, collisions=collisions, changes=changes, position=position)


def timed_run(mode: str, config: Config, index: int) -> dict[str, Any]:
    """Run ``index`` of one width of ``mode``'s sweep, measured: the learner's CPU seconds for its episodes
    (adapting throughout, the compiled kernels loaded before the timed part), the environment alone for as many steps
    (:func:`~sb3_mawb.experiments.throughput.bare_rate` in the same process and on the same clock, :data:`ENV_TIMINGS`
    times around the learner, at their median rate; each timing in ``env_timings``), the process' peak resident
    memory, the final basis size and candidates, and the return of every episode. Both sides are timed in CPU seconds
    of the process (:data:`~sb3_mawb.experiments.throughput.clock`): on a shared machine wall time moves with the
    load, and a ratio of wall time to CPU time measures the load, not the learner.

    :param mode: a key of :data:`MODES` (the two modes' configurations share their labels).
    :param config: one width of :func:`sweep` of ``mode``.
    :param index: the run (its seed is :func:`~sb3_mawb.experiments.runner.task_seed`).
    """
    from sb3_mawb.callbacks import AdaptationSchedule, EpisodeRecorder

    warm = make_model(config, 0)
    warm.learn(200)
    n_lanes = int(config.protocol.env_kwargs["n_lanes"])
    bound = config.protocol.episodes * episode_cap(warm)
    rates = [bare_rate("NLaneCar-v0", bound, index, n_lanes=n_lanes)]
    start = clock()
    model = make_model(config, task_seed(config, index))
    recorder = EpisodeRecorder()
    schedule = AdaptationSchedule(n_episodes=config.protocol.adaptive_episodes)
    learn_episodes(model, config.protocol.episodes, [schedule, recorder])
    seconds = clock() - start
    steps = int(model.num_timesteps)
    rates += [bare_rate("NLaneCar-v0", steps, index, n_lanes=n_lanes) for _ in range(ENV_TIMINGS - 1)]
    basis = model.policy.features_extractor.basis
    return {
        "mode": mode,
        "label": config.label,
        "run": index,
        "dims": n_lanes + 1,
        "seconds": seconds,
        "env_seconds": steps / float(np.median(rates)),
        "env_timings": [steps / rate for rate in rates],
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "n_basis": int(basis.n_basis),
        "n_candidates": int(basis.sizes().get("n_candidates", 0)),
        "returns": [float(row[1]) for row in recorder.rows],
        "steps": steps,
    }


def reference_row(dims: int, episodes: int) -> dict[str, Any]:
    """The return of each of :data:`REFERENCES` over ``episodes`` episodes (seeds 0, 1, ...) at ``dims`` state
    dimensions.

    :param dims: state dimensions (``n_lanes + 1``).
    :param episodes: episodes per policy.
    """
    returns = {name: [drive(dims - 1, policy, seed)["ret"] for seed in range(episodes)] for name, policy in
               REFERENCES.items()}  # fmt: skip
    return {"label": "references", "dims": dims, "returns": returns}


def load_records(path: Path) -> list[dict[str, Any]]:
    """The records appended to ``path`` (one JSON object a line; none if it does not exist)."""
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def append_record(path: Path, record: dict[str, Any]) -> None:
    """Append ``record`` to ``path`` as one JSON line (the sweep resumes from what is there)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")


def mean_se(values: Iterable[float]) -> tuple[float, float]:
    """The mean and standard error (0 for one value) of ``values``."""
    x = np.asarray(list(values), dtype=np.float64)
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else 0.0


def table(records: list[dict[str, Any]], mode: str) -> list[dict[str, Any]]:
    """Per width of ``mode``'s runs among ``records``: mean ± s.e. of the learner's seconds, its ratio to the env
    alone, peak memory, basis size, candidates and the return of the last episode; the reference policies' mean
    return ± s.e. beside it, and the learner's margin over never changing lanes in units of the s.e. of the
    difference.

    :param records: :func:`timed_run` and :func:`reference_row` records.
    :param mode: a key of :data:`MODES`.
    """
    refs = {r["dims"]: r["returns"] for r in records if r["label"] == "references"}
    mine = [r for r in records if r.get("mode") == mode]
    rows = []
    for dims in sorted({r["dims"] for r in mine}):
        runs = [r for r in mine if r["dims"] == dims]
        final = mean_se(r["returns"][-1] for r in runs)
        row: dict[str, Any] = {
            "dims": dims,
            "runs": len(runs),
            "seconds": mean_se(r["seconds"] for r in runs),
            "ratio": mean_se(r["seconds"] / r["env_seconds"] for r in runs),
            "peak_mib": max(r["peak_mib"] for r in runs),
            "n_basis": mean_se(r["n_basis"] for r in runs)[0],
            "n_candidates": mean_se(r["n_candidates"] for r in runs)[0],
            "final": final,
        }
        for name, returns in refs.get(dims, {}).items():
            row[name] = mean_se(returns)
        if "never changing lanes" in row:
            floor = row["never changing lanes"]
            row["margin"] = (final[0] - floor[0]) / max(np.hypot(final[1], floor[1]), 1e-12)
        rows.append(row)
    return rows


def exponent(rows: list[dict[str, Any]]) -> float:
    """The exponent ``p`` of the least-squares fit ``log seconds = p log D + c`` over :func:`table`'s rows (the
    learner's CPU seconds against the state dimensions D; figure 7.15, where the thesis reads "quadratic"); NaN for
    fewer than two widths."""
    if len(rows) < 2:
        return float("nan")
    dims = np.log([row["dims"] for row in rows])
    return float(np.polyfit(dims, np.log([row["seconds"][0] for row in rows]), 1)[0])


def plot(rows: list[dict[str, Any]], path: Path, title: str) -> Path:
    """Figures 7.15 and 7.16 from :func:`table`'s rows, side by side: the learner's CPU seconds per width (mean ±
    s.e.) with the fitted power law of :func:`exponent`, and the return of the last episode (mean ± s.e.) beside the
    returns of :data:`REFERENCES`, as a PNG at ``path``.

    :param rows: :func:`table`'s rows of one mode.
    :param path: the PNG to write (its folder is made).
    :param title: the figure's title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = np.array([row["dims"] for row in rows], dtype=np.float64)
    seconds, seconds_se = np.array([row["seconds"] for row in rows]).T
    final, final_se = np.array([row["final"] for row in rows]).T
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    left.errorbar(dims, seconds, yerr=seconds_se, marker="o", capsize=3, label="MAWB")
    p = exponent(rows)
    if np.isfinite(p):
        c = np.polyfit(np.log(dims), np.log(seconds), 1)[1]
        left.plot(dims, np.exp(c) * dims**p, "--", color="grey", label=f"fit: D^{p:.2f}")
    left.set(xlabel="state dimensions", ylabel="learner CPU seconds, 20 x 1000 steps", title="time")
    right.errorbar(dims, final, yerr=final_se, marker="o", capsize=3, color="tab:green", label="MAWB")
    for name, style in zip(REFERENCES, (":", "--", "-."), strict=True):
        if all(name in row for row in rows):
            ref = np.array([row[name][0] for row in rows])
            right.plot(dims, ref, style, color="grey", label=name)
    right.set(xlabel="state dimensions", ylabel="return of the last episode", title="return")
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
