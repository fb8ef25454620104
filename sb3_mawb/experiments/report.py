"""Figures and tables of docs/RESULTS.md from the runner's per-episode records: curves, sizes, tests, scaling."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from sb3_mawb.experiments.grids import CH3_GROUPS, COMPARISONS, GRIDS, TABLE_3_6, TARGET_FACTORS, select  # noqa: E402
from sb3_mawb.experiments.runner import COLUMNS, slug  # noqa: E402
from sb3_mawb.experiments.stats import (  # noqa: E402
    ALPHA,
    CONFIDENCE,
    INSTABILITY_SE,
    Welch,
    first_episode_dip,
    greater_than_zero,
    holm,
    instability,
    iqm_interval,
    mean_se,
    probability_of_improvement,
    verdict,
    welch_from_stats,
)

#: where figures go unless --out says otherwise (results/ is not tracked; docs/img only when asked for)
DEFAULT_OUT = Path("results/plots")


def load(results: Path) -> pd.DataFrame:
    """Every per-task CSV under ``results`` (recursively) as one frame with :data:`sb3_mawb.experiments.COLUMNS`.

    A run found twice (the same experiment, domain, configuration and seed in two files, e.g. a folder of
    ``reproduce.py --episodes 2`` runs inside the folder of the full ones) is refused: its episodes would be averaged
    together.

    :param results: the runner's results folder.
    """
    files = sorted(p for p in Path(results).rglob("*.csv") if not p.name.startswith("."))
    frames = {p: pd.read_csv(p) for p in files}
    frames = {p: f for p, f in frames.items() if list(f.columns) == list(COLUMNS)}
    if not frames:
        raise ValueError(f"No results files with columns {list(COLUMNS)} under {results}; run reproduce.py first.")
    owner: dict[tuple, Path] = {}
    for path, frame in frames.items():
        for run in frame[["experiment", "domain", "config", "seed"]].drop_duplicates().itertuples(index=False):
            if tuple(run) in owner:
                raise ValueError(
                    f"Run {tuple(run)} is in both {owner[tuple(run)]} and {path}; point --results at a folder that "
                    "holds each run once (keep runs of another protocol, e.g. --episodes, in a folder of their own)."
                )
            owner[tuple(run)] = path
    return pd.concat(frames.values(), ignore_index=True)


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
    ``mean ± s.e. (n runs)`` (:func:`sb3_mawb.experiments.stats.mean_se`); with ``mark``, a cell whose mean is above
    0 by the one-sided t-test (:func:`sb3_mawb.experiments.stats.greater_than_zero`), Holm-corrected over the
    table's cells at :data:`sb3_mawb.experiments.stats.ALPHA`, ends with ``mark``.

    :param title: the heading line. :param runs: one row per run with ``domain``, ``config`` and ``column``.
    :param column: the value. :param digits: decimals shown. :param mark: the suffix of a positive cell.
    """
    domains = list(dict.fromkeys(runs["domain"]))
    configs = list(dict.fromkeys(runs["config"]))
    cells = {
        (c, d): runs[(runs["domain"] == d) & (runs["config"] == c)][column].to_numpy() for c in configs for d in domains
    }
    filled = [key for key, values in cells.items() if len(values)]
    positive = dict(zip(filled, holm([greater_than_zero(cells[k]) for k in filled])[0], strict=True)) if mark else {}
    lines = [title, "", "| config | " + " | ".join(domains) + " |", "|---|" + "---:|" * len(domains)]
    for config in configs:
        row = []
        for d in domains:
            if not len(cells[(config, d)]):
                row.append("-")
                continue
            m, se, n = mean_se(cells[(config, d)])
            row.append(f"{m:.{digits}f} ± {se:.{digits}f} ({n}){mark if positive.get((config, d)) else ''}")
        lines.append(f"| {config} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def iqm_table(title: str, runs: pd.DataFrame, column: str, digits: int = 1) -> str:
    """A markdown table like :func:`run_table` whose cells are the interquartile mean of the runs with its
    stratified-bootstrap interval, ``IQM [low, high] (n runs)`` (:func:`sb3_mawb.experiments.stats.iqm_interval`).

    :param title: the heading line. :param runs: one row per run with ``domain``, ``config`` and ``column``.
    :param column: the value. :param digits: decimals shown.
    """
    domains = list(dict.fromkeys(runs["domain"]))
    lines = [title, "", "| config | " + " | ".join(domains) + " |", "|---|" + "---:|" * len(domains)]
    for config in dict.fromkeys(runs["config"]):
        row = []
        for d in domains:
            values = runs[(runs["domain"] == d) & (runs["config"] == config)][column].to_numpy()
            point, low, high = iqm_interval(values) if len(values) else (np.nan, np.nan, np.nan)
            row.append(
                f"{point:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}] ({len(values)})" if len(values) else "-"
            )
        lines.append(f"| {config} | " + " | ".join(row) + " |")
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
            n_runs = int(part[part["config"].isin(labels)]["n"].max())
            path = out / f"{experiment}_{slug(domain)}{'_' + slug(group) if group else ''}_returns.png"
            title = f"{experiment} {domain} {group} ({n_runs} runs)".replace("  ", " ")
            written.append(_curve_figure(part, labels, "return (mean ± s.e.)", title, path))
        sizes = size[(size["experiment"] == experiment) & (size["domain"] == domain)]
        if experiment != "ch3":
            path = out / f"{experiment}_{slug(domain)}_basis_size.png"
            title = f"{experiment} {domain}: basis size"
            written.append(_curve_figure(sizes, configs, "number of basis functions (mean ± s.e.)", title, path))
    return written


def _curve_figure(data: pd.DataFrame, labels: Sequence[str], ylabel: str, title: str, path: Path) -> Path:
    """One figure of per-episode curves (:func:`curves`' rows), a band per label, written to ``path``."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label in labels:
        _band(ax, data[data["config"] == label], label)
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path, dpi=100)


def _save(fig: plt.Figure, path: Path, dpi: int) -> Path:
    """Lay out ``fig``, write it to ``path`` at ``dpi`` and close it; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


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
            written.append(_save(fig, out / f"{experiment}{'_' + group if group else ''}_panels.png", dpi=72))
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
    (:func:`sb3_mawb.experiments.stats.first_episode_dip`), mean ± s.e. over runs; "dip" where the one-sided t-test
    puts the mean above 0, Holm-corrected over the table's cells (:func:`run_table`)."""
    runs = per_run(df[(df["experiment"] == "ch3") & (df["episode"] < 2)], first_episode_dip)
    if runs.empty:
        return ""
    return run_table(
        "### ch3: first-episode dip, return of episode 1 minus episode 2 (± s.e. over runs; n runs; dip: above 0 by "
        f"the one-sided t-test, Holm over the table at {ALPHA:g})",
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


@dataclass(frozen=True)
class Comparison:
    """One comparison of A against B on one domain, from each side's mean, standard error and run count and, where
    the runs themselves are at hand, their values (for the probability of improvement).

    :param title: the comparison, as the thesis' tables name it (``"MAWB vs. IBFDD (s1)"``).
    :param domain: the gymnasium id. :param a: A's ``(mean, s.e., n)``. :param b: B's.
    :param runs_a: A's value per run, ``(n,)``, or None. :param runs_b: B's.
    """

    title: str
    domain: str
    a: tuple[float, float, int]
    b: tuple[float, float, int]
    runs_a: np.ndarray | None = None
    runs_b: np.ndarray | None = None

    @property
    def subject(self) -> str:
        """The word the verdict names, as the thesis words it: ``"MAWB"`` of ``"MAWB vs. IBFDD (s1)"``."""
        return self.title.split()[0]


@dataclass(frozen=True)
class Decided:
    """A :class:`Comparison` with Welch's test, its Holm-corrected p-value within its family, the verdict and the
    probability of improvement ``(P, low, high)`` (None without runs)."""

    comparison: Comparison
    welch: Welch
    p_holm: float
    verdict: str
    improvement: tuple[float, float, float] | None


def decide(family: Sequence[Comparison]) -> list[Decided]:
    """Welch's t-test of every comparison of one family (a chapter's), Holm's correction over the family and each
    verdict (:func:`sb3_mawb.experiments.stats.verdict`); with runs, rliable's probability of improvement.

    :param family: the comparisons tested together.
    """
    tests = [welch_from_stats(*c.a, *c.b) for c in family]
    rejected, adjusted = holm([t.p_value for t in tests])
    return [
        Decided(
            c, t, float(q), verdict(t.diff, bool(r)),
            probability_of_improvement(c.runs_a, c.runs_b) if c.runs_a is not None and c.runs_b is not None else None,
        )
        for c, t, r, q in zip(family, tests, rejected, adjusted, strict=True)
    ]  # fmt: skip


def _p(p: float) -> str:
    """A p-value as printed: 3 decimals, or 2 significant digits below 0.001."""
    return f"{p:.3f}" if p >= 0.001 or p == 0 else f"{p:.1e}"


def comparison_table(decided: Sequence[Decided], digits: int = 1, targets: Sequence[str] | None = None) -> str:
    """The rows of a comparison table: verdict (Holm), both sides' mean ± s.e. (n), the difference with its
    :data:`sb3_mawb.experiments.stats.CONFIDENCE` Welch interval, t and its Welch-Satterthwaite degrees of freedom,
    the p-value, the Holm-corrected p-value and, where the runs were at hand, P(A > B) with its interval.

    :param decided: the tested comparisons (:func:`decide`). :param digits: decimals of means and differences.
    :param targets: with it, a column after the domain naming each row's tuning targets (``"x0.5"``), one per row.
    """
    f = f".{digits}f"
    extra = ("", "") if targets is None else (" targets |", "---|")
    lines = [
        f"| comparison | domain |{extra[0]} verdict (Holm) | A mean ± s.e. (n) | B mean ± s.e. (n) | A - B "
        f"[{CONFIDENCE:.0%} CI] | t (df) | p | p Holm | P(A > B) [{CONFIDENCE:.0%} CI] |",
        f"|---|---|{extra[1]}---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for i, d in enumerate(decided):
        c, w = d.comparison, d.welch
        word = f"{c.subject} {d.verdict}" if d.verdict != "inconclusive" else "inconclusive"
        df_text = f"{w.df:.1f}" if np.isfinite(w.df) else "-"
        poi = "-" if d.improvement is None else "{:.2f} [{:.2f}, {:.2f}]".format(*d.improvement)
        target = "" if targets is None else f" {targets[i]} |"
        lines.append(
            f"| {c.title} | {c.domain} |{target} {word} | {c.a[0]:{f}} ± {c.a[1]:{f}} ({c.a[2]}) | "
            f"{c.b[0]:{f}} ± {c.b[1]:{f}} ({c.b[2]}) | {w.diff:{f}} [{w.low:{f}}, {w.high:{f}}] | "
            f"{w.statistic:.2f} ({df_text}) | {_p(w.p_value)} | {_p(d.p_holm)} | {poi} |"
        )
    return "\n".join(lines)


def comparisons(df: pd.DataFrame, last: int) -> dict[str, list[Comparison]]:
    """Per experiment of :data:`sb3_mawb.experiments.grids.COMPARISONS` in ``df``: its comparisons on each domain
    where both sides have at least 2 runs, on the mean return of each run's last ``last`` episodes.

    :param df: the records (:func:`load`). :param last: episodes averaged per run.
    """
    runs = final_returns(df, last)
    families: dict[str, list[Comparison]] = {}
    for experiment, pairs in COMPARISONS.items():
        part = runs[runs["experiment"] == experiment]
        for title, label_a, label_b in pairs:
            for domain in dict.fromkeys(part["domain"]):
                a = part[(part["domain"] == domain) & (part["config"] == label_a)]["return"].to_numpy()
                b = part[(part["domain"] == domain) & (part["config"] == label_b)]["return"].to_numpy()
                if min(len(a), len(b)) >= 2:
                    families.setdefault(experiment, []).append(Comparison(title, domain, mean_se(a), mean_se(b), a, b))
    return families


def table_comparisons(df: pd.DataFrame, last: int) -> str:
    """Tables 5.1, 6.1, 7.1 (and the car's, the tuning-free grid's): each experiment's comparisons
    (:func:`comparisons`) as one Holm family at :data:`sb3_mawb.experiments.stats.ALPHA` (:func:`comparison_table`).

    :param df: the records (:func:`load`). :param last: episodes averaged per run.
    """
    return "\n\n".join(
        f"### {experiment}: comparisons on the mean return of the last {last} episodes (Welch's t-test, Holm over "
        f"the {len(family)} comparisons at {ALPHA:g})\n\n" + comparison_table(decide(family))
        for experiment, family in comparisons(df, last).items()
    )


def target_experiments() -> dict[float, str]:
    """Chapter 7's grid at each tuning target, by the factor on the rule's target sizes: ``ch7`` at 1 and
    ``ch7_<suffix>`` at each factor of :data:`sb3_mawb.experiments.grids.TARGET_FACTORS`, smallest factor first."""
    return dict(sorted({1.0: "ch7", **{f: f"ch7_{suffix}" for suffix, f in TARGET_FACTORS.items()}}.items()))


def table_targets(df: pd.DataFrame, last: int) -> str:
    """Chapter 7 at half, the rule's and twice the tuning targets (:func:`target_experiments`) on the domains run
    at another target: MAWB against IBFDD at each target (Welch's t-test, Holm over each target's comparisons on
    those domains, P(A > B) from the runs; :func:`comparison_table` with a targets column), then each
    configuration, in the grid's order, with its tolerances at each target (split / conjunction, from its grid)
    and its basis size after the last episode (mean ± s.e., n runs). Empty when ``df`` has no run at another
    target.

    :param df: the records (:func:`load`). :param last: episodes averaged per run.
    """
    experiments = target_experiments()
    tags = {e: f"x{f:g}" for f, e in experiments.items()}
    others = df[df["experiment"].isin([e for f, e in experiments.items() if f != 1.0])]
    if others.empty:
        return ""
    domains = sorted(set(others["domain"]))
    df = df[df["domain"].isin(domains) & df["experiment"].isin(list(experiments.values()))]
    families = comparisons(df, last)
    rows = sorted(
        ((d.comparison.title, d.comparison.domain, list(experiments.values()).index(e)), tags[e], d)
        for e in experiments.values()
        if e in families
        for d in decide(families[e])
    )  # fmt: skip
    table = comparison_table([d for _, _, d in rows], targets=[t for _, t, _ in rows])
    top = df.groupby(["experiment", "domain", "config", "seed"])["episode"].transform("max")
    last_sizes = df[df["episode"] == top]
    lines = [
        f"| domain | configuration | {tags[experiments[min(experiments)]]}: tolerances, functions at the end | "
        + " | ".join(tags[e] for f, e in experiments.items() if f != min(experiments)) + " |",
        "|---|---|" + "---|" * len(experiments),
    ]  # fmt: skip
    for domain in domains:
        for label in dict.fromkeys(c.label for c in select(experiments[1.0], [domain])):
            cells = []
            for e in experiments.values():
                sizes = last_sizes[
                    (last_sizes["experiment"] == e) & (last_sizes["domain"] == domain) & (last_sizes["config"] == label)
                ]["n_basis"].to_numpy()
                if not len(sizes):
                    cells.append("-")
                    continue
                kwargs = select(e, [domain], [label])[0].extractor_kwargs
                tolerance = " / ".join(
                    f"{kwargs[k]:g}" for k in ("split_tolerance", "conjunction_tolerance") if k in kwargs
                )
                m, se, n = mean_se(sizes)
                cells.append(f"{tolerance}: {m:.0f} ± {se:.0f} ({n})")
            lines.append(f"| {domain} | {label} | " + " | ".join(cells) + " |")
    return (
        f"### ch7 at {', '.join(tags.values())} the tuning targets: MAWB against IBFDD on the mean return of the last "
        f"{last} episodes (Welch's t-test, Holm over each target's comparisons at {ALPHA:g}), then tolerances and "
        "basis sizes\n\n" + table + "\n\n" + "\n".join(lines)
    )


def table_iqm(df: pd.DataFrame, last: int) -> str:
    """Per experiment: the interquartile mean of the runs' mean return over their last ``last`` episodes with its
    stratified-bootstrap interval (:func:`iqm_table`), configurations by domains.

    :param df: the records (:func:`load`). :param last: episodes averaged per run.
    """
    return "\n\n".join(
        iqm_table(f"### {experiment}: IQM of the mean return over the last {last} episodes [{CONFIDENCE:.0%} "
                  "stratified-bootstrap CI] (n runs)", part, "return")
        for experiment, part in final_returns(df, last).groupby("experiment", sort=False)
        if experiment != "scaling"
    )  # fmt: skip


def plot_iqm(df: pd.DataFrame, out: Path, last: int) -> list[Path]:
    """One figure per experiment (not the scaling sweep): per domain, each configuration's IQM of the runs' mean
    return over the last ``last`` episodes with its stratified-bootstrap interval (rliable's interval plot).
    Returns the files.

    :param df: the records (:func:`load`). :param out: the figures folder. :param last: episodes averaged per run.
    """
    written = []
    for experiment, part in final_returns(df, last).groupby("experiment", sort=False):
        if experiment in ("scaling", "ch3"):
            continue
        domains = list(dict.fromkeys(part["domain"]))
        configs = list(dict.fromkeys(part["config"]))
        size = (min(3.6 * len(domains) + 1.5, 18.0), 0.35 * len(configs) + 1.6)
        fig, axes = plt.subplots(1, len(domains), figsize=size, squeeze=False)
        for ax, domain in zip(axes[0], domains, strict=True):
            for row, config in enumerate(configs):
                values = part[(part["domain"] == domain) & (part["config"] == config)]["return"].to_numpy()
                if len(values):
                    point, low, high = iqm_interval(values)
                    ax.plot([low, high], [row, row], lw=4, alpha=0.5, color=f"C{row % 10}")
                    ax.plot([point], [row], "|", ms=10, color="k")
            ax.set_yticks(range(len(configs)), configs if ax is axes[0, 0] else [""] * len(configs))
            ax.set_title(domain, fontsize=9)
            ax.set_xlabel(f"IQM return, last {last} [{CONFIDENCE:.0%} CI]", fontsize=8)
            ax.grid(alpha=0.3, axis="x")
        fig.suptitle(f"{experiment}: interquartile mean with stratified-bootstrap intervals", fontsize=10)
        written.append(_save(fig, out / f"{experiment}_iqm.png", dpi=72))
    return written


def write_report(results: Path, out: Path = DEFAULT_OUT, tables: Path | None = None, last: int = 5) -> tuple[str, int]:
    """Read the records under ``results``, write the figures to ``out`` and the tables to ``tables`` (default
    ``results/tables.md``); return the tables' text and the number of figures.

    :param results: the runner's results folder. :param out: the figures folder.
    :param tables: the markdown file. :param last: episodes averaged for the final-return tables.
    """
    df = load(results)
    out.mkdir(parents=True, exist_ok=True)
    figures = plot_curves(df, out) + plot_panels(df, out) + plot_iqm(df, out, last)
    scaling_figures, scaling_table = plot_scaling(df, out)
    parts = (
        table_summary(df, last), table_iqm(df, last), table_sizes(df), table_std(df), table_first_episode_dip(df),
        table_instability(df), table_comparisons(df, last), table_targets(df, last), scaling_table,
    )  # fmt: skip
    text = "\n\n".join(t for t in parts if t)
    tables = tables or results / "tables.md"
    tables.parent.mkdir(parents=True, exist_ok=True)
    tables.write_text(text + "\n")
    return text, len(figures) + len(scaling_figures)
