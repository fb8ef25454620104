"""Benchmark: environment steps per second of every sb3_mawb domain (random actions), as a markdown table."""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

import gymnasium as gym

import sb3_mawb  # noqa: F401  (registers the environments)

ENVIRONMENTS: list[tuple[str, dict]] = [
    ("MountainCar-v0", {}),
    ("Acrobot-v1", {}),
    ("Acrobot4D-v0", {}),
    ("DiscontinuousRoom-v0", {}),
    ("MountainCar3D-v0", {}),
    ("Pinball-v0", {}),
    ("PinballMedium-v0", {}),
    ("PinballHard-v0", {}),
    *[("NLaneCar-v0", {"n_lanes": n}) for n in (9, 19, 49, 99)],
    *[("NLaneCarHighway-v0", {"n_lanes": n}) for n in (9, 19, 49, 99)],
]
"""(registered id, gym.make kwargs) of every row."""


def measure(env_id: str, kwargs: dict, seconds: float, max_steps: int, seed: int) -> tuple[int, float]:
    """Step ``env_id`` with random actions (resetting at episode ends) for ``seconds`` or ``max_steps`` steps.

    Construction and the first reset are not timed; resets inside the loop are.

    :return: number of steps taken and the elapsed time [s].
    """
    env = gym.make(env_id, **kwargs)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    steps = 0
    start = time.perf_counter()
    elapsed = 0.0
    while elapsed < seconds and steps < max_steps:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
        elapsed = time.perf_counter() - start
    env.close()
    return steps, elapsed


def main() -> None:
    """Parse the arguments, measure every row, print the markdown table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3.0, help="time budget of each row [s] (default 3)")
    parser.add_argument("--max-steps", type=int, default=100_000, help="step cap of each row (default 100000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and of the random actions")
    args = parser.parse_args()
    print(f"Random actions, seed {args.seed}, about {args.seconds:g} s per row.\n")
    print("| environment | kwargs | steps | seconds | steps/s |")
    print("|---|---|---:|---:|---:|")
    for env_id, kwargs in ENVIRONMENTS:
        described = ", ".join(f"{k}={v}" for k, v in kwargs.items())
        try:
            steps, elapsed = measure(env_id, kwargs, args.seconds, args.max_steps, args.seed)
        except Exception as error:  # a domain still being written must not stop the table
            message = f"{type(error).__name__}: {error}".replace("|", "/").replace("\n", " ")[:120]
            print(f"| {env_id} | {described} | - | - | error: {message} |", flush=True)
            continue
        print(f"| {env_id} | {described} | {steps} | {elapsed:.2f} | {steps / elapsed:,.0f} |", flush=True)


if __name__ == "__main__":
    main()
