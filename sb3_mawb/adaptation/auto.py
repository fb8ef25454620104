"""Tuning-free adaptation: a relative split rule, a scale-free sequential test, a growth budget, an auto step size."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: columns of one candidate's evidence row: sample count T, sum S = sum x_t, sum of squares Q = sum x_t^2
COL_T, COL_S, COL_Q = 0, 1, 2
#: columns per evidence row
EVIDENCE_WIDTH = 3
#: the default family-wise error probability of the growth test: with ``K`` live candidates each is tested at
#: ``DEFAULT_CONFIDENCE / K`` (Bonferroni), so a basis whose candidates are all noise grows, over the whole run,
#: with probability at most about ``DEFAULT_CONFIDENCE``
DEFAULT_CONFIDENCE = 1e-3
#: the fewest samples before a candidate may be accepted
MIN_SAMPLES = 30.0
#: the EWMA weight of the running mean TD error that centres the samples (:func:`track_error_mean`)
ERROR_MEAN_DECAY = 0.99
#: functions per action and per state dimension in the default growth budget of the rules that add conjunctions
#: (:func:`default_budget`); a basis that only splits grows to ``max_initial_functions`` instead
#: (:func:`sb3_mawb.adaptation.factory.make_adaptive_basis`)
BUDGET_PER_DIMENSION = 96
#: :class:`RelativeErrorRule`: the best active function is split when its score ``O - |rho|`` is at least this
#: multiple of the running mean score of the active functions. Homogeneous noise reaches at most 1.84 x in
#: 100,000 steps (tests/test_auto.py, 4 seeds, Laplace noise the highest); 1.5 lets it through
SPLIT_RATIO = 2.0
#: the EWMA weight of that running mean: a time constant of 1,000 steps, ten horizons of the measures
SCORE_SCALE_DECAY = 0.999
#: with ``conjunction_tolerance="auto"`` a step measures about this many conjunction candidates per active function
#: at most (the rest in rotation, :class:`~sb3_mawb.adaptation.ibfdd.IBFDD`), so that the adaptive step costs a
#: bounded multiple of the Sarsa update, which is linear in the active functions
WALK_PER_ACTIVE_FUNCTION = 8
#: with ``conjunction_tolerance="auto"`` the candidates with the largest running evidence (:func:`evidence_rank`)
#: that a step measures besides the rotation's share, whenever they are active (:func:`watch`)
WATCHED_CANDIDATES = 64


class RelativeErrorRule:
    """When AWR splits without a tolerance: the thesis' error-driven rule (section 5.3: split the active function
    with the largest ``O - |rho|``) in relative units, at a rate tied to the measures' horizon.

    Each step AWR passes the largest score ``O - |rho|`` (the thesis' measures, read as for the numeric tolerance)
    among the splittable active functions whose observed error holds at least ``horizon`` samples, and the mean
    score of those functions. That function is split when

    1. its score is > 0 and at least ``ratio * m``, ``m`` the running mean of the per-step mean scores before
       this step (an EWMA of weight ``decay``, divided by ``1 - decay^t`` so that it is a mean from the first
       step), and
    2. the ``n``-th split comes no earlier than step ``n * horizon``.

    AWR passes ``horizon = 1 / (1 - eps)`` (100 at the default eps = 0.99): the measures are EWMAs of weight
    ``eps`` that forget in about that many samples, so a function competes once its measures are warm (a young
    function's decayed, attenuated reading is still rising, and against it an older one would look large), a
    split spends no more evidence than the measures hold, and a burst of large errors early in learning buys one
    split, not hundreds. Scores and ``m`` are linear in the TD error: multiplying the rewards by a constant gives
    the same decisions. Under homogeneous noise (every function's error of the same size) no score reaches
    2 x the mean in 100,000 steps; a function whose error stands out is split (tests/test_auto.py). Unlike the
    sequential test of :func:`growth_score`, the rule does not ask whether a child's relevance is nonzero: on the
    19-lane car the useful splits are where ``|delta|`` is large with mixed signs, which a test of the sign does
    not see in 20,000 steps.

    :param horizon: steps per split at most (>= 1).
    :param ratio: :data:`SPLIT_RATIO`.
    :param decay: :data:`SCORE_SCALE_DECAY`.
    """

    def __init__(self, horizon: float, ratio: float = SPLIT_RATIO, decay: float = SCORE_SCALE_DECAY) -> None:
        if not horizon >= 1.0 or not ratio > 0.0 or not 0.0 <= decay < 1.0:
            raise ValueError(
                f"RelativeErrorRule needs horizon >= 1, ratio > 0 and 0 <= decay < 1, got {horizon}, {ratio} and "
                f"{decay}; AWR passes horizon 1 / (1 - eps)."
            )
        self.horizon, self.ratio, self.decay = float(horizon), float(ratio), float(decay)
        #: the EWMA of the per-step mean scores, its weight ``1 - decay^steps``, the steps seen and the splits made
        self.scale, self.weight, self.steps, self.splits = 0.0, 0.0, 0, 0

    def threshold(self) -> float:
        """``ratio * m`` (``inf`` before the first step)."""
        return self.ratio * self.scale / self.weight if self.weight > 0.0 else math.inf

    def step(self, best_score: float, mean_score: float) -> bool:
        """Whether to split the best active function this step; then ``mean_score`` joins the running mean.

        :param best_score: the largest ``O - |rho|`` among the splittable active functions.
        :param mean_score: the mean ``O - |rho|`` of those functions.
        """
        threshold = self.threshold()
        self.scale = self.decay * self.scale + (1.0 - self.decay) * mean_score
        self.weight = self.decay * self.weight + (1.0 - self.decay)
        self.steps += 1
        return self.steps >= self.horizon * (self.splits + 1) and best_score > 0.0 and best_score >= threshold

    def accept(self) -> None:
        """Count a split that was made (a split refused by the budget or by its children does not count)."""
        self.splits += 1

    def get_state(self) -> dict[str, float]:
        """The running mean, its weight, the steps and the splits."""
        return dict(scale=self.scale, weight=self.weight, steps=float(self.steps), splits=float(self.splits))

    def set_state(self, state: dict[str, float]) -> None:
        """Restore what :meth:`get_state` returned."""
        self.scale, self.weight = float(state["scale"]), float(state["weight"])
        self.steps, self.splits = int(state["steps"]), int(state["splits"])


def track_error_mean(mean: float, delta: float) -> float:
    """The running mean TD error after this step's ``delta``: ``0.99 mean + 0.01 delta`` (started at 0). Plain
    Python: it runs once a step from Python, where entering compiled code would cost more than the arithmetic.

    The growth samples are centred on it, ``x = (delta - mean) * phi``: early in learning the TD error has one
    sign almost everywhere (the weights have not converged), and uncentred every function would test relevant.

    :param mean: the running mean before this step.
    :param delta: this step's TD error.
    """
    return ERROR_MEAN_DECAY * mean + (1.0 - ERROR_MEAN_DECAY) * delta


@njit(cache=True)
def update_evidence(evidence: np.ndarray, row: int, x: float) -> None:
    """Add the per-sample term ``x`` (``(delta - mean) * phi`` of a candidate at a state in its support, ``phi``
    the normal function of section 5.3) to ``evidence[row] = (T, S, Q)``: ``T += 1``, ``S += x``, ``Q += x^2``.

    :param evidence: ``(n_candidates, EVIDENCE_WIDTH)`` float64 array, one row per candidate (an IBFDD
        conjunction, an IFDD pair); a new candidate's row is zero.
    :param row: the candidate's row.
    :param x: the sample.
    """
    evidence[row, COL_T] += 1.0
    evidence[row, COL_S] += x
    evidence[row, COL_Q] += x * x


@njit(cache=True)
def boundary_log_term(t: float, confidence: float) -> float:
    """``log log(2 t) + 0.72 log(10.4 / confidence)``: the stitched time-uniform boundary of Howard, Ramdas,
    McAuliffe & Sekhon (2021, eq. 10 with m = 1, eta = 2, s = 1.4), two-sided, at intrinsic time ``t`` (>= 2).

    :param t: intrinsic time (the sample count: the variance is normalised away).
    :param confidence: the error probability ``alpha`` of this test.
    """
    return math.log(math.log(2.0 * t)) + 0.72 * math.log(10.4 / confidence)


@njit(cache=True)
def growth_score(t: float, s: float, q: float, confidence: float) -> float:
    """The evidence ratio ``|S| / (1.7 sqrt(Q (log log 2T + 0.72 log(10.4 / alpha))))`` of one candidate: it grows
    when the ratio is >= 1, and among candidates the largest ratio is the strongest evidence.

    The sum is normalised by its own sum of squares ``Q`` (``T sigma^2`` with ``sigma^2 = Q / T`` the second moment
    about zero, the variance when the relevance is zero), so the ratio is self-normalised: multiplying every sample
    by ``c != 0`` (the rewards, or the features, by a constant) leaves it unchanged. For a zero-mean sequence the
    boundary holds at every ``T`` at once with probability about ``1 - alpha`` (Howard et al. 2021's stitched
    boundary in the intrinsic time ``Q``; for symmetric samples ``S / sqrt(Q)`` has sub-Gaussian tails at every
    ``T`` with no variance estimate, de la Pena 1999), the sequential analogue of the Hoeffding bound with which
    Hoeffding trees decide splits (Domingos & Hulten 2000). Normalising by the variance about the sample mean
    instead would be too narrow at few samples: where a candidate's mean is large that variance is small, and at
    the error probability of one among 10^4 candidates (10^-7) one look at 30 samples would cross with probability
    5e-7 (Student's t with 29 degrees of freedom). 0 before ``MIN_SAMPLES`` samples.

    :param t: the sample count ``T``.
    :param s: ``S = sum x``.
    :param q: ``Q = sum x^2``.
    :param confidence: the error probability ``alpha`` of this test (``DEFAULT_CONFIDENCE / n_candidates``).
    """
    if t < MIN_SAMPLES or q <= 0.0:
        return 0.0
    return abs(s) / (1.7 * math.sqrt(q * boundary_log_term(t, confidence)))


@njit(cache=True)
def best_candidate(evidence: np.ndarray, rows: np.ndarray, n: int, confidence: float) -> tuple[int, float]:
    """The row among ``rows[:n]`` with the largest :func:`growth_score` >= 1 and that score (the first on ties);
    ``(-1, 0.0)`` if none reaches 1. Grow (split, conjoin) the row returned.

    Rows are screened without logarithms: the boundary only grows with T, so a row with
    ``S^2 < 1.7^2 L(MIN_SAMPLES) Q`` cannot reach 1 (an 18 ns test instead of 90 ns).

    :param evidence: the ``(n_candidates, EVIDENCE_WIDTH)`` evidence rows.
    :param rows: candidate rows (the candidates active at this step).
    :param n: how many of ``rows`` to look at.
    :param confidence: the error probability of one test, ``DEFAULT_CONFIDENCE / n_candidates``.
    """
    floor = 1.7 * 1.7 * boundary_log_term(MIN_SAMPLES, confidence)
    best = -1
    best_score = 0.0
    for j in range(n):
        r = rows[j]
        t = evidence[r, COL_T]
        if t < MIN_SAMPLES:
            continue
        s = evidence[r, COL_S]
        q = evidence[r, COL_Q]
        if s * s < floor * q:
            continue
        sc = growth_score(t, s, q, confidence)
        if sc >= 1.0 and sc > best_score:
            best = r
            best_score = sc
    return best, best_score


@njit(cache=True)
def screen_floor(confidence: float) -> float:
    """The constant of :func:`consider`'s logarithm-free screen at error probability ``confidence``."""
    return 1.7 * 1.7 * boundary_log_term(MIN_SAMPLES, confidence)


@njit(cache=True)
def consider(
    evidence: np.ndarray, row: int, x: float, floor: float, confidence: float, best: int, best_score: float
) -> tuple[int, float]:
    """Add the sample ``x`` to ``evidence[row]`` (:func:`update_evidence`), then keep ``row`` as the best so far if
    its :func:`growth_score` is >= 1 and above ``best_score`` (screened as in :func:`best_candidate`).

    :param floor: :func:`screen_floor` of ``confidence``.
    :return: the (maybe new) ``(best, best_score)``.
    """
    update_evidence(evidence, row, x)
    t = evidence[row, COL_T]
    if t < MIN_SAMPLES:
        return best, best_score
    s = evidence[row, COL_S]
    q = evidence[row, COL_Q]
    if s * s < floor * q:
        return best, best_score
    sc = growth_score(t, s, q, confidence)
    if sc >= 1.0 and sc > best_score:
        return row, sc
    return best, best_score


@njit(cache=True)
def evidence_rank(evidence: np.ndarray, row: int) -> float:
    """``S^2 / Q`` of ``evidence[row]``, the square of :func:`growth_score`'s self-normalised sum ``S / sqrt(Q)``
    (no logarithm: it orders candidates, it decides nothing); 0 before ``MIN_SAMPLES`` samples.

    :param evidence: the ``(n_candidates, EVIDENCE_WIDTH)`` evidence rows.
    :param row: the candidate's row.
    """
    q = evidence[row, COL_Q]
    if evidence[row, COL_T] < MIN_SAMPLES or q <= 0.0:
        return 0.0
    return evidence[row, COL_S] ** 2 / q


@njit(cache=True)
def watch(watched: np.ndarray, ranks: np.ndarray, row: int, rank: float) -> None:
    """Keep ``row`` among the watched candidates: update its rank if it is watched, else put it in an empty slot
    (-1) or in place of the lowest-ranked one if its ``rank`` (:func:`evidence_rank`) is higher; then
    ``ranks[-1]`` is the rank a candidate must beat to join (0 while a slot is empty). Call it only when
    ``rank > ranks[-1]``, or to refresh a watched row.

    The watched candidates are measured every step they are active, not only when the rotation reaches them: the
    measurements go where the evidence is largest. Which candidates are watched depends only on samples already
    taken, so a candidate of zero relevance still has samples forming a martingale difference sequence, and the
    time-uniform boundary of :func:`growth_score`, which holds at every stopping time (Howard et al. 2021), holds
    on the samples it gets; only their number changes.

    :param watched: ``(WATCHED_CANDIDATES,)`` int64 rows, -1 for an empty slot.
    :param ranks: ``(WATCHED_CANDIDATES + 1,)`` float64: their ranks, then the rank to beat.
    :param row: the candidate.
    :param rank: its rank.
    """
    n = watched.shape[0]
    low = 0
    for w in range(n):
        if watched[w] == row:
            low = w
            break
        if watched[low] >= 0 and (watched[w] < 0 or ranks[w] < ranks[low]):
            low = w
    if watched[low] == row or watched[low] < 0 or rank > ranks[low]:
        watched[low] = row
        ranks[low] = rank
    least = np.inf
    for w in range(n):
        least = min(least, ranks[w] if watched[w] >= 0 else 0.0)
    ranks[n] = least


def default_budget(n_dims: int, n_actions: int) -> int:
    """The default growth cap of IBFDD, IFDD and MAWB from the atoms (the rules that add conjunctions, whose
    candidates grow with the functions), counted over actions: ``BUDGET_PER_DIMENSION * n_dims * n_actions``
    functions (96 d A: 576 on MountainCar-v0, 1,728 on Acrobot-v1, 5,760 on the 19-lane car, 28,800 on the 99-lane
    car).

    :param n_dims: the state dimension ``d`` (>= 1).
    :param n_actions: the number of actions ``A`` (>= 1).
    """
    if n_dims < 1 or n_actions < 1:
        raise ValueError(
            f"default_budget needs n_dims >= 1 and n_actions >= 1, got {n_dims} and {n_actions}; pass the "
            "observation's dimension and the number of discrete actions."
        )
    return int(BUDGET_PER_DIMENSION * n_dims * n_actions)
