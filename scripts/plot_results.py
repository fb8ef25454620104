"""Figures and tables of the thesis' experiments from ``reproduce.py``'s results: curves, sizes, scaling, tables."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from sb3_mawb.experiments.grids import CH3_GROUPS, COMPARISONS, GRIDS, TABLE_3_6  # noqa: E402
from sb3_mawb.experiments.runner import COLUMNS, slug  # noqa: E402
from sb3_mawb.experiments.stats import (  # noqa: E402
    INSTABILITY_SE,
    VERDICT_SE,
    first_episode_dip,
    instability,
    mean_se,
    verdict,
)

#: where figures go unless --out says otherwise (results/ is not tracked; docs/img only when asked for)
DEFAULT_OUT = Path("results/plots")
#: a difference of means larger than this many standard errors is called "better" / "worse"


def load(results: Path) -> pd.DataFrame:
    """Every per-task CSV under ``results`` (recursively) as one frame with :data:`sb3_mawb.experiments.COLUMNS`."""
    files = sorted(p for p in Path(results).rglob("*.csv") if not p.name.startswith("."))
    frames = [pd.read_csv(p) for p in files]
    frames = [f for f in frames if list(f.columns) == list(COLUMNS)]
    if not frames:
        raise ValueError(f"No results files with columns {list(COLUMNS)} under {results}; run reproduce.py first.")
    return pd.concat(frames, ignore_index=True)


def curves(df: pd.DataFrame, column: str = "return") -> pd.DataFrame:
    """Per (experiment, domain, config, episode): mean, standard error and run count of ``column`` over seeds."""
    grouped = df.groupby(["experiment", "domain", "config", "episode"])[column]
    out = grouped.agg(mean="mean", std=lambda x: x.std(ddof=1), n="count").reset_index()
    out["se"] = out["std"] / np.sqrt(out["n"])
    return out


def final_returns(df: pd.DataFrame, last: int) -> pd.DataFrame:
    """Per run: the mean return over its last ``last`` episodes (episodes ``>= max - last + 1``)."""
    top = df.groupby(["experiment", "domain", "config"])["episode"].transform("max")
    tail = df[df["episode"] > top - last]
    return tail.groupby(["experiment", "domain", "config", "seed"])["return"].mean().reset_index()


def per_run(df: pd.DataFrame, measure: Callable[[np.ndarray], float]) -> pd.DataFrame:
    """Per run with at least 2 episodes in ``df``: ``measure`` of its returns in episode order, as column ``value``
    (runs cut shorter, e.g. by ``reproduce.py --episodes 1``, have no row)."""
    ordered = df.sort_values("episode")
    keys = ["experiment", "domain", "config", "seed"]
    ordered = ordered[ordered.groupby(keys)["return"].transform("size") >= 2]
    if ordered.empty:
        return pd.DataFrame(columns=[*keys, "value"])
    return ordered.groupby(keys)["return"].apply(lambda x: measure(x.to_numpy())).rename("value").reset_index()


def run_table(title: str, runs: pd.DataFrame, column: str, digits: int = 1, mark: str = "") -> str:
    """A markdown table of one value per run: configurations (rows) by domains (columns), each cell
    ``mean ± s.e. (n runs)`` (:func:`sb3_mawb.experiments.stats.mean_se`); a cell whose mean exceeds
    :data:`VERDICT_SE` standard errors above 0 ends with ``mark``.

    :param title: the heading line. :param runs: one row per run with ``domain``, ``config`` and ``column``.
    :param column: the value. :param digits: decimals shown. :param mark: the suffix of a positive cell.
    """
    domains = list(dict.fromkeys(runs["domain"]))
    lines = [title, "", "| config | " + " | ".join(domains) + " |", "|---|" + "---:|" * len(domains)]
    for config in dict.fromkeys(runs["config"]):
        cells = []
        for d in domains:
            values = runs[(runs["domain"] == d) & (runs["config"] == config)][column].to_numpy()
            if len(values) == 0:
                cells.append("-")
                continue
            m, se, n = mean_se(values)
            suffix = mark if mark and m > VERDICT_SE * se else ""
            cells.append(f"{m:.{digits}f} ± {se:.{digits}f} ({n}){suffix}")
        lines.append(f"| {config} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _band(ax: plt.Axes, data: pd.DataFrame, label: str) -> None:
    x = data["episode"].to_numpy() + 1
    m = data["mean"].to_numpy()
    se = np.nan_to_num(data["se"].to_numpy())
    ax.plot(x, m, label=label, lw=1.2)
    ax.fill_between(x, m - se, m + se, alpha=0.2)


def plot_curves(df: pd.DataFrame, out: Path) -> list[Path]:
    """Mean return per episode with s.e. bands, one figure per (experiment, domain[, ch3 group]) (figures
    3.16-3.31, 5.x, 6.x, 7.x); for adaptive runs also the mean basis size per episode. Returns the files."""
    written: list[Path] = []
    ret = curves(df, "return")
    size = curves(df, "n_basis")
    for (experiment, domain), part in ret.groupby(["experiment", "domain"]):
        if experiment == "scaling":
            continue
        configs = list(dict.fromkeys(part["config"]))
        groups = (
            {g: [c for c in labels if c in configs] for g, labels in CH3_GROUPS.items()}
            if experiment == "ch3"
            else {"": configs}
        )
        for group, labels in groups.items():
            if not labels:
                continue
            fig, ax = plt.subplots(figsize=(7, 4.5))
            for label in labels:
                _band(ax, part[part["config"] == label], label)
            n_runs = int(part[part["config"].isin(labels)]["n"].max())
            ax.set_xlabel("episode")
            ax.set_ylabel("return (mean ± s.e.)")
            ax.set_title(f"{experiment} {domain} {group} ({n_runs} runs)".replace("  ", " "))
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            path = out / f"{experiment}_{slug(domain)}{'_' + slug(group) if group else ''}_returns.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
        sizes = size[(size["experiment"] == experiment) & (size["domain"] == domain)]
        if experiment != "ch3":
            fig, ax = plt.subplots(figsize=(7, 4.5))
            for label in configs:
                _band(ax, sizes[sizes["config"] == label], label)
            ax.set_xlabel("episode")
            ax.set_ylabel("number of basis functions (mean ± s.e.)")
            ax.set_title(f"{experiment} {domain}: basis size")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            path = out / f"{experiment}_{slug(domain)}_basis_size.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written


def plot_panels(df: pd.DataFrame, out: Path, max_lines: int = 6) -> list[Path]:
    """One figure per adaptive experiment (and per starting scale when it has more than ``max_lines``
    configurations): a column per domain, mean return per episode (top) and mean basis size (bottom), both with
    s.e. bands, and a dotted line where the basis is frozen. Returns the files."""
    written: list[Path] = []
    ret = curves(df, "return")
    size = curves(df, "n_basis")
    for experiment, part in ret.groupby("experiment", sort=False):
        if experiment in ("ch3", "scaling"):
            continue
        domains = list(dict.fromkeys(part["domain"]))
        configs = list(dict.fromkeys(part["config"]))
        if len(configs) > max_lines:
            groups: dict[str, list[str]] = {}
            for c in configs:
                groups.setdefault(c.split()[-1], []).append(c)
        else:
            groups = {"": configs}
        frozen = df[df["experiment"] == experiment]
        for group, labels in groups.items():
            fig, axes = plt.subplots(
                2, len(domains), figsize=(min(max(4.6 * len(domains), 7.0), 18.0), 6.4), squeeze=False
            )
            for col, domain in enumerate(domains):
                for row, data in enumerate((ret, size)):
                    ax = axes[row, col]
                    sub = data[(data["experiment"] == experiment) & (data["domain"] == domain)]
                    for label in labels:
                        _band(ax, sub[sub["config"] == label], label)
                    ax.axvline(20.5, color="k", ls=":", lw=0.8)
                    ax.grid(alpha=0.3)
                    ax.set_xlabel("episode")
                counts = frozen[frozen["domain"] == domain].groupby("config")["seed"].nunique()
                lo, hi = int(counts.min()), int(counts.max())
                axes[0, col].set_title(f"{domain} ({lo if lo == hi else f'{lo}-{hi}'} runs)")
                sizes = size[(size["experiment"] == experiment) & (size["domain"] == domain)]["mean"]
                if sizes.max() > 50 * sizes.min():
                    axes[1, col].set_yscale("log")
                axes[0, col].set_ylabel("return (mean ± s.e.)")
                axes[1, col].set_ylabel("basis functions (mean ± s.e.)")
            axes[0, 0].legend(fontsize=7)
            fig.suptitle(
                f"{experiment}{' starting scale ' + group[1:] if group else ''}: 20 adaptive episodes, then frozen"
            )
            fig.tight_layout()
            path = out / f"{experiment}{'_' + group if group else ''}_panels.png"
            fig.savefig(path, dpi=72)
            plt.close(fig)
            written.append(path)
    return written


def scaling_fit(df: pd.DataFrame) -> tuple[pd.DataFrame, float]:
    """The scaling sweep per dimension D (``n_lanes + 1``): mean/s.e. of a run's total wall time and final
    return, and the exponent ``p`` of the least-squares fit ``log time = p log D + c`` (figures 7.15, 7.16)."""
    sc = df[df["experiment"] == "scaling"]
    last = sc.groupby(["config", "seed"]).apply(lambda g: g.loc[g["episode"].idxmax()], include_groups=False)
    last = last.reset_index()
    last["dims"] = last["config"].str.extract(r"(\d+)D$").astype(int)[0]
    per = last.groupby("dims").agg(
        time=("wall_time", "mean"),
        time_se=("wall_time", lambda x: x.std(ddof=1) / np.sqrt(len(x))),
        final_return=("return", "mean"),
        return_se=("return", lambda x: x.std(ddof=1) / np.sqrt(len(x))),
        runs=("seed", "count"),
    )
    per = per.reset_index()
    exponent = float(np.polyfit(np.log(per["dims"]), np.log(per["time"]), 1)[0]) if len(per) > 1 else float("nan")
    return per, exponent


def plot_scaling(df: pd.DataFrame, out: Path) -> tuple[list[Path], str]:
    """Figures 7.15 (time vs dimension, with the fitted power law) and 7.16 (final return vs dimension) and a
    markdown table of both; nothing when there is no scaling sweep."""
    if not (df["experiment"] == "scaling").any():
        return [], ""
    per, p = scaling_fit(df)
    paths = []
    for column, se, ylabel, name in (
        ("time", "time_se", "wall time of a run (s)", "scaling_time.png"),
        ("final_return", "return_se", "return of the last episode", "scaling_return.png"),
    ):
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.errorbar(per["dims"], per[column], yerr=np.nan_to_num(per[se]), marker="o", capsize=3)
        if column == "time" and np.isfinite(p):
            c = np.polyfit(np.log(per["dims"]), np.log(per["time"]), 1)[1]
            ax.plot(per["dims"], np.exp(c) * per["dims"] ** p, "--", label=f"fit: time ∝ D^{p:.2f}")
            ax.legend()
        ax.set_xlabel("state dimensions D")
        ax.set_ylabel(ylabel)
        ax.set_title("MAWB order-2 B-splines scale 0, NLaneCar-v0")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        paths.append(out / name)
    lines = [
        f"### Scaling sweep (figures 7.15, 7.16): time ∝ D^{p:.2f}",
        "",
        "| D | runs | wall time (s) | s.e. | final return | s.e. |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {r.dims} | {r.runs} | {r.time:.1f} | {r.time_se:.1f} | {r.final_return:.1f} | {r.return_se:.1f} |"
        for r in per.itertuples()
    ]
    return paths, "\n".join(lines)


def table_std(df: pd.DataFrame) -> str:
    """Table 3.6: per domain, the standard deviation of returns across runs averaged over episodes, for the
    6-per-dimension Fourier, RBF, tile and B-spline bases of ch3."""
    ch3 = df[df["experiment"] == "ch3"]
    if ch3.empty:
        return ""
    std = ch3.groupby(["domain", "config", "episode"])["return"].std(ddof=1).groupby(["domain", "config"]).mean()
    lines = [
        "### Table 3.6: std of returns across runs, averaged over episodes (6 functions per dimension)",
        "",
        "| domain | " + " | ".join(TABLE_3_6) + " |",
        "|---|" + "---:|" * len(TABLE_3_6),
    ]
    for domain in dict.fromkeys(ch3["domain"]):
        cells = [f"{std[(domain, lab)]:.1f}" if (domain, lab) in std.index else "-" for lab in TABLE_3_6.values()]
        lines.append(f"| {domain} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_summary(df: pd.DataFrame, last: int) -> str:
    """Per experiment: mean return over the last ``last`` episodes per config (rows) and domain (columns)."""
    runs = final_returns(df, last)
    return "\n\n".join(
        run_table(f"### {experiment}: mean return over the last {last} episodes (± s.e. over runs; n runs)", part,
                  "return")
        for experiment, part in runs.groupby("experiment", sort=False)
        if experiment != "scaling"
    )  # fmt: skip


def table_instability(df: pd.DataFrame) -> str:
    """Per adaptive experiment: the share (in %) of each run's frozen-phase episodes more than
    :data:`INSTABILITY_SE` standard errors below the run's own mean (:func:`sb3_mawb.experiments.stats.instability`),
    mean ± s.e. over runs; experiments of :data:`sb3_mawb.experiments.grids.GRIDS` with fewer than 2 frozen
    episodes have no table."""
    blocks = []
    for experiment, part in df.groupby("experiment", sort=False):
        protocol = GRIDS[experiment].protocol if experiment in GRIDS else None
        if protocol is None or protocol.episodes - protocol.adaptive_episodes < 2 or protocol.adaptive_episodes == 0:
            continue
        frozen = part[part["episode"] >= protocol.adaptive_episodes]
        runs = per_run(frozen, lambda x: 100.0 * instability(x))
        if runs.empty:
            continue
        blocks.append(
            run_table(
                f"### {experiment}: % of frozen episodes (episode > {protocol.adaptive_episodes}) more than "
                f"{INSTABILITY_SE:g} s.d. below the run's own mean (± s.e. over runs; n runs)",
                runs, "value",
            )
        )  # fmt: skip
    return "\n\n".join(blocks)


def table_first_episode_dip(df: pd.DataFrame) -> str:
    """ch3 (section 3.5.2): the first-episode dip per run, the return of episode 1 minus that of episode 2
    (:func:`sb3_mawb.experiments.stats.first_episode_dip`), mean ± s.e. over runs; "dip" where the mean
    exceeds :data:`VERDICT_SE` standard errors above 0."""
    runs = per_run(df[(df["experiment"] == "ch3") & (df["episode"] < 2)], first_episode_dip)
    if runs.empty:
        return ""
    return run_table(
        f"### ch3: first-episode dip, return of episode 1 minus episode 2 (± s.e. over runs; n runs; dip: > "
        f"{VERDICT_SE:g} s.e. above 0)",
        runs, "value", mark=" dip",
    )  # fmt: skip


def table_sizes(df: pd.DataFrame) -> str:
    """Per adaptive experiment: the basis size after the last episode per config (rows) and domain (columns),
    mean ± s.e. over runs (the end points of figures 5.2, 6.2, 7.2, ...)."""
    adaptive = df[~df["experiment"].isin(["ch3", "scaling"])]
    if adaptive.empty:
        return ""
    top = adaptive.groupby(["experiment", "domain", "config", "seed"])["episode"].transform("max")
    last = adaptive[adaptive["episode"] == top]
    return "\n\n".join(
        run_table(f"### {experiment}: number of basis functions after the last episode (mean ± s.e. over runs; n runs)",
                  part, "n_basis", digits=0)
        for experiment, part in last.groupby("experiment", sort=False)
    )  # fmt: skip


def table_comparisons(df: pd.DataFrame, last: int) -> str:
    """Tables 5.1, 6.1, 7.1: for each comparison of :data:`sb3_mawb.experiments.grids.COMPARISONS` and domain,
    "A better / worse / inconclusive" against B, with both means, the difference and its s.e."""
    runs = final_returns(df, last)
    blocks = []
    for experiment, pairs in COMPARISONS.items():
        part = runs[runs["experiment"] == experiment]
        if part.empty:
            continue
        lines = [
            f"### {experiment}: comparisons on the mean return of the last {last} episodes (verdict at "
            f"{VERDICT_SE:g} s.e. of the difference)",
            "",
            "| comparison | domain | verdict | A mean ± s.e. | B mean ± s.e. | A - B ± s.e. |",
            "|---|---|---|---:|---:|---:|",
        ]
        for title, label_a, label_b in pairs:
            for domain in dict.fromkeys(part["domain"]):
                a = part[(part["domain"] == domain) & (part["config"] == label_a)]["return"].to_numpy()
                b = part[(part["domain"] == domain) & (part["config"] == label_b)]["return"].to_numpy()
                if len(a) == 0 or len(b) == 0:
                    continue
                word, diff, se = verdict(a, b)
                # the subject of the comparison, as the thesis words it ("AWR better", "B-splines worse")
                name = title.split()[0] if word != "inconclusive" else ""
                (ma, sa, _), (mb, sb, _) = mean_se(a), mean_se(b)
                lines.append(
                    f"| {title} | {domain} | {(name + ' ' + word).strip()} | {ma:.1f} ± {sa:.1f} | "
                    f"{mb:.1f} ± {sb:.1f} | {diff:.1f} ± {se:.1f} |"
                )
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def main(argv: Sequence[str] | None = None) -> None:
    """Read the results, write the figures to ``--out`` and the tables to ``--tables`` (and print them)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"figures folder (default {DEFAULT_OUT}; the docs': docs/img)"
    )
    parser.add_argument("--tables", type=Path, default=None, help="markdown file (default: RESULTS/tables.md)")
    parser.add_argument("--last", type=int, default=5, help="episodes averaged for the final-return tables")
    args = parser.parse_args(argv)
    df = load(args.results)
    args.out.mkdir(parents=True, exist_ok=True)
    figures = plot_curves(df, args.out) + plot_panels(df, args.out)
    scaling_figures, scaling_table = plot_scaling(df, args.out)
    text = "\n\n".join(
        t
        for t in (
            table_summary(df, args.last),
            table_sizes(df),
            table_std(df),
            table_first_episode_dip(df),
            table_instability(df),
            table_comparisons(df, args.last),
            scaling_table,
        )
        if t
    )
    tables = args.tables or args.results / "tables.md"
    tables.parent.mkdir(parents=True, exist_ok=True)
    tables.write_text(text + "\n")
    print(text)
    print(f"\n{len(figures) + len(scaling_figures)} figures in {args.out}/, tables in {tables}")


if __name__ == "__main__":
    main()
