"""Run the thesis' experiment grids (SPEC section 14) over seeds, locally or on Ray, into per-task CSV files."""

from __future__ import annotations

import argparse
import csv
import os
import re
import sys
import time
import zlib
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))

from experiments import EXPERIMENTS, Config, grid  # noqa: E402

import sb3_mawb  # noqa: E402,F401  (registers the domains)
from sb3_mawb import AdaptiveLinearSarsa  # noqa: E402
from sb3_mawb.callbacks import AdaptationSchedule, EpisodeRecorder  # noqa: E402

#: the columns of every results file, in order
COLUMNS = ("experiment", "domain", "config", "seed", "episode", "return", "length", "n_basis", "wall_time")


def task_seed(config: Config, index: int) -> int:
    """The seed of run ``index`` of ``config``: a CRC32 of the configuration key and the index (< 2^31)."""
    return zlib.crc32(f"{config.key}#{index}".encode()) & 0x7FFFFFFF


def slug(text: str) -> str:
    """A file-name-safe version of a label (``"B-spline o2 s1 (4)"`` -> ``"B-spline_o2_s1_4"``)."""
    return re.sub(r"[^A-Za-z0-9+.-]+", "_", text).strip("_")


def task_path(results: Path, config: Config, index: int) -> Path:
    """Where run ``index`` of ``config`` is written: ``results/experiment/domain/label/seedNNN.csv``."""
    return results / config.experiment / config.domain / slug(config.label) / f"seed{index:03d}.csv"


def make_model(config: Config, seed: int) -> AdaptiveLinearSarsa:
    """The learner of one run: the configuration's environment (gymnasium's episode cap unless the protocol
    sets one), basis and Sarsa keywords, seeded with ``seed``."""
    kwargs: dict[str, Any] = dict(config.protocol.env_kwargs)
    if config.protocol.max_episode_steps is not None:
        kwargs["max_episode_steps"] = config.protocol.max_episode_steps
    env = gym.make(config.domain, **kwargs)
    return AdaptiveLinearSarsa(
        "WaveletPolicy",
        env,
        seed=seed,
        policy_kwargs=dict(features_extractor_kwargs=dict(config.extractor_kwargs)),
        **config.algorithm_kwargs,
    )


def run_task(config: Config, index: int, results: str) -> str:
    """Train run ``index`` of ``config`` for its protocol and write its per-episode records; return the path.

    Adaptive bases adapt for ``protocol.adaptive_episodes`` episodes and are then frozen by
    :class:`sb3_mawb.callbacks.AdaptationSchedule` (SPEC section 11). The file is written to a temporary name
    and renamed, so an interrupted run leaves no partial file and a finished one is never redone.
    """
    path = task_path(Path(results), config, index)
    if path.exists():
        return str(path)
    seed = task_seed(config, index)
    model = make_model(config, seed)
    recorder = EpisodeRecorder(config.protocol.episodes)
    callbacks: list[BaseCallback] = [recorder]
    if model.policy.features_extractor.basis.adaptive:
        callbacks.insert(0, AdaptationSchedule(n_episodes=config.protocol.adaptive_episodes))
    model.learn(total_timesteps=10**12, callback=CallbackList(callbacks))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for episode, ret, length, n_basis, wall in recorder.rows:
            writer.writerow(
                [config.experiment, config.domain, config.label, index, episode, repr(ret), length, n_basis,
                 f"{wall:.6f}"]
            )  # fmt: skip
    os.replace(tmp, path)
    return str(path)


def select(
    experiment: str,
    domains: Sequence[str] | None = None,
    configs: Sequence[str] | None = None,
    episodes: int | None = None,
) -> list[Config]:
    """The configurations of ``experiment`` restricted to ``domains`` and ``configs`` (labels), with the episode
    count replaced by ``episodes`` if given (the adaptive phase is kept, cut to ``episodes``)."""
    chosen = grid(experiment)
    if domains:
        unknown = sorted(set(domains) - {c.domain for c in chosen})
        if unknown:
            raise ValueError(f"{experiment} has no domain(s) {unknown}; it has {sorted({c.domain for c in chosen})}.")
        chosen = [c for c in chosen if c.domain in domains]
    if configs:
        unknown = sorted(set(configs) - {c.label for c in chosen})
        if unknown:
            raise ValueError(f"{experiment} has no config(s) {unknown}; it has {sorted({c.label for c in chosen})}.")
        chosen = [c for c in chosen if c.label in configs]
    if episodes is not None:
        if episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {episodes}.")
        chosen = [
            Config(
                c.experiment, c.domain, c.label, c.algorithm_kwargs, c.extractor_kwargs,
                type(c.protocol)(
                    episodes, min(c.protocol.adaptive_episodes, episodes), c.protocol.env_kwargs,
                    c.protocol.max_episode_steps,
                ),
            )
            for c in chosen
        ]  # fmt: skip
    return chosen


def run_all(
    configs: Iterable[Config],
    runs: int,
    results: Path,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
) -> tuple[int, int]:
    """Run every (configuration, seed index < ``runs``) whose file is missing; return (run, skipped) counts.

    :param backend: ``"local"`` (a ``ProcessPoolExecutor`` of ``workers`` processes) or ``"ray"``
        (``ray.init(address=ray_address)``, or a local Ray with ``num_cpus=workers``). On a cluster, every node
        needs this repository at the same path and ``results`` on a shared file system.
    """
    if backend not in ("local", "ray"):
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}.")
    if runs < 1 or workers < 1:
        raise ValueError(f"--runs and --workers must be >= 1, got {runs} and {workers}.")
    results = Path(results).resolve()
    tasks = [(c, i) for c in configs for i in range(runs)]
    todo = [(c, i) for c, i in tasks if not task_path(results, c, i).exists()]
    skipped = len(tasks) - len(todo)
    bar = tqdm(total=len(todo), desc="tasks", unit="task", disable=not progress)
    if backend == "local":
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_task, c, i, str(results)) for c, i in todo]
            for future in as_completed(futures):
                future.result()
                bar.update()
    else:
        import ray

        if not ray.is_initialized():
            # the workers import this file and experiments.py by name: put scripts/ on their path
            paths = [str(Path(__file__).resolve().parent), os.environ.get("PYTHONPATH", "")]
            runtime_env = {"env_vars": {"PYTHONPATH": os.pathsep.join(p for p in paths if p)}}
            if ray_address:
                ray.init(address=ray_address, runtime_env=runtime_env)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env)
        remote = ray.remote(run_task)
        pending = [remote.remote(c, i, str(results)) for c, i in todo]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            ray.get(done)
            bar.update(len(done))
    bar.close()
    return len(todo), skipped


def main(argv: Sequence[str] | None = None) -> None:
    """Command line: see the module docstring and ``--help``."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--experiment", required=True, choices=EXPERIMENTS)
    parser.add_argument("--runs", type=int, default=10, help="seeds per configuration (the thesis: 100)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--backend", choices=("local", "ray"), default="local")
    parser.add_argument("--ray-address", default=None, help="an existing Ray cluster (default: a local Ray)")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--domains", nargs="*", default=None)
    parser.add_argument("--configs", nargs="*", default=None, help="configuration labels (default: all)")
    parser.add_argument("--episodes", type=int, default=None, help="override the protocol's episode count")
    args = parser.parse_args(argv)
    configs = select(args.experiment, args.domains, args.configs, args.episodes)
    start = time.perf_counter()
    ran, skipped = run_all(configs, args.runs, args.results, args.workers, args.backend, args.ray_address)
    print(
        f"{args.experiment}: {len(configs)} configurations x {args.runs} runs: {ran} run, {skipped} already done "
        f"(skipped), {time.perf_counter() - start:.1f} s; results under {args.results}/{args.experiment}/"
    )


if __name__ == "__main__":
    main()
