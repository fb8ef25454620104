"""Why the car's return falls with dimension: the scaling sweep with one change at a time (sb3_mawb.experiments.
scaling_variants), one JSON line per run; or where the sweep's policy drives, the reference policies, or Sarsa on
the hand-laid lane structure, with and without the start's distance atoms; or where the lane x distance
conjunctions' evidence stands against the tuning-free boundary over a run of the default mode (or a cross-split's);
or the default mode with every distance function cross-split by the lane functions by hand at one step."""

from sb3_mawb.experiments import cli
from sb3_mawb.experiments.scaling import MODES
from sb3_mawb.experiments.scaling_variants import (
    CROSS_SPLIT_AFTER,
    CROSS_SPLIT_PRODUCTS,
    HAND_BASES,
    HAND_DISTANCE_SCALE,
    VARIANTS,
    cross_split_run,
    diagnose,
    evidence_trace,
    hand_basis_run,
    references,
    variants,
)

if __name__ == "__main__":
    import json

    parser = cli.parser(__doc__)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS, help="the variants run")
    parser.add_argument("--dims", type=int, nargs="+", default=[10, 50, 100], help="state dimensions (lanes + 1)")
    cli.add_runs(parser, 3)
    parser.add_argument("--diagnose", action="store_true", help="drive the sweep's greedy policy (run 0) instead")
    parser.add_argument("--references", action="store_true", help="drive the reference policies instead")
    parser.add_argument(
        "--hand-basis", action="store_true", help="Sarsa on the hand-laid lane structure (both bases) instead"
    )
    parser.add_argument(
        "--evidence", action="store_true", help="the conjunctions' evidence against the boundary (default mode) instead"
    )
    parser.add_argument(
        "--cross-split-evidence", action="store_true",
        help="--evidence for a cross-split of the distance atoms by the lane functions of scales 2 and 4",
    )  # fmt: skip
    parser.add_argument(
        "--cross-split", type=int, nargs="+", metavar="STEP",
        help="cross-split every distance function by the lane functions by hand at these adaptive steps instead",
    )  # fmt: skip
    parser.add_argument("--lane-scale", type=int, default=HAND_DISTANCE_SCALE, help="--cross-split's lane scale")
    parser.add_argument("--local", action="store_true", help="--cross-split: remove the far products after it")
    parser.add_argument("--restart-step", action="store_true", help="--cross-split: restart alpha bounds' step at it")
    parser.add_argument(
        "--after", nargs="+", default=list(CROSS_SPLIT_AFTER), choices=CROSS_SPLIT_AFTER,
        help="--cross-split: freeze the basis after it, or let default MAWB grow on",
    )  # fmt: skip
    parser.add_argument("--mode", default="default", choices=list(MODES), help="the sweep's mode --hand-basis runs")
    args = parser.parse_args()
    rows = diagnose(args.dims) if args.diagnose else references(args.dims) if args.references else None
    if args.hand_basis:
        rows = (
            hand_basis_run(d, run, basis == HAND_BASES[0], args.mode) for basis in HAND_BASES for d in args.dims
            for run in range(args.runs)
        )  # fmt: skip
    if args.evidence:
        rows = (evidence_trace(d, run) for d in args.dims for run in range(args.runs))
    if args.cross_split_evidence:
        rows = (evidence_trace(d, run, 1000, kinds=CROSS_SPLIT_PRODUCTS) for d in args.dims for run in range(args.runs))
    if args.cross_split:
        rows = (
            cross_split_run(d, run, step, args.lane_scale, after, far=not args.local, restart_step=args.restart_step)
            for d in args.dims for step in args.cross_split for after in args.after for run in range(args.runs)
        )  # fmt: skip
    for row in rows or variants(args.variants, args.dims, args.runs):
        print(json.dumps(row), flush=True)
