"""Steps per second of AdaptiveLinearSarsa.learn() against the bare env, the VecEnv limit and DQN, side by side."""

from __future__ import annotations

import argparse
from functools import partial

import numpy as np
from stable_baselines3 import DQN

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.experiments.throughput import bare_rate, floor_rate, learn_rate, vecenv_rate

#: name -> features_extractor_kwargs of the AdaptiveLinearSarsa configurations measured
CONFIGS: dict[str, dict] = {
    "bspline o2 s2": dict(basis="fixed", family="bspline", order=2, scale=2),
    "fourier o5": dict(basis="fixed", family="fourier", order=5),
    "tiles 6x6": dict(basis="fixed", family="tiles", n_tiles=6),
    "AWR default (adapting)": dict(basis="awr"),
    "MAWB default (adapting)": dict(basis="mawb"),
    "MAWB 5.0/0.1 per-action (adapting)": dict(
        basis="mawb", split_tolerance=5.0, conjunction_tolerance=0.1, per_action=True
    ),
    "MAWB 5.0/0.1 shared (adapting)": dict(
        basis="mawb", split_tolerance=5.0, conjunction_tolerance=0.1, per_action=False
    ),
    "MAWB 0.5/0.1 per-action (adapting)": dict(
        basis="mawb", split_tolerance=0.5, conjunction_tolerance=0.1, per_action=True
    ),
    "MAWB 0.5/0.1 shared (adapting)": dict(
        basis="mawb", split_tolerance=0.5, conjunction_tolerance=0.1, per_action=False
    ),
}
BARE, LIMIT = "bare env (random actions)", "VecEnv limit (random actions)"
#: (env id, configuration) -> the least ratio to the VecEnv limit it should reach
TARGETS: dict[tuple[str, str], float] = {
    ("MountainCar-v0", "bspline o2 s2"): 0.8,
    ("Acrobot-v1", "bspline o2 s2"): 0.5,
    ("MountainCar-v0", "MAWB 5.0/0.1 per-action (adapting)"): 0.6,
    ("MountainCar-v0", "MAWB 5.0/0.1 shared (adapting)"): 0.6,
}
#: the floor row: the limit plus entering the step's compiled call (no work), for this basis (``learn`` without a
#: callback skips SB3's per-step callback calls)
FLOOR_CONFIG = "bspline o2 s2"
FLOOR = f"floor for {FLOOR_CONFIG}: limit + entering the one compiled call"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--envs", nargs="+", default=["MountainCar-v0", "Acrobot-v1"])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per measurement")
    parser.add_argument("--dqn-steps", type=int, default=5_000, help="steps for DQN (it is slow); 0 skips it")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per cell; the median is reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--configs", nargs="*", default=list(CONFIGS), help=f"a subset of {list(CONFIGS)}")
    args = parser.parse_args()

    verdicts: list[str] = []
    print("| env | learner | steps per CPU s | ratio to VecEnv limit | ratio to bare env | basis functions at end |")
    print("|---|---|---:|---:|---:|---:|")
    for env_id in args.envs:
        rows: dict[str, list[tuple[float, int]]] = {BARE: [], LIMIT: [], FLOOR: []}
        rows.update({f"AdaptiveLinearSarsa {name}": [] for name in args.configs})
        if args.dqn_steps:
            rows["SB3 DQN"] = []
        for _ in range(args.repeats):  # interleave so that machine noise hits every row alike
            rows[BARE].append((bare_rate(env_id, args.steps, args.seed), 0))
            rows[LIMIT].append((vecenv_rate(env_id, args.steps, args.seed), 0))
            floor_model = partial(
                AdaptiveLinearSarsa, "WaveletPolicy", env_id, seed=args.seed,
                policy_kwargs=dict(features_extractor_kwargs=CONFIGS[FLOOR_CONFIG]),
            )  # fmt: skip
            rows[FLOOR].append((floor_rate(floor_model, args.steps, args.seed), 0))
            for name in args.configs:
                kwargs = CONFIGS[name]
                sarsa = partial(
                    AdaptiveLinearSarsa, "WaveletPolicy", env_id, seed=args.seed,
                    policy_kwargs=dict(features_extractor_kwargs=kwargs),
                )  # fmt: skip
                rows[f"AdaptiveLinearSarsa {name}"].append(learn_rate(sarsa, args.steps))
            if args.dqn_steps:
                rows["SB3 DQN"].append(learn_rate(partial(DQN, "MlpPolicy", env_id, seed=args.seed), args.dqn_steps))
        bare = float(np.median([r for r, _ in rows[BARE]]))
        limit = float(np.median([r for r, _ in rows[LIMIT]]))
        for name, results in rows.items():
            rate = float(np.median([r for r, _ in results]))
            size = int(np.median([n for _, n in results]))
            print(
                f"| {env_id} | {name} | {rate:,.0f} | {rate / limit:.2f} | {rate / bare:.2f} | {size or ''} |",
                flush=True,
            )
            target = TARGETS.get((env_id, name.removeprefix("AdaptiveLinearSarsa ")))
            if target is not None:
                verdicts.append(f"{env_id} {name}: {rate / limit:.2f}x the limit, target >= {target}x: "
                                f"{'met' if rate / limit >= target else 'NOT met'}")  # fmt: skip
    print("\n" + "\n".join(verdicts))


if __name__ == "__main__":
    main()
