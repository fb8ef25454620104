"""Defaults on tasks nobody tuned for: run the benchmark of sb3_mawb.experiments.defaults (resumable), print its
tables and targets.

  python scripts/bench_defaults.py --tasks choose --learners MAWB "B-spline o2 s2" --variants all --runs 3
  python scripts/bench_defaults.py --learners random MAWB AWR IBFDD "B-spline o2 s2" "Fourier o3" DQN "DQN rl-zoo3" \
      --also "B-spline o2 s2:auto" "MAWB:recipe" --runs 10
  python scripts/bench_defaults.py --report
  python scripts/bench_defaults.py --report --tasks highway-fast-v0 merge-v0  # their seeds only (5,000 steps a run)
"""

from __future__ import annotations

from pathlib import Path

from sb3_mawb.experiments import cli
from sb3_mawb.experiments import defaults as bench


def main() -> None:
    parser = cli.parser(__doc__)
    parser.add_argument("--tasks", nargs="+", default=["all"], help="task ids, or 'all' / 'choose' / 'held-out'")
    parser.add_argument("--learners", nargs="+", default=[], help="random, DQN, 'DQN rl-zoo3' or a basis name")
    parser.add_argument("--variants", nargs="+", default=["default"], help="names of VARIANTS, or 'all'")
    parser.add_argument("--also", nargs="+", default=[], help="more runs as LEARNER:VARIANT, e.g. 'MAWB:recipe'")
    cli.add_runs(parser, 10)
    parser.add_argument("--first-run", type=int, default=0, help="the first run's index (its seed)")
    parser.add_argument("--steps", type=int, default=0, help="the step budget of every run (0: each task's own)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_defaults.jsonl"), help="the JSON-lines records")
    parser.add_argument(
        "--report", action="store_true", help="print the tables and targets of what has finished (of --tasks)"
    )
    args = parser.parse_args()
    names = list(bench.TASKS) if args.tasks == ["all"] else args.tasks
    if args.tasks in (["choose"], ["held-out"]):
        names = [n for n, t in bench.TASKS.items() if t.half == args.tasks[0]]
    variants = list(bench.VARIANTS) if args.variants == ["all"] else args.variants
    jobs = []  # seed by seed, so that a stopped benchmark has every cell at the same number of seeds
    for seed in range(args.first_run, args.first_run + args.runs):
        for task in names:
            for learner in args.learners:
                if learner == "DQN rl-zoo3" and bench.rl_zoo_dqn(bench.TASKS[task].env_id) is None:
                    continue
                for variant in variants if learner in bench.BASES else ["default"]:
                    jobs.append((task, learner, variant, seed, args.steps or bench.TASKS[task].steps))
            for learner, variant in (pair.split(":") for pair in args.also):
                jobs.append((task, learner, variant, seed, args.steps or bench.TASKS[task].steps))

    def show(row: dict) -> None:
        marks = [f"{bench.at_mark(row['ends'], m):.1f}" for m in bench.MARKS if m <= row["steps"]]
        print(row["task"], row["learner"], row["variant"], row["seed"], *marks, f"{row['wall']:.0f}s", flush=True)

    bench.run_missing(args.out, jobs, show)
    if args.report:
        rows = bench.complete_seeds([r for r in bench.read_rows(args.out) if r["task"] in names])
        table = bench.cells(rows)
        print(bench.curve_table(table, rows, "default"))
        print("\nChoosing the defaults (choose half):\n")
        print(bench.variant_table(table, list(bench.BASES)))
        print("\nVariants on the held-out half (reported, not chosen on):\n")
        print(bench.variant_table(table, list(bench.BASES), ("held-out",)))
        print("\nTargets:")
        print("\n".join(bench.targets(table)))


if __name__ == "__main__":
    main()
