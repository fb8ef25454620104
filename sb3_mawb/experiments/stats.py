"""The statistics of docs/RESULTS.md: verdicts at 2 standard errors (Welch), instability, the first-episode dip."""

from __future__ import annotations

import math

import numpy as np

#: a difference counts when it passes this many standard errors of the difference
VERDICT_SE = 2.0
#: an episode is a drop when its return is more than this many standard errors below its run's mean
INSTABILITY_SE = 3.0


def mean_se(values: np.ndarray) -> tuple[float, float, int]:
    """The mean of one value per run, its standard error ``std(ddof=1) / sqrt(n)`` (0 for a single run) and the
    number of runs ``n``: the per-configuration summary of the tables of docs/RESULTS.md.

    :param values: one value per run, ``(n_runs,)``.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        raise ValueError("mean_se needs at least one run's value, got an empty array.")
    se = float(np.std(values, ddof=1) / np.sqrt(values.size)) if values.size > 1 else 0.0
    return float(np.mean(values)), se, int(values.size)


def welch(mean_a: float, se_a: float, mean_b: float, se_b: float) -> tuple[str, float, float]:
    """``"better"`` / ``"worse"`` / ``"inconclusive"`` for A against B from their means and standard errors: the
    difference against :data:`VERDICT_SE` standard errors of the difference ``sqrt(se_a^2 + se_b^2)``; returns the
    word, the difference and its s.e.

    :param mean_a: A's mean. :param se_a: its standard error. :param mean_b: B's mean. :param se_b: its s.e.
    """
    diff = mean_a - mean_b
    se = math.hypot(se_a, se_b)
    if not math.isfinite(diff) or abs(diff) <= VERDICT_SE * se:
        return "inconclusive", diff, se
    return ("better" if diff > 0 else "worse"), diff, se


def verdict(a: np.ndarray, b: np.ndarray) -> tuple[str, float, float]:
    """:func:`welch` of two samples (each run's value); inconclusive unless both have at least two runs."""
    if min(len(a), len(b)) < 2:
        return "inconclusive", float(np.mean(a) - np.mean(b)), 0.0
    (mean_a, se_a, _), (mean_b, se_b, _) = mean_se(a), mean_se(b)
    return welch(mean_a, se_a, mean_b, se_b)


def instability(returns: np.ndarray, n_se: float = INSTABILITY_SE) -> float:
    """The share of one run's episodes whose return is more than ``n_se`` standard errors below the run's mean.

    The standard error is that of one episode's return about the run's mean: the sample standard deviation
    ``s = std(returns, ddof=1)`` of the run's returns, not ``s / sqrt(n)`` (the error of the mean, which shrinks
    with the number of episodes: at 80 episodes about 37 % of normally distributed returns lie more than
    ``3 s / sqrt(80)`` below the mean, so the share would count noise, not drops). An episode ``i`` counts when
    ``returns[i] < mean(returns) - n_se * s``; a run with constant returns (``s = 0``) has none. Pass the frozen
    phase's returns (episodes 21-100 of the ch5-ch7 protocols) to measure the "instabilities in the long-term
    performance" of sections 5.4 and 6.4.

    :param returns: one run's returns in episode order, ``(n_episodes,)``, at least 2.
    :param n_se: the number of standard errors (:data:`INSTABILITY_SE`).
    """
    returns = np.asarray(returns, dtype=np.float64)
    if returns.size < 2:
        raise ValueError(f"instability needs at least 2 episodes' returns, got {returns.size}.")
    s = float(np.std(returns, ddof=1))
    return float(np.mean(returns < returns.mean() - n_se * s)) if s > 0 else 0.0


def first_episode_dip(returns: np.ndarray) -> float:
    """How far one run's return falls from its first episode to its second: ``returns[0] - returns[1]``.

    Section 3.5.2: "every tested basis function exhibited a performance dip on the first episode, with the
    exception of tiling". In our Room runs (docs/RESULTS.md) the first episode, with zero initial weights and
    rewards of -1 a step, explores as if optimistically and scores better than a random policy; the dip is the
    second episode scoring below the first before the curve climbs, and tiles improve from the first episode on.
    Positive values are a dip; a configuration shows it when the mean over runs exceeds :data:`VERDICT_SE`
    standard errors of it (:func:`mean_se`).

    :param returns: one run's returns in episode order, ``(n_episodes,)``, at least 2.
    """
    returns = np.asarray(returns, dtype=np.float64)
    if returns.size < 2:
        raise ValueError(f"first_episode_dip needs at least 2 episodes' returns, got {returns.size}.")
    return float(returns[0] - returns[1])
