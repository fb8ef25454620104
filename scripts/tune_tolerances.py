"""Tune the tolerances of chapters 5-7 per domain by the thesis' own rule (sb3_mawb.experiments.tuning)."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from sb3_mawb.experiments import DOMAINS
from sb3_mawb.experiments.grids import TUNED_TOLERANCES_FILE
from sb3_mawb.experiments.tuning import outcome_rows, tune_domains, write_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--domains", nargs="+", default=list(DOMAINS))
    parser.add_argument("--seeds", type=int, default=3, help="runs per tolerance; their median size counts")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--results", type=Path, default=Path("results"), help="the runs go to RESULTS/tune/")
    parser.add_argument(
        "--write", action="store_true", help=f"store the tuned values in {TUNED_TOLERANCES_FILE.name} (the grids')"
    )
    args = parser.parse_args()
    start = time.perf_counter()
    outcomes = tune_domains(args.domains, args.seeds, args.results, args.workers, progress=True)
    print("\n".join(outcome_rows(outcomes)))
    print(f"\n{len(outcomes)} tolerances on {len(args.domains)} domains, {args.seeds} seeds each, "
          f"{time.perf_counter() - start:.0f} s; runs under {args.results}/tune/")  # fmt: skip
    if args.write:
        write_table(outcomes)
        print(f"written to {TUNED_TOLERANCES_FILE}")


if __name__ == "__main__":
    main()
