"""``step_size="auto"`` (sb3_mawb.sarsa.step_size): start values, feature-scale invariance, no divergence, growth."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.bases.active import ActiveSet
from sb3_mawb.bases.base import Growth
from sb3_mawb.bases.scaling import scale_into
from sb3_mawb.sarsa.kernels import sarsa_step
from sb3_mawb.sarsa.sarsa_lambda import SarsaLambda, TraceStore
from sb3_mawb.sarsa.step_size import AUTO_START, DEFAULT_META_STEP, DEFAULT_TAU, auto_step

N_STATES, N_ACTIONS, N_FEATURES = 7, 2, 5
#: a Fourier-like per-feature shrink (``||c||``): the start values follow it, the invariance must hold with it
SHRINK = np.array([1.0, 1.0, 2.0, math.sqrt(5.0), 3.0])
#: the start the walk's errors were measured at (its returns are 0 or 1 at random: a larger start is noisier)
WALK_START = 0.01


def _problem(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A random walk on 7 states (ends at both sides, reward 1 on the right), 2 actions that both move at random;
    sparse positive features (2-3 of 5 active per state). Returns the features (states x features) and the true
    values of the non-terminal states (1/6 .. 5/6 for a symmetric walk with gamma 1)."""
    rng = np.random.default_rng(seed)
    feats = np.zeros((N_STATES, N_FEATURES))
    for s in range(N_STATES):
        on = rng.choice(N_FEATURES, size=2 + s % 2, replace=False)
        feats[s, on] = rng.uniform(0.2, 1.0, size=on.size)
    values = np.arange(N_STATES) / (N_STATES - 1)
    return feats, values


def _run_td(
    feature_scale: float, steps: int, theta: float = DEFAULT_META_STEP, seed: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sarsa(0.9) with ``step_size="auto"`` through :func:`sarsa_step` on the walk (trace threshold 0: the learner's
    absolute 1e-4 would drop different traces at another feature scale); returns the Q trajectory of state 3 every
    100 steps, the final weights, the final Q of every state and action, and the final step sizes."""
    feats, _ = _problem()
    feats = feats * feature_scale
    rng = np.random.default_rng(seed)
    w = np.zeros((N_FEATURES, N_ACTIONS))
    log_alpha = np.full((N_FEATURES, N_ACTIONS), np.nan)
    h, eta, xhat = np.zeros((N_FEATURES, N_ACTIONS)), np.zeros((N_FEATURES, N_ACTIONS)), np.zeros(2 * w.size)
    traces = TraceStore(N_FEATURES, N_ACTIONS)

    def active(s: int) -> tuple[np.ndarray, np.ndarray, int]:
        idx = np.flatnonzero(feats[s]).astype(np.int64)
        return idx, feats[s, idx].copy(), idx.size

    traj = []
    s, a = 3, int(rng.integers(N_ACTIONS))
    for step in range(steps):
        s1 = s + (1 if rng.random() < 0.5 else -1)
        terminal = s1 in (0, N_STATES - 1)
        a1 = int(rng.integers(N_ACTIONS))
        idx0, val0, n0 = active(s)
        idx1, val1, n1 = active(s1)
        _, _, ok = sarsa_step(
            w, SHRINK, traces.ids, traces.actions, traces.values, traces.pos, traces.count, idx0, val0,
            -np.ones(n0, dtype=np.int64), n0, a, float(s1 == N_STATES - 1), idx1, val1, n1, a1, not terminal,
            terminal, 1.0, 0.9, 0.0, False, False, 1.0, True, log_alpha, h, eta, xhat, theta, DEFAULT_TAU, WALK_START,
            bool(np.all(SHRINK == 1.0)),
        )  # fmt: skip
        assert ok
        s, a = (3, int(rng.integers(N_ACTIONS))) if terminal else (s1, a1)
        if step % 100 == 0:
            traj.append(feats[3] @ w)
    return np.asarray(traj), w, feats @ w, np.exp(log_alpha)


@pytest.mark.parametrize("theta", [DEFAULT_META_STEP, 0.01])
def test_auto_step_invariant_to_feature_scale(theta: float) -> None:
    """Features x 8: the same Q at every step, weights / 8, step sizes / 64."""
    traj1, w1, q1, alpha1 = _run_td(1.0, 5000, theta)
    traj8, w8, q8, alpha8 = _run_td(8.0, 5000, theta)
    np.testing.assert_allclose(traj8, traj1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(q8, q1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(w8 * 8.0, w1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(alpha8 * 64.0, alpha1, rtol=1e-9)


@pytest.mark.parametrize("theta", [DEFAULT_META_STEP, 0.01])
def test_auto_step_finite_and_learns_on_the_walk(theta: float) -> None:
    # the 5 inner states' values are exactly representable (rank 5); measured mean errors 0.11-0.13 after 30,000
    # steps over theta in {0, 0.01} and 3 seeds (the walk is noisy: its returns are 0 or 1)
    _, values = _problem()
    _, w, q, _ = _run_td(1.0, 30_000, theta)
    assert np.isfinite(w).all()
    inner = slice(1, N_STATES - 1)
    error = np.abs(q[inner] - values[inner, None]).mean()
    assert error < 0.2  # 0.5 at w = 0


def _step(w, la, h, eta, idx, val, shrink):
    """One terminal :func:`auto_step` with reward 1 at a state whose active functions ``idx`` (values ``val``) hold
    traces ``val`` and nothing else; returns the normaliser M."""
    n = len(idx)
    traces = TraceStore(w.shape[0], 1)
    traces.ids[:n], traces.values[:n], traces.pos[idx, 0], traces.count[0] = idx, val, np.arange(n), n
    return auto_step(
        w, shrink, traces.ids, traces.actions, traces.values, traces.pos, traces.count, idx, val,
        -np.ones(n, dtype=np.int64), n, 0, idx, val, 0, 0, False, 1.0, 1.0 - val @ w[idx, 0], la, h, eta,
        np.zeros(2 * n), DEFAULT_META_STEP, DEFAULT_TAU, AUTO_START,
    )  # fmt: skip


def test_auto_step_by_hand_first_step() -> None:
    # two active features of value 1 and 2 with shrink 1 and 4: the weighted norm is 1 + 4 / 4 = 2, so alpha starts
    # at AUTO_START / 2 and AUTO_START / 8; M = sum alpha e^2 = AUTO_START (1 / 2 + 4 / 8) < 1 leaves them; the
    # terminal step with delta 1 moves Q(s) by sum alpha e^2 = AUTO_START
    w, la = np.zeros((2, 1)), np.full((2, 1), np.nan)
    h, eta = np.zeros((2, 1)), np.zeros((2, 1))
    idx, val = np.array([0, 1]), np.array([1.0, 2.0])
    assert _step(w, la, h, eta, idx, val, np.array([1.0, 4.0])) == 1.0
    np.testing.assert_allclose(np.exp(la[:, 0]), [AUTO_START / 2, AUTO_START / 8], rtol=1e-12)
    np.testing.assert_allclose(w[:, 0], [AUTO_START / 2, AUTO_START / 4], rtol=1e-12)
    assert val @ w[:, 0] == pytest.approx(AUTO_START, rel=1e-12)


def test_new_function_starts_afresh_and_others_keep_their_step_size() -> None:
    """A function added by growth (SarsaLambda.apply marks its rows NaN) starts at AUTO_START / ||phi(s)||^2 at the
    first state it is active in; a function learning already keeps its (normalised) step size."""
    lq = SarsaLambda(2, 1, step_sizes=True)
    idx, val, shrink = np.array([0]), np.array([1.0]), np.ones(3)
    for _ in range(3):
        _step(lq.weights, lq.log_alpha, lq.h, lq.eta, idx, val, shrink)
    old = lq.log_alpha[0, 0]
    assert math.exp(old) == pytest.approx(AUTO_START, rel=1e-12)
    lq.apply(Growth(added=[2]), 3)  # a new function 2 (a conjunction or a split child)
    assert math.isnan(lq.log_alpha[2, 0]) and lq.h[2, 0] == 0.0
    idx, val = np.array([0, 2]), np.array([1.0, 3.0])
    _step(lq.weights, lq.log_alpha, lq.h, lq.eta, idx, val, shrink)
    assert math.exp(lq.log_alpha[2, 0]) == pytest.approx(AUTO_START / 10.0, rel=1e-12)
    assert lq.log_alpha[0, 0] == old  # M = AUTO_START (1 + 9 / 10) < 1: no shrinking


# ---------------------------------------------------------------- in the learner


@pytest.mark.parametrize(
    ("env_id", "extractor"),
    [
        ("MountainCar-v0", dict(family="bspline", order=2, scale=2)),
        ("MountainCar-v0", dict(family="fourier", order=3)),
        ("Acrobot-v1", dict(family="bspline", order=2, scale=1)),
        ("MountainCar-v0", dict(basis="mawb", per_action=True)),
    ],
)
def test_auto_step_never_diverges_and_stays_below_its_start(env_id: str, extractor: dict) -> None:
    """With theta = 0 a step size never rises above its start AUTO_START / ||phi(s)||^2 (weighted by the shrink) at
    the first state it is active in (the normaliser only shrinks it), so every alpha is at most AUTO_START over the
    smallest ||phi(s)||^2 of any action (200 random states, with 1.5 x slack for states not drawn); the weights stay
    finite, growth included (split children and conjunctions start afresh)."""
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", env_id, seed=0, step_size="auto", policy_kwargs=dict(features_extractor_kwargs=extractor)
    )
    model.learn(5000)
    lq = model.extractor.sarsa
    active = ~np.isnan(lq.log_alpha)
    assert active.any() and np.isfinite(lq.weights).all() and np.isfinite(lq.h).all()
    assert lq.log_alpha.shape == lq.weights.shape  # grown with the basis
    rng = np.random.default_rng(0)
    space = model.observation_space
    low, high = np.maximum(space.low, -10.0), np.minimum(space.high, 10.0)
    smallest = min(_weighted_norms(model, rng.uniform(low, high)).min() for _ in range(200))
    assert np.exp(lq.log_alpha[active]).max() <= AUTO_START / smallest * 1.5


def _weighted_norms(model: AdaptiveLinearSarsa, obs: np.ndarray) -> np.ndarray:
    """``sum_j phi_j(s)^2 / shrink_j`` over the functions of each action (shared ones and those it owns)."""
    ext = model.extractor
    act = ActiveSet(ext.basis)
    scale_into(np.asarray(obs, dtype=np.float64), ext.scaler.low, ext.scaler.inv_range, act.s)
    act.fill()
    idx, val, own = act.idx[: act.n], act.val[: act.n], act.own[: act.n]
    sq = val**2 / ext.basis.shrink[idx]
    return np.array([sq[(own < 0) | (own == a)].sum() for a in range(ext.n_actions)])


def test_auto_step_size_learns_mountain_car_with_a_fixed_basis() -> None:
    model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0, step_size="auto", exploration_rate=0.0)
    model.learn(30_000)
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=1)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, _ = env.step(int(model.predict(obs, deterministic=True)[0]))
    assert terminated  # the greedy policy reaches the goal within the 200-step limit


@pytest.mark.parametrize(
    ("extractor", "expected"),
    [
        ({}, "alpha_bounds"),
        (dict(basis="fixed", family="fourier", order=2), "alpha_bounds"),
        (dict(basis="mawb"), "auto"),
        (dict(basis="awr"), "auto"),
        (dict(basis="ibfdd"), "alpha_bounds"),
        (dict(basis="ifdd"), "alpha_bounds"),
    ],
)
def test_the_default_step_size_follows_the_basis(extractor: dict, expected: str) -> None:
    kwargs = dict(features_extractor_kwargs=extractor)
    model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", policy_kwargs=kwargs)
    assert model.step_size == expected
    assert model.extractor.sarsa.step_sizes == (expected == "auto")


def test_a_named_step_size_wins_over_the_basis_default_and_the_default_is_the_named_run(tmp_path) -> None:
    mawb = dict(features_extractor_kwargs=dict(basis="mawb"))
    named = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0, step_size="alpha_bounds", policy_kwargs=mawb)
    assert named.step_size == "alpha_bounds"
    default = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=mawb)
    auto = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0, step_size="auto", policy_kwargs=mawb)
    default.learn(2000)
    auto.learn(2000)
    assert default.basis.n_basis == auto.basis.n_basis > 36  # grown past the 6 x 6 start
    assert np.array_equal(default.extractor.sarsa.weights, auto.extractor.sarsa.weights)
    assert np.array_equal(default.extractor.sarsa.log_alpha, auto.extractor.sarsa.log_alpha, equal_nan=True)
    default.save(tmp_path / "m")
    assert AdaptiveLinearSarsa.load(tmp_path / "m").step_size == "auto"
    named.step_size = None  # an assignment of None takes the basis' default too, with its step sizes
    assert named.step_size == "auto" and named.extractor.sarsa.step_sizes


def test_alpha_bounds_falls_with_growth_where_the_frozen_start_keeps_it() -> None:
    """The reason an adaptive basis defaults to ``"auto"``: alpha bounds' one step size is the least any transition
    has needed, and a growing basis drives it down for every function. Default MAWB on MountainCar-v0, seed 0, 5,000
    steps: 0.141 growing (156 functions) against 0.388 with the same 36-function start frozen."""
    alphas = []
    for frozen in (False, True):
        model = AdaptiveLinearSarsa(
            "WaveletPolicy", "MountainCar-v0", seed=0, step_size="alpha_bounds",
            policy_kwargs=dict(features_extractor_kwargs=dict(basis="mawb")),
        )  # fmt: skip
        if frozen:
            model.basis.freeze()
        model.learn(5000)
        alphas.append(model.alpha)
    assert alphas[0] < 0.5 * alphas[1] < 0.5
