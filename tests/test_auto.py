"""The tuning-free rules of sb3_mawb.adaptation.auto on synthetic sequences: growth test, budget, auto step size."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from helpers import detection_bound
from numba import njit

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.adaptation.auto import (
    DEFAULT_CONFIDENCE,
    EVIDENCE_WIDTH,
    MIN_SAMPLES,
    WATCHED_CANDIDATES,
    RelativeErrorRule,
    best_candidate,
    boundary_log_term,
    consider,
    default_budget,
    evidence_rank,
    growth_score,
    screen_floor,
    track_error_mean,
    update_evidence,
    watch,
)
from sb3_mawb.adaptation.measures import COL_T, WIDTH, read_measure, update_measure


def first_acceptance(samples: np.ndarray, confidence: float = DEFAULT_CONFIDENCE) -> int:
    """The 1-based sample count at which one candidate fed ``samples`` is first accepted (0: never); the
    screened :func:`best_candidate` and the exact :func:`growth_score` must agree at every step."""
    ev = np.zeros((1, EVIDENCE_WIDTH))
    row = np.zeros(1, dtype=np.int64)
    for t, x in enumerate(samples, start=1):
        update_evidence(ev, 0, float(x))
        accepted = best_candidate(ev, row, 1, confidence)[0] == 0
        assert accepted == (growth_score(ev[0, 0], ev[0, 1], ev[0, 2], confidence) >= 1.0)
        if accepted:
            return t
    return 0


def test_evidence_row_is_count_sum_and_sum_of_squares() -> None:
    ev = np.zeros((2, EVIDENCE_WIDTH))
    for x in (1.5, -2.0, 4.0):
        update_evidence(ev, 1, x)
    assert ev[0].tolist() == [0.0, 0.0, 0.0]
    assert ev[1].tolist() == [3.0, 3.5, 1.5**2 + 4.0 + 16.0]


def test_score_by_hand() -> None:
    # T = 100, S = 50, Q = 125: |S| / (1.7 sqrt(Q L)) with L = log log 200 + 0.72 log(10.4e3)
    t, s, q = 100.0, 50.0, 125.0
    expected = 50.0 / (1.7 * math.sqrt(125.0 * (math.log(math.log(200.0)) + 0.72 * math.log(10.4e3))))
    assert growth_score(t, s, q, 1e-3) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.9116, abs=1e-4)  # 50 / (1.7 sqrt(125 x 8.327))


def test_score_needs_min_samples_and_is_bounded_for_constant_samples() -> None:
    assert growth_score(MIN_SAMPLES - 1, 29.0, 29.0, 1e-3) == 0.0
    assert growth_score(MIN_SAMPLES, 0.0, 0.0, 1e-3) == 0.0
    # every sample the same: S / sqrt(Q L) = sqrt(T / L), accepted once T >= 1.7^2 L
    t = 100.0
    assert growth_score(t, t, t, 1e-3) == pytest.approx(math.sqrt(t / boundary_log_term(t, 1e-3)) / 1.7, rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_noise_only_is_never_accepted_in_100000_samples(seed: int) -> None:
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(100_000) if seed % 2 == 0 else rng.laplace(size=100_000)
    assert first_acceptance(noise) == 0


def test_detection_bound_value() -> None:
    assert detection_bound(0.1) == 6519


@pytest.mark.parametrize("seed", range(10))
def test_relevance_of_a_tenth_of_the_noise_is_accepted_within_the_bound(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    sigma = 3.0
    samples = 0.1 * sigma + sigma * rng.standard_normal(20_000)
    t = first_acceptance(samples)
    assert 0 < t <= detection_bound(0.1)


def _run_selection(scale: float, seed: int = 7, steps: int = 30_000, k: int = 40) -> list[tuple[int, int]]:
    """A synthetic growth run: k candidates, 5 active per step; ``x = (delta - mean) phi`` with delta = noise plus
    a relevance on candidates 3 and 17; the best candidate with score >= 1 is accepted and its row restarts."""
    rng = np.random.default_rng(seed)
    ev = np.zeros((k, EVIDENCE_WIDTH))
    rows = np.zeros(5, dtype=np.int64)
    mean = 0.0
    out = []
    for step in range(steps):
        rows[:] = rng.choice(k, size=5, replace=False)
        phi = rng.uniform(0.1, 1.0, size=5)
        delta = scale * (rng.standard_normal() - 2.0)
        mean = track_error_mean(mean, delta)
        for j in range(5):
            bias = scale * 0.4 if rows[j] in (3, 17) else 0.0
            update_evidence(ev, rows[j], (delta - mean + bias) * phi[j])
        best, score = best_candidate(ev, rows, 5, DEFAULT_CONFIDENCE / k)
        if score >= 1.0:
            out.append((step, int(best)))
            ev[best] = 0.0
    return out


def test_decisions_invariant_to_reward_scale() -> None:
    base = _run_selection(1.0)
    assert len(base) >= 4 and {c for _, c in base} == {3, 17}
    assert _run_selection(1000.0) == base


def test_best_candidate_picks_the_largest_score() -> None:
    ev = np.zeros((3, EVIDENCE_WIDTH))
    rng = np.random.default_rng(3)
    for x in rng.standard_normal(500):
        update_evidence(ev, 0, x + 0.1)
        update_evidence(ev, 1, x + 0.5)
        update_evidence(ev, 2, x - 1.0)
    scores = [growth_score(*ev[r], 1e-3) for r in range(3)]
    best, score = best_candidate(ev, np.array([0, 1, 2]), 3, 1e-3)
    assert scores[0] < 1.0 < scores[1] < scores[2]
    assert best == 2 and score == scores[2]
    assert best_candidate(ev, np.array([0, 1]), 2, 1e-3) == (1, scores[1])
    assert best_candidate(ev, np.array([0]), 1, 1e-3) == (-1, 0.0)  # below 1: nothing to grow
    assert best_candidate(ev, np.array([0]), 0, 1e-3) == (-1, 0.0)


def test_error_mean_is_an_ewma() -> None:
    m = 0.0
    for d in (1.0, 1.0):
        m = track_error_mean(m, d)
    assert m == pytest.approx(0.01 + 0.99 * 0.01, rel=1e-12)


def test_default_budget() -> None:
    assert default_budget(2, 3) == 576
    assert default_budget(6, 3) == 1728
    assert default_budget(20, 3) == 5760  # the 19-lane car: below the thesis' 6,000
    assert default_budget(100, 3) == 28800
    with pytest.raises(ValueError, match="n_dims >= 1"):
        default_budget(0, 3)


# ---------------------------------------------------------------- many live candidates, the rotation and the watch

#: live candidates in the synthetic runs below, and the error probability each is tested at (Bonferroni)
MANY = 100_000
MANY_CONFIDENCE = DEFAULT_CONFIDENCE / MANY


@njit(cache=True)
def _many_run(k, stride, steps, effect, n_watched, seed, real_always=False):  # pragma: no cover - compiled
    """A synthetic IBFDD run as ``ibfdd.candidate_measures`` walks it: ``k`` live candidates; at step ``t`` those
    with ``(c + t) % stride == 0`` are measured (the rotation; or the candidates active at this state, each at one
    state in ``stride``), then the ``n_watched`` watched ones not measured yet (0: no watch), and candidate 0 at
    every step if ``real_always``. A sample is standard normal, plus ``effect`` for candidate 0 (the one real
    candidate; ``effect = 0``: all noise). Each candidate is tested at ``DEFAULT_CONFIDENCE / k``. Returns the step
    of the first acceptance, the candidate and its samples then; ``(-1, -1, 0)`` if none in ``steps`` steps."""
    np.random.seed(seed)
    evidence = np.zeros((k, EVIDENCE_WIDTH))
    watched = -np.ones(max(n_watched, 1), dtype=np.int64)
    ranks = np.zeros(watched.shape[0] + 1)
    confidence = DEFAULT_CONFIDENCE / k
    floor = screen_floor(confidence)
    for t in range(steps):
        best, score = -1, 0.0
        if real_always and t % stride != 0:  # candidate 0 is not in this step's share: measure it too
            best, score = consider(evidence, 0, np.random.standard_normal() + effect, floor, confidence, best, score)
        for c in range(t % stride and stride - t % stride, k, stride):  # (c + t) % stride == 0
            x = np.random.standard_normal() + (effect if c == 0 else 0.0)
            best, score = consider(evidence, c, x, floor, confidence, best, score)
            rank = evidence_rank(evidence, c)
            if n_watched > 0 and rank > ranks[-1]:
                watch(watched, ranks, c, rank)
        if n_watched > 0 and stride > 1:
            for w in range(n_watched):
                c = watched[w]
                if c < 0:
                    continue
                if (c + t) % stride != 0:
                    x = np.random.standard_normal() + (effect if c == 0 else 0.0)
                    best, score = consider(evidence, c, x, floor, confidence, best, score)
                watch(watched, ranks, c, evidence_rank(evidence, c))
        if best >= 0:
            return t, best, int(evidence[best, COL_T])
    return -1, -1, 0


def test_detection_bound_among_many_candidates() -> None:
    """Testing each of 10^5 candidates at 10^-3 / 10^5 instead of 10^-3 costs 55 % more samples at a relevance of
    0.1 x the noise (the boundary grows with the logarithm of the number of candidates), 60 % at 0.05."""
    assert detection_bound(0.1, confidence=MANY_CONFIDENCE) == 10119
    assert detection_bound(0.05, confidence=MANY_CONFIDENCE) == 40692
    assert detection_bound(0.05) == 26329


def test_small_samples_of_many_noise_candidates_are_not_accepted() -> None:
    """10^4 noise candidates, all measured for 300 steps, 20 seeds, each tested at 10^-7: none accepted. (With the
    variance about the sample mean in place of ``Q / T`` one of the 20 runs accepted a noise candidate at its 44th
    sample: at 6.5 standard deviations Student's t with 43 degrees of freedom has 10^3 times the normal tail.)"""
    assert [_many_run(10_000, 1, 300, 0.0, 0, seed)[1] for seed in range(20)] == [-1] * 20


def test_watch_keeps_the_highest_ranks() -> None:
    watched, ranks = -np.ones(3, dtype=np.int64), np.zeros(4)
    for row, rank in ((5, 2.0), (6, 1.0), (7, 3.0)):
        watch(watched, ranks, row, rank)
    assert watched.tolist() == [5, 6, 7] and ranks.tolist() == [2.0, 1.0, 3.0, 1.0]  # full: the rank to beat is 1
    watch(watched, ranks, 8, 0.5)  # below the lowest: not watched
    assert watched.tolist() == [5, 6, 7]
    watch(watched, ranks, 9, 4.0)  # replaces the lowest (row 6)
    assert watched.tolist() == [5, 9, 7] and ranks[-1] == 2.0
    watch(watched, ranks, 7, 0.1)  # a watched row's rank is refreshed, even downwards
    assert watched.tolist() == [5, 9, 7] and ranks.tolist() == [2.0, 4.0, 0.1, 0.1]


def test_evidence_rank_is_the_squared_self_normalised_sum() -> None:
    ev = np.zeros((1, EVIDENCE_WIDTH))
    for x in (1.0, 2.0, 3.0) * 10:
        update_evidence(ev, 0, x)
    assert evidence_rank(ev, 0) == pytest.approx(60.0**2 / 140.0, rel=1e-12)  # T 30, S 60, Q 140
    ev[0, COL_T] = MIN_SAMPLES - 1
    assert evidence_rank(ev, 0) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_one_real_among_100000_candidates_is_accepted_within_the_bound(seed: int) -> None:
    """10^5 live candidates, each noise one active at one step in 100 (1,000 a step); the real one (relevance 0.1 x
    the noise) active at every step is the first accepted, within ``detection_bound(0.1, 10^-3 / 10^5) = 10,119``
    steps (its samples): the bound derived above, with the Bonferroni share of 10^5 candidates."""
    step, row, samples = _many_run(MANY, 100, 11_000, 0.1, 0, seed, True)
    assert row == 0 and samples == step + 1 <= detection_bound(0.1, confidence=MANY_CONFIDENCE)


@pytest.mark.slow
def test_no_noise_candidate_among_100000_is_accepted_in_100000_steps() -> None:
    """10^5 noise candidates in a rotation of stride 100 (1,000 measured a step, 1,000 samples each over the run),
    and the watch measuring the 64 of largest running evidence at every step (up to 100,000 samples each): none is
    accepted. The watch picks what to measure from the samples already taken, and a candidate's test stays valid
    on the samples it gets."""
    assert _many_run(MANY, 100, 100_000, 0.0, WATCHED_CANDIDATES, 11) == (-1, -1, 0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_the_watch_finds_the_real_candidate_the_rotation_starves(seed: int) -> None:
    """10^4 candidates in a rotation of stride 20 (the 99-lane car's is about 17), one real (relevance 0.1 x the
    noise). The rotation alone gives it one sample in 20 steps, so it needs about 20 x ``detection_bound(0.1,
    10^-7) = 9,428`` steps; with the watch it is measured at every step once its running evidence is among the 64
    largest, and it is accepted within 4 x the bound in steps (measured: 0.3-1.3 x); the rotation alone accepts
    nothing by then."""
    k, stride = 10_000, 20
    bound = detection_bound(0.1, confidence=DEFAULT_CONFIDENCE / k)
    step, row, samples = _many_run(k, stride, 4 * bound, 0.1, WATCHED_CANDIDATES, seed)
    assert row == 0 and samples <= bound and step < 4 * bound
    assert _many_run(k, stride, 4 * bound, 0.1, 0, seed) == (-1, -1, 0)  # the rotation alone: not yet


# ---------------------------------------------------------------- the relative split rule (AWR, split_tolerance="auto")


def _split_run(
    steps: int, seed: int, hot: float = 1.0, scale: float = 1.0, laplace: bool = False, k: int = 40, active: int = 5
) -> list[tuple[int, int]]:
    """A synthetic AWR run on :class:`RelativeErrorRule`, as ``awr.awr_measures`` feeds it: k functions of the same
    support (omega 1), ``active`` of them active per step with values ``phi ~ U(0.1, 1)``; the TD error is
    ``scale * noise``, times ``hot`` when function 3 is active (a region whose error stands out). Each function's
    relevance and observed error are the measures of chapter 4 (variant "both", eps 0.99); the functions with at
    least a horizon (``1 / (1 - eps) = 100``) of samples are scored ``O - |rho|``; a split function's measures
    restart (as a child's observed error does). Returns the (step, function) of every split."""
    eps = 0.99
    horizon = 1.0 / (1.0 - eps)
    rng = np.random.default_rng(seed)
    stats = np.zeros((k, 2 * WIDTH))
    rule = RelativeErrorRule(horizon)
    noise = rng.laplace(size=steps) if laplace else rng.standard_normal(steps)
    out = []
    for step in range(steps):
        rows = rng.choice(k, size=active, replace=False)
        phi = rng.uniform(0.1, 1.0, size=active)
        delta = scale * noise[step] * (hot if 3 in rows else 1.0)
        best, best_score, total, count = -1, -math.inf, 0.0, 0
        for i, v in zip(rows, phi, strict=True):
            update_measure(stats, i, 0, delta * v, eps)
            update_measure(stats, i, WIDTH, abs(delta) * v, eps)
            if stats[i, WIDTH + COL_T] < horizon:
                continue
            score = read_measure(*stats[i, WIDTH:], 1.0, 3, eps) - abs(read_measure(*stats[i, :WIDTH], 1.0, 3, eps))
            total, count = total + score, count + 1
            if score > best_score:
                best, best_score = int(i), score
        if best >= 0 and rule.step(best_score, total / count):
            rule.accept()
            out.append((step, best))
            stats[best] = 0.0
    return out


def test_relative_rule_by_hand() -> None:
    # horizon 2, ratio 2, decay 0.5: m is the bias-corrected EWMA of the step means before each step
    rule = RelativeErrorRule(2.0, ratio=2.0, decay=0.5)
    assert rule.threshold() == math.inf
    assert rule.step(5.0, 1.0) is False  # no mean yet (threshold inf), and step 1 < horizon
    assert rule.threshold() == pytest.approx(2.0 * 0.5 / 0.5)  # m = 1
    assert rule.step(1.9, 3.0) is False  # 1.9 < 2 x 1
    assert rule.threshold() == pytest.approx(2.0 * (0.25 + 1.5) / 0.75)  # m = (0.5 x 0.5 x 1 + 0.5 x 3) / 0.75
    assert rule.step(4.7, 1.0) is True  # 4.7 >= 4.67 and step 3 >= 2 x 1
    rule.accept()
    assert rule.step(100.0, 1.0) is True  # the second split no earlier than step 2 x 2 = 4
    rule.accept()
    assert rule.step(100.0, 1.0) is False  # the third no earlier than step 6
    assert rule.step(100.0, 1.0) is True
    assert rule.step(100.0, 1.0) is True  # not accepted (refused by the budget, say): due again
    state = rule.get_state()
    again = RelativeErrorRule(2.0, ratio=2.0, decay=0.5)
    again.set_state(state)
    assert again.get_state() == state and again.threshold() == rule.threshold()
    with pytest.raises(ValueError, match="horizon >= 1"):
        RelativeErrorRule(0.5)


@pytest.mark.parametrize("seed", range(4))
def test_relative_rule_never_splits_homogeneous_noise_in_100000_steps(seed: int) -> None:
    assert _split_run(100_000, seed, laplace=seed % 2 == 1) == []


@pytest.mark.parametrize("seed", range(10))
def test_relative_rule_splits_a_function_whose_error_stands_out_first_within_the_bound(seed: int) -> None:
    """Function 3's error is 3 x the others' where it is active. Its observed error tends to about 3 c (c the
    others' level) and the others' to about 1.2 c (they share 4/39 of their steps with it), so once it holds a
    horizon of samples it is far above ``SPLIT_RATIO = 2`` x the mean; it is active with probability 1/8, and
    100 visits come within 1,100 steps unless a Binomial(1100, 1/8) (mean 137.5, s.d. 11) falls 3.4 s.d. short."""
    splits = _split_run(3_000, 100 + seed, hot=3.0)
    assert splits[0][1] == 3 and splits[0][0] <= 1_100


def test_relative_rule_is_invariant_to_reward_scale_and_keeps_its_rate() -> None:
    base = _split_run(20_000, 7, hot=3.0)
    assert len(base) >= 10 and {c for _, c in base} == {3}
    assert _split_run(20_000, 7, hot=3.0, scale=1000.0) == base
    assert all(step + 1 >= 100 * n for n, (step, _) in enumerate(base, start=1))  # the n-th split at step >= 100 n


# ---------------------------------------------------------------- the defaults, in the learner


class ScaledReward(gym.RewardWrapper):
    def __init__(self, env: gym.Env, factor: float) -> None:
        super().__init__(env)
        self.factor = factor

    def reward(self, reward: float) -> float:
        return self.factor * reward


def _default_mawb(factor: float, per_action: bool) -> AdaptiveLinearSarsa:
    env = ScaledReward(gym.make("MountainCar-v0"), factor)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy",
        env,
        seed=3,
        policy_kwargs=dict(features_extractor_kwargs=dict(basis="mawb", per_action=per_action)),
    )
    model.learn(4000)
    return model


@pytest.mark.parametrize("per_action", [True, False])
def test_default_growth_is_the_same_at_any_reward_scale(per_action: bool) -> None:
    """Default MAWB (auto tolerances, alpha bounds) on MountainCar-v0 with rewards x1 and x1024: the same functions,
    in the same order, and Q scaled by 1024. (A power of two scales every floating-point operation exactly; with
    x1000 the rounding differs in the last bits, near-equal Q values can break ties the other way and the runs
    drift apart, though the rule itself is invariant: see the synthetic test above.)"""
    one, big = _default_mawb(1.0, per_action), _default_mawb(1024.0, per_action)
    b1, b2 = one.basis, big.basis
    assert b1.n_splits + b1.n_conjunctions > 5  # it grew
    assert [b1.store.atoms_of(int(t)) for t in b1.function_ids()] == [
        b2.store.atoms_of(int(t)) for t in b2.function_ids()
    ]
    states = np.random.default_rng(0).uniform([-1.2, -0.07], [0.6, 0.07], (200, 2))
    np.testing.assert_array_equal(big.q_values(states), 1024.0 * one.q_values(states))


def test_default_budget_caps_growth_with_one_warning() -> None:
    """The default cap of a basis with conjunctions (MAWB per action on Acrobot-v1 starts from the atoms) is 96
    functions per dimension for each action's basis: 96 x 6 x 3."""
    model = AdaptiveLinearSarsa(
        "WaveletPolicy",
        "Acrobot-v1",
        seed=0,
        policy_kwargs=dict(features_extractor_kwargs=dict(basis="mawb", per_action=True)),
    )
    assert model.basis.max_basis_size == default_budget(6, 3) == 1728
    kwargs = dict(basis="mawb", split_tolerance=5.0, conjunction_tolerance=0.2)
    thesis = AdaptiveLinearSarsa(
        "WaveletPolicy", "Acrobot-v1", seed=0, policy_kwargs=dict(features_extractor_kwargs=kwargs)
    )
    assert thesis.basis.max_basis_size is None  # numeric tolerances: the thesis' mode, uncapped as before
