"""MAWB against dimension on the n-lane car (section 7.4.6, fig. 7.15-7.16), both modes, beside reference policies.

Each run is MAWB (order-2 B-splines, scale 0, adapting throughout) on ``NLaneCar-v0`` for 20 episodes of 1,000 steps,
in a fresh process, in the thesis' mode (``sb3_mawb.experiments``' ``scaling`` grid: one basis per action, the car's
tuned tolerances) and with the defaults (``scaling_tuning_free``: no keyword). Reported per width and mode: the
learner's CPU seconds and their ratio to the environment alone for the same steps (measured in the same process just
after), peak memory, basis size, candidates, the return of the last episode, and beside it the returns of a scripted
driver, a driver that never changes lanes and random actions, with the learner's margin over never changing lanes in
s.e. of the difference, and the exponent of the time's power law in D. With ``--plot`` each mode's figures 7.15-7.16
are drawn from the records (``--plot docs/img`` writes ``scaling_<mode>_mode.png``). Records are appended to
``--results`` (one JSON line each) and runs already there are skipped, so the sweep can be run in chunks.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from sb3_mawb.experiments.scaling import (
    MODES,
    append_record,
    exponent,
    load_records,
    plot,
    reference_row,
    sweep,
    table,
    timed_run,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3, help="runs per width and mode (the thesis: 10)")
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    parser.add_argument("--dims", type=int, nargs="*", help="a subset of 10 20 ... 100")
    parser.add_argument("--reference-episodes", type=int, default=10, help="episodes per reference policy")
    parser.add_argument("--results", type=Path, default=Path("results/scaling.jsonl"))
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--plot", type=Path, help="a folder for each mode's figure, scaling_<mode>_mode.png")
    args = parser.parse_args()

    records = load_records(args.results)
    done = {(r.get("mode"), r["label"], r.get("run")) for r in records}
    configs = [(mode, c) for mode in args.modes for c in sweep(mode, args.dims)]
    for dims in sorted({c.protocol.env_kwargs["n_lanes"] + 1 for _, c in configs}):
        if not any(r["label"] == "references" and r["dims"] == dims for r in records):
            row = reference_row(dims, args.reference_episodes)
            append_record(args.results, row)
            records.append(row)
    tasks = [(mode, c, i) for i in range(args.runs) for mode, c in configs if (mode, c.label, i) not in done]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn"), max_tasks_per_child=1) as pool:
        for future in [pool.submit(timed_run, *task) for task in tasks]:
            r = future.result()
            append_record(args.results, r)
            records.append(r)
            ratio = r["seconds"] / r["env_seconds"]
            print(f"  {r['mode']} {r['label']} run {r['run']}: {r['seconds']:.1f} s ({ratio:.1f} x the env), "
                  f"{r['n_basis']} functions, return {r['returns'][-1]:.0f}", flush=True)  # fmt: skip

    for mode in args.modes:
        rows = table(records, mode)
        print(f"\n{mode} mode: learner CPU seconds ~ D^{exponent(rows):.2f}\n")
        print("| dims | learn CPU s | x env alone | peak MiB | functions | candidates | final return | scripted |"
              " never changing lanes | random | margin (s.e.) | runs |")  # fmt: skip
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for row in rows:
            refs = " | ".join(f"{row[n][0]:.0f} ± {row[n][1]:.0f}" if n in row else "-"
                              for n in ("scripted", "never changing lanes", "random"))  # fmt: skip
            print(f"| {row['dims']} | {row['seconds'][0]:.1f} ± {row['seconds'][1]:.1f} | {row['ratio'][0]:.1f} | "
                  f"{row['peak_mib']:.0f} | {row['n_basis']:.0f} | {row['n_candidates']:.0f} | "
                  f"{row['final'][0]:.0f} ± {row['final'][1]:.0f} | {refs} | {row.get('margin', float('nan')):+.1f} | "
                  f"{row['runs']} |")  # fmt: skip

        if args.plot and rows:
            runs = min(row["runs"] for row in rows)
            title = f"MAWB (order-2 B-splines, scale 0) on the n-lane car, {mode} mode, {runs} runs per dimension"
            print(f"\n{plot(rows, args.plot / f'scaling_{mode}_mode.png', title)}")


if __name__ == "__main__":
    main()
