"""Draw a model's greedy value function, policy and basis after MAWB's adaptive phase on a 2-D domain."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from sb3_mawb import AdaptiveLinearSarsa  # noqa: E402
from sb3_mawb.callbacks import AdaptationSchedule  # noqa: E402
from sb3_mawb.plotting import plot_basis_histogram, plot_value_function  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--env", default="MountainCar-v0")
    parser.add_argument("--basis", default="mawb")
    parser.add_argument("--scale", type=int, default=1)
    parser.add_argument("--adaptive-episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--labels", nargs=2, default=("position", "velocity"))
    parser.add_argument("--out", type=Path, default=Path("docs/img/mountain_car_mawb_basis.png"))
    parser.add_argument("--histogram", type=Path, help="also draw the basis histogram here")
    args = parser.parse_args()

    model = AdaptiveLinearSarsa(
        "WaveletPolicy",
        args.env,
        seed=args.seed,
        policy_kwargs=dict(
            features_extractor_kwargs=dict(basis=args.basis, family="bspline", order=2, scale=args.scale)
        ),
    )
    schedule = AdaptationSchedule(n_episodes=args.adaptive_episodes)
    model.learn(10**9, callback=[schedule, _StopWhenFrozen()])
    basis = model.policy.features_extractor.basis
    title = (f"{args.basis} after {args.adaptive_episodes} episodes: {basis.n_basis} functions "
             f"({basis.n_splits} splits, {basis.n_conjunctions} conjunctions)")  # fmt: skip
    fig = plot_value_function(model, labels=tuple(args.labels), title=title)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100)
    print(f"{title}\nplot: {args.out}")
    if args.histogram:
        plot_basis_histogram(model).savefig(args.histogram, dpi=100)


class _StopWhenFrozen(BaseCallback):
    """Stop learning once the schedule has frozen the basis."""

    def _on_step(self) -> bool:
        return self.model.policy.features_extractor.basis.adapting


if __name__ == "__main__":
    main()
