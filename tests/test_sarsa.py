"""Tests of the Sarsa(lambda) kernels against hand computations, and of bootstrapping on truncation in learn."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.callbacks import BaseCallback

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.bases.base import Growth
from sb3_mawb.sarsa.exploration import EpsilonSchedule
from sb3_mawb.sarsa.kernels import NO_AUTO, sarsa_step, select_action
from sb3_mawb.sarsa.sarsa_lambda import SarsaLambda, TraceStore

GAMMA, LAMBDA = 0.9, 0.5  # decay gamma * lambda = 0.45


def make_params(replacing: bool = False, alpha_bounds: bool = False, threshold: float = 0.0) -> dict[str, Any]:
    return dict(gamma=GAMMA, lam=LAMBDA, threshold=threshold, replacing=replacing, alpha_bounds=alpha_bounds)


def step(
    weights: np.ndarray,
    shrink: np.ndarray,
    traces: TraceStore,
    params: dict[str, Any],
    alpha: np.ndarray,
    s: tuple[list[int], list[float]],
    a0: int,
    reward: float,
    s_next: tuple[list[int], list[float]],
    a1: int,
    bootstrap: bool = True,
    end_episode: bool = False,
    own: list[int] | None = None,
) -> float:
    """Call :func:`sarsa_step` with the active sets given as (ids, values) lists (owners -1: a shared basis, unless
    ``own`` gives them); ``alpha[0]`` is updated in place."""
    idx0, val0 = np.array(s[0], dtype=np.int64), np.array(s[1], dtype=np.float64)
    idx1, val1 = np.array(s_next[0], dtype=np.int64), np.array(s_next[1], dtype=np.float64)
    own0 = -np.ones(len(idx0), dtype=np.int64) if own is None else np.array(own, dtype=np.int64)
    delta, alpha[0], ok = sarsa_step(
        weights, shrink, traces.ids, traces.actions, traces.values, traces.pos, traces.count, idx0, val0, own0,
        len(idx0), a0, reward, idx1, val1, len(idx1), a1, bootstrap, end_episode, params["gamma"], params["lam"],
        params["threshold"], params["replacing"], params["alpha_bounds"], float(alpha[0]), False, *NO_AUTO, 0.0, 1e4,
        1.0, bool(np.all(shrink == 1.0)),
    )  # fmt: skip
    assert ok
    return delta


# The two-step example: 3 functions, 2 actions, gamma 0.9, lambda 0.5; function 2 has shrink 2.
# step 1: phi(s) = {0: 1.0, 1: 0.5}, a = 0, r = 1,  phi(s') = {1: 0.5, 2: 1.0}, a' = 1
# step 2: phi(s) = {1: 0.5, 2: 1.0}, a = 0, r = -1, phi(s') = {0: 0.8, 2: 0.6}, a' = 0
W0 = [[1.0, 0.0], [0.5, -1.0], [2.0, 0.5]]
SHRINK = [1.0, 1.0, 2.0]
S1, S2, S3 = ([0, 1], [1.0, 0.5]), ([1, 2], [0.5, 1.0]), ([0, 2], [0.8, 0.6])


def run_two_steps(**params: Any) -> tuple[list[float], list[np.ndarray], list[np.ndarray], list[float]]:
    """Deltas, weights and (stored, decayed) traces and alpha after each of the two steps."""
    alpha0 = 1.0 if params.get("alpha_bounds") else 0.1
    weights, shrink = np.array(W0), np.array(SHRINK)
    traces, p, alpha = TraceStore(3, 2), make_params(**params), np.array([alpha0])
    deltas, ws, es, alphas = [], [], [], []
    for s, a0, r, s_next, a1 in ((S1, 0, 1.0, S2, 1), (S2, 0, -1.0, S3, 0)):
        deltas.append(step(weights, shrink, traces, p, alpha, s, a0, r, s_next, a1))
        ws.append(weights.copy())
        es.append(traces.as_dense())
        alphas.append(float(alpha[0]))
    return deltas, ws, es, alphas


@pytest.mark.parametrize("replacing", [False, True])
def test_two_steps_constant_alpha_by_hand(replacing: bool) -> None:
    """alpha = 0.1.
    Step 1: Q(s,0) = 1*1 + 0.5*0.5 = 1.25, Q(s',1) = 0.5*-1 + 1*0.5 = 0, delta = 1 + 0.9*0 - 1.25 = -0.25;
    e = {(0,0): 1, (1,0): 0.5}; w00 = 1 - 0.025 = 0.975, w10 = 0.5 - 0.0125 = 0.4875; e decays to 0.45, 0.225.
    Step 2: Q(s,0) = 0.5*0.4875 + 1*2 = 2.24375, Q(s',0) = 0.8*0.975 + 0.6*2 = 1.98,
    delta = -1 + 0.9*1.98 - 2.24375 = -1.46175, alpha*delta = -0.146175;
    accumulating e = {(0,0): 0.45, (1,0): 0.225 + 0.5 = 0.725, (2,0): 1}, replacing e(1,0) = 0.5;
    w00 = 0.975 - 0.146175*0.45 = 0.90922125, w20 = 2 - 0.146175*1/2 = 1.9269125,
    w10 = 0.4875 - 0.146175*0.725 = 0.381523125 (accumulating) or 0.4875 - 0.146175*0.5 = 0.4144125.
    """
    deltas, ws, es, alphas = run_two_steps(replacing=replacing)
    assert deltas[0] == pytest.approx(-0.25, abs=1e-15)
    np.testing.assert_allclose(ws[0], [[0.975, 0.0], [0.4875, -1.0], [2.0, 0.5]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(es[0], [[0.45, 0.0], [0.225, 0.0], [0.0, 0.0]], rtol=0, atol=1e-15)
    assert deltas[1] == pytest.approx(-1.46175, abs=1e-14)
    w10 = 0.4144125 if replacing else 0.381523125
    np.testing.assert_allclose(ws[1], [[0.90922125, 0.0], [w10, -1.0], [1.9269125, 0.5]], rtol=0, atol=1e-14)
    e10 = 0.45 * (0.5 if replacing else 0.725)
    np.testing.assert_allclose(es[1], [[0.2025, 0.0], [e10, 0.0], [0.45, 0.0]], rtol=0, atol=1e-15)
    assert alphas == [0.1, 0.1]


def test_two_steps_alpha_bounds_by_hand() -> None:
    """alpha0 = 1, accumulating traces.
    Step 1: e = {(0,0): 1, (1,0): 0.5}; c = 0.9 * phi(s',1).e - phi(s,0).e = 0.9*0 - (1*1 + 0.5*0.5) = -1.25,
    so alpha = min(1, 1/1.25) = 0.8; delta = -0.25, alpha*delta = -0.2: w00 = 0.8, w10 = 0.4.
    Step 2: Q(s,0) = 0.5*0.4 + 2 = 2.2, Q(s',0) = 0.8*0.8 + 0.6*2 = 1.84, delta = -1 + 0.9*1.84 - 2.2 = -1.544;
    e = {(0,0): 0.45, (1,0): 0.725, (2,0): 1};
    c = 0.9*(0.8*0.45 + 0.6*1/2) - (0.5*0.725 + 1*1/2) = 0.594 - 0.8625 = -0.2685: 1/0.2685 > 0.8, alpha stays;
    alpha*delta = -1.2352: w00 = 0.8 - 1.2352*0.45 = 0.24416, w10 = 0.4 - 1.2352*0.725 = -0.49552,
    w20 = 2 - 1.2352/2 = 1.3824.
    """
    deltas, ws, es, alphas = run_two_steps(alpha_bounds=True)
    assert alphas[0] == pytest.approx(0.8, abs=1e-15)
    assert deltas[0] == pytest.approx(-0.25, abs=1e-15)
    np.testing.assert_allclose(ws[0], [[0.8, 0.0], [0.4, -1.0], [2.0, 0.5]], rtol=0, atol=1e-15)
    assert deltas[1] == pytest.approx(-1.544, abs=1e-14)
    assert alphas[1] == pytest.approx(0.8, abs=1e-15)
    np.testing.assert_allclose(ws[1], [[0.24416, 0.0], [-0.49552, -1.0], [1.3824, 0.5]], rtol=0, atol=1e-14)
    np.testing.assert_allclose(es[1], [[0.2025, 0.0], [0.32625, 0.0], [0.45, 0.0]], rtol=0, atol=1e-15)


def test_alpha_bounds_matches_formula_on_random_steps() -> None:
    """Fifty random transitions against a dense numpy reading of section 2.3.1 with alpha bounds:
    ``e <- e + phi(s)`` on a,
    ``c = (gamma phi(s', a') - phi(s, a)) . (e / shrink)``, ``alpha <- min(alpha, 1/|c|)`` if ``c < 0``,
    ``w <- w + (alpha / shrink) delta e``, ``e <- gamma lambda e``; alpha is lowered at least once."""
    rng = np.random.default_rng(11)
    n, n_actions = 8, 3
    shrink = np.concatenate(([1.0], np.sqrt(rng.integers(1, 9, n - 1))))
    weights = rng.normal(size=(n, n_actions))
    ref_w, ref_e, ref_alpha = weights.copy(), np.zeros((n, n_actions)), 1.0
    traces, params, alpha = TraceStore(n, n_actions), make_params(alpha_bounds=True), np.array([1.0])
    lowered = 0
    for _ in range(50):
        ids0, ids1 = rng.choice(n, 3, replace=False), rng.choice(n, 3, replace=False)
        phi0, phi1 = rng.random(3), rng.random(3)
        a0, a1, r = int(rng.integers(n_actions)), int(rng.integers(n_actions)), float(rng.normal())
        delta = step(weights, shrink, traces, params, alpha, (ids0, phi0), a0, r, (ids1, phi1), a1)
        ref_delta = r + GAMMA * ref_w[ids1, a1] @ phi1 - ref_w[ids0, a0] @ phi0
        ref_e[ids0, a0] += phi0
        c = GAMMA * phi1 @ (ref_e[ids1, a1] / shrink[ids1]) - phi0 @ (ref_e[ids0, a0] / shrink[ids0])
        if c < 0 and 1 / abs(c) < ref_alpha:
            ref_alpha = 1 / abs(c)
            lowered += 1
        ref_w += (ref_alpha / shrink)[:, None] * ref_delta * ref_e
        ref_e *= GAMMA * LAMBDA
        assert delta == pytest.approx(ref_delta, rel=1e-12, abs=1e-12)
        assert alpha[0] == pytest.approx(ref_alpha, rel=1e-12)
        np.testing.assert_allclose(weights, ref_w, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(traces.as_dense(), ref_e, rtol=1e-12, atol=1e-14)
    assert lowered >= 1
    assert alpha[0] < 1.0


def test_alpha_bounds_ignores_positive_c() -> None:
    """One function, phi(s) = phi(s') = 1 on the same action, gamma = 0.9, lambda = 0 so e = 1 each step:
    ``c = 0.9*1 - 1 = -0.1``, 1/0.1 = 10 > alpha0 = 1: alpha stays 1. With gamma phi(s') = 2 (phi(s') = 2/0.9)
    ``c = 2 - 1 = 1 > 0``: alpha stays 1 as well."""
    for phi_next in (1.0, 2.0 / GAMMA):
        weights, traces, alpha = np.zeros((1, 1)), TraceStore(1, 1), np.array([1.0])
        params = make_params(alpha_bounds=True)
        params["lam"] = 0.0
        delta = step(weights, np.ones(1), traces, params, alpha, ([0], [1.0]), 0, 2.0, ([0], [phi_next]), 0)
        assert delta == 2.0
        assert alpha[0] == 1.0
        assert weights[0, 0] == 2.0


def test_terminal_transition_uses_reward_only_and_clears_traces() -> None:
    """After step 1 of the example (constant alpha 0.1), a terminal step at phi(s) = {2: 1}, a = 1, r = 5:
    delta = 5 - Q(s,1) = 5 - 0.5 = 4.5 whatever s' holds; e = {(0,0): 0.45, (1,0): 0.225, (2,1): 1};
    w00 = 0.975 + 0.45*0.45 = 1.1775, w10 = 0.4875 + 0.45*0.225 = 0.58875, w21 = 0.5 + 0.45*1/2 = 0.725."""
    weights, shrink = np.array(W0), np.array(SHRINK)
    traces, params, alpha = TraceStore(3, 2), make_params(), np.array([0.1])
    step(weights, shrink, traces, params, alpha, S1, 0, 1.0, S2, 1)
    delta = step(
        weights, shrink, traces, params, alpha, ([2], [1.0]), 1, 5.0, ([0, 1], [1.0, 1.0]), 0,
        bootstrap=False, end_episode=True,
    )  # fmt: skip
    assert delta == pytest.approx(4.5, abs=1e-15)
    np.testing.assert_allclose(weights, [[1.1775, 0.0], [0.58875, -1.0], [2.0, 0.725]], rtol=0, atol=1e-15)
    assert traces.count[0] == 0
    np.testing.assert_array_equal(traces.pos, -np.ones((3, 2), dtype=np.int64))
    np.testing.assert_array_equal(traces.as_dense(), np.zeros((3, 2)))


def test_trace_threshold_drops_small_traces() -> None:
    """Threshold 0.3: after step 1 the traces decay to 0.45 (kept) and 0.225 (dropped). In step 2 the dropped
    (1, 0) trace restarts at phi = 0.5, so w10 = 0.4875 - 0.146175*0.5 = 0.4144125 (as replacing would give),
    and the decayed traces 0.2025 and 0.225 drop, leaving only (2, 0) = 0.45."""
    weights, shrink = np.array(W0), np.array(SHRINK)
    traces, params, alpha = TraceStore(3, 2), make_params(threshold=0.3), np.array([0.1])
    step(weights, shrink, traces, params, alpha, S1, 0, 1.0, S2, 1)
    assert traces.count[0] == 1
    assert traces.pos[1, 0] == -1 and traces.pos[0, 0] == 0
    np.testing.assert_allclose(traces.as_dense(), [[0.45, 0.0], [0.0, 0.0], [0.0, 0.0]], rtol=0, atol=1e-15)
    step(weights, shrink, traces, params, alpha, S2, 0, -1.0, S3, 0)
    np.testing.assert_allclose(weights[:, 0], [0.90922125, 0.4144125, 1.9269125], rtol=0, atol=1e-14)
    assert traces.count[0] == 1
    np.testing.assert_allclose(traces.as_dense(), [[0.0, 0.0], [0.0, 0.0], [0.45, 0.0]], rtol=0, atol=1e-15)
    assert traces.pos[2, 0] == 0  # the survivor was moved into the freed slot


def test_trace_store_clear_and_grow() -> None:
    sarsa = SarsaLambda(2, 2)
    weights, params, alpha = sarsa.weights, make_params(), np.array([0.1])
    step(weights, np.ones(2), sarsa.traces, params, alpha, ([0, 1], [1.0, 2.0]), 1, 0.0, ([0], [1.0]), 0)
    sarsa.apply(Growth(), 5, np.ones(5))
    traces = sarsa.traces
    assert traces.capacity == sarsa.capacity == 16  # capacity doubling, at least 16 rows
    np.testing.assert_allclose(traces.as_dense()[:5, 1], [0.45, 0.9, 0.0, 0.0, 0.0], rtol=0, atol=1e-15)
    traces.clear()
    assert traces.count[0] == 0
    np.testing.assert_array_equal(traces.as_dense(), np.zeros((16, 2)))


# ---------------------------------------------------------------- action selection


def choose(q_row: list[float], epsilon: float, u_explore: float, u_pick: float) -> tuple[int, np.ndarray]:
    """select_action with one active function of value 1 whose weights are ``q_row``."""
    weights = np.array([q_row])
    q = np.empty(len(q_row))
    a = select_action(weights, np.array([0]), np.array([1.0]), np.array([-1]), 1, epsilon, u_explore, u_pick, q)
    return a, q


def test_select_action_greedy_and_exploring() -> None:
    a, q = choose([1.0, 3.0, 2.0], 0.1, 0.5, 0.0)
    assert a == 1
    np.testing.assert_array_equal(q, [1.0, 3.0, 2.0])
    # u_explore < epsilon: uniform action floor(u_pick * n)
    assert [choose([1.0, 3.0, 2.0], 0.1, 0.05, u)[0] for u in (0.0, 0.34, 0.7, 0.999999)] == [0, 1, 2, 2]
    # epsilon 0 never explores, epsilon 1 always does
    assert choose([1.0, 3.0, 2.0], 0.0, 0.0, 0.0)[0] == 1
    assert choose([1.0, 3.0, 2.0], 1.0, 0.999, 0.1)[0] == 0


def test_select_action_breaks_ties_with_the_uniform() -> None:
    """Maximisers 1 and 3 of [0, 5, -1, 5]: the floor(2 u)-th one."""
    q_row = [0.0, 5.0, -1.0, 5.0]
    assert [choose(q_row, 0.05, 0.5, u)[0] for u in (0.0, 0.49, 0.5, 0.99)] == [1, 1, 3, 3]
    assert [choose([0.0, 0.0, 0.0], 0.0, 0.5, u)[0] for u in (0.1, 0.4, 0.9)] == [0, 1, 2]


def test_q_of_sparse_state() -> None:
    """Q(s, a) = sum_j w[idx_j, a] phi_j: w = [[1, 2], [3, 4], [5, 6]], phi = {0: 0.5, 2: 2} -> [10.5, 13]."""
    weights = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    q = np.empty(2)
    a = select_action(weights, np.array([0, 2]), np.array([0.5, 2.0]), np.array([-1, -1]), 2, 0.0, 0.5, 0.5, q)
    np.testing.assert_array_equal(q, [10.5, 13.0])
    assert a == 1
    # per-action functions count only for their owner: function 2 belongs to action 0 -> [10.5, 1]
    a = select_action(weights, np.array([0, 2]), np.array([0.5, 2.0]), np.array([-1, 0]), 2, 0.0, 0.5, 0.5, q)
    np.testing.assert_array_equal(q, [10.5, 1.0])
    assert a == 0


def test_per_action_functions_get_traces_only_for_their_owner() -> None:
    """phi(s) = {0: 1 (shared), 1: 0.5 (action 0's), 2: 1 (action 1's)}, action 1 taken, constant alpha 0.1:
    delta = 1 - Q(s, 1) = 1 - (0 + 1*1) = 0; then r = 2: traces (0, 1) and (2, 1) only, (1, 1) never."""
    weights = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 1.0]])
    traces, params, alpha = TraceStore(3, 2), make_params(), np.array([0.1])
    s = ([0, 1, 2], [1.0, 0.5, 1.0])
    delta = step(weights, np.ones(3), traces, params, alpha, s, 1, 2.0, ([], []), 0, bootstrap=False, own=[-1, 0, 1])
    assert delta == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(traces.as_dense(), [[0.0, 0.45], [0.0, 0.0], [0.0, 0.45]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(weights, [[0.0, 0.1], [3.0, 0.0], [0.0, 1.1]], rtol=0, atol=1e-15)


def test_a_diverging_update_writes_nothing() -> None:
    """A non-finite TD error (reward inf) or an update that would overflow a weight returns ok=False and leaves the
    weights as they were."""
    for reward, w0 in ((np.inf, 1.0), (1e300, 1e308)):
        weights, traces = np.full((1, 1), w0), TraceStore(1, 1)
        before = weights.copy()
        _, _, ok = sarsa_step(
            weights, np.ones(1), traces.ids, traces.actions, traces.values, traces.pos, traces.count,
            np.array([0]), np.array([1.0]), np.array([-1]), 1, 0, reward, np.array([0]), np.array([1.0]), 0, 0,
            False, True, 0.9, 0.5, 0.0, False, False, 1e10, False, *NO_AUTO, 0.0, 1e4, 1.0, True,
        )  # fmt: skip
        assert not ok
        np.testing.assert_array_equal(weights, before)


# ---------------------------------------------------------------- truncation in learn


class TwoPointEnv(gym.Env):
    """Resets to x = 0.1, every step moves to x = 0.9 with reward 1; terminates only if ``terminate``."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, terminate: bool = False) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float64)
        self.action_space = spaces.Discrete(2)
        self.terminate = terminate

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.array([0.1]), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        return np.array([0.9]), 1.0, self.terminate, False, {}


class RecordInfos(BaseCallback):
    """Keeps every step's ``infos`` and ``dones``."""

    def __init__(self) -> None:
        super().__init__()
        self.infos: list[dict] = []
        self.dones: list[bool] = []

    def _on_step(self) -> bool:
        self.infos.append(dict(self.locals["infos"][0]))
        self.dones.append(bool(self.locals["dones"][0]))
        return True


def one_step_model(terminate: bool) -> tuple[AdaptiveLinearSarsa, RecordInfos]:
    """Two unit-norm tiles (binary=False: value sqrt 2), w[1, :] = 5 so Q(0.9, a) = 5 sqrt 2; one learning step with
    alpha 0.5."""
    env = TimeLimit(TwoPointEnv(terminate), max_episode_steps=1)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", env, learning_rate=0.5, step_size="constant", gamma=1.0, trace_decay=0.0,
        exploration_rate=0.0, seed=0,
        policy_kwargs=dict(features_extractor_kwargs=dict(family="tiles", n_tiles=2, binary=False)),
    )  # fmt: skip
    model.extractor.weights[1, :] = 5.0
    record = RecordInfos()
    model.learn(1, callback=record)
    return model, record


def test_truncation_bootstraps_from_terminal_observation() -> None:
    """The time limit ends the episode at x = 0.9 and the vec env resets to 0.1 (Q = 0 there). Bootstrapping
    from terminal_observation: delta = 1 + 5 sqrt2, w[0, a] = 0.5 * delta * sqrt2 = 5 + 0.5 sqrt2; from the
    reset observation or not at all it would be 0.5 sqrt2."""
    model, record = one_step_model(terminate=False)
    assert record.dones == [True]
    assert record.infos[0]["TimeLimit.truncated"] is True
    np.testing.assert_array_equal(record.infos[0]["terminal_observation"], [0.9])
    w = model.extractor.weights
    assert np.count_nonzero(w[0]) == 1
    assert w[0].max() == pytest.approx(5.0 + 0.5 * math.sqrt(2.0), rel=1e-14)
    np.testing.assert_array_equal(w[1], [5.0, 5.0])


def test_termination_does_not_bootstrap() -> None:
    """The same step as a true termination: delta = r - Q(s, a) = 1, w[0, a] = 0.5 * 1 * sqrt2."""
    model, record = one_step_model(terminate=True)
    assert record.dones == [True]
    assert record.infos[0]["TimeLimit.truncated"] is False
    w = model.extractor.weights
    assert w[0].max() == pytest.approx(0.5 * math.sqrt(2.0), rel=1e-14)
    assert np.count_nonzero(w[0]) == 1
    np.testing.assert_array_equal(w[1], [5.0, 5.0])


# ---------------------------------------------------------------- algorithm settings


def test_defaults_just_work() -> None:
    """``AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0")``: order-2 B-splines at scale 2, (4 + 2)^2
    functions, 3 actions, lambda 0.9, epsilon from 1 to 0.05 over 5,000 steps, gamma 0.999, alpha0 1, accumulating
    traces."""
    model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0)
    assert model.extractor.n_basis == 36
    assert model.extractor.weights.shape == (36, 3)
    assert (model.trace_decay, model.exploration_rate, model.gamma, model.alpha) == (0.9, 1.0, 0.999, 1.0)
    assert model.exploration_schedule == EpsilonSchedule(1.0, 0.05, 5_000)
    assert (model.traces, model.step_size) == ("accumulating", "alpha_bounds")
    alias = AdaptiveLinearSarsa("LinearPolicy", "MountainCar-v0", seed=0)
    assert type(alias.policy) is type(model.policy)


def test_constant_step_size_follows_a_schedule() -> None:
    """alpha(progress) = 0.1 * progress_remaining: step t of 10 uses 0.1 * (1 - (t - 1) / 10); the first step's
    update (terminal, delta = r - 0 = 1, e = sqrt 2 on a unit-norm tile) moves one weight by 0.1 * sqrt 2, and the last
    uses 0.01."""
    env = TimeLimit(TwoPointEnv(terminate=True), max_episode_steps=5)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", env, learning_rate=lambda progress: 0.1 * progress, step_size="constant", seed=0,
        policy_kwargs=dict(features_extractor_kwargs=dict(family="tiles", n_tiles=2, binary=False)),
    )  # fmt: skip
    model.learn(1)
    assert model.extractor.weights[0].sum() == pytest.approx(0.1 * math.sqrt(2.0), rel=1e-14)
    assert model.alpha == pytest.approx(0.1, rel=1e-14)
    model.learn(10)
    assert model.alpha == pytest.approx(0.01, rel=1e-12)


def test_torch_paths_agree_with_the_numpy_ones() -> None:
    """The extractor's ``forward`` gives ``phi(s)`` with ``phi(s) @ w = Q(s, .)``; the policy's torch ``forward``
    picks the greedy actions ``predict`` picks."""
    model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=0)
    model.learn(1000)
    obs = np.random.default_rng(4).uniform([-1.2, -0.07], [0.6, 0.07], (50, 2)).astype(np.float32)
    phi = model.extractor(th.as_tensor(obs)).numpy()
    assert phi.shape == (50, 36)
    np.testing.assert_allclose(phi @ model.extractor.weights, model.policy.q_values(obs), rtol=1e-5, atol=1e-5)
    greedy = model.policy(th.as_tensor(obs), deterministic=True).numpy()
    np.testing.assert_array_equal(greedy, model.predict(obs, deterministic=True)[0])
