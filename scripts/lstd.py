"""Print table 3.7: residual norms of linear value functions on random-policy samples (sb3_mawb.experiments.lstd)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from sb3_mawb.experiments.grids import DOMAINS
from sb3_mawb.experiments.lstd import FEATURES, LSTD_BASES, RESIDUALS, lstd_table, markdown


def main(argv: Sequence[str] | None = None) -> None:
    """Print table 3.7 (and the relative residuals) for the five domains."""
    parser = argparse.ArgumentParser(
        description=__doc__,
        epilog="residuals: " + "; ".join(f"{k}: {v}" for k, v in RESIDUALS.items())
        + ". features: " + "; ".join(f"{k}: {v}" for k, v in FEATURES.items()) + ".",
    )  # fmt: skip
    parser.add_argument("--domains", nargs="*", default=list(DOMAINS))
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--chain-length", type=int, default=50, help="1: independent transitions from the start")
    parser.add_argument("--ridge", type=float, default=0.01)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gamma", type=float, default=1.0, help="discount (the thesis: 1)")
    parser.add_argument(
        "--residual", choices=list(RESIDUALS), default="brm",
        help="how the weights are found (default brm: the one whose magnitudes match table 3.7, docs/RESULTS.md)",
    )  # fmt: skip
    parser.add_argument("--features", choices=list(FEATURES), default="state")
    args = parser.parse_args(argv)
    table = lstd_table(
        args.domains, args.samples, args.chain_length, args.ridge, args.seed, args.gamma, args.residual, args.features
    )
    print(
        f"Table 3.7: ||r + gamma Phi' w - Phi w||_2 over {args.samples} random-policy samples in "
        f"{args.chain_length}-step chains, 6 functions per dimension, w by {args.residual!r} "
        f"({RESIDUALS[args.residual]}), {args.features} features, ridge {args.ridge}, gamma {args.gamma}\n"
    )
    print(markdown(table, args.domains))
    print("\nRelative LSTD residual ||A w - b|| / ||b|| (distance from the unregularised fixed point):\n")
    labels = list(LSTD_BASES)
    print("| domain | " + " | ".join(labels) + " |\n|---|" + "---:|" * len(labels))
    for domain in args.domains:
        print(f"| {domain} | " + " | ".join(f"{table[(domain, lab)].relative_residual:.2e}" for lab in labels) + " |")


if __name__ == "__main__":
    main()
