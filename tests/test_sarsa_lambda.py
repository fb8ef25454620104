"""The Sarsa(lambda) object: its one-call step equals a dense Sarsa(lambda) through growth, and its packed state
survives save and load exactly."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.adaptation import RuleBasis
from sb3_mawb.bases.active import ActiveSet
from sb3_mawb.bases.base import Growth
from sb3_mawb.bases.growable import packed, repacked, unpacked
from sb3_mawb.sarsa.kernels import ACTION, BOOTSTRAP, END
from sb3_mawb.sarsa.sarsa_lambda import SarsaLambda
from sb3_mawb.wavelets import get_family

GAMMA, LAMBDA, ALPHA0, N_ACTIONS = 0.95, 0.8, 0.7, 3


def dense_features(basis: RuleBasis, s: np.ndarray) -> np.ndarray:
    """``phi(s)`` per action, ``(capacity, n_actions)``: a function counts only for its owner (or every action)."""
    out = np.zeros((basis.capacity, N_ACTIONS))
    active = ActiveSet(basis)
    active.s[:] = s
    for j in range(active.fill()):
        i, own = active.idx[j], active.own[j]
        if own < 0:
            out[i, :] = active.val[j]
        else:
            out[i, own] = active.val[j]
    return out


def grow(basis: RuleBasis, rng: np.random.Generator) -> Growth:
    """Add a conjunction per owner, then split random live functions (down to scale 6) until the basis outgrows
    its first capacity."""
    assert basis.ibfdd is not None
    growth = Growth()
    for owner in basis.owners:
        live = basis.ibfdd.candidates.live_ids()
        growth.extend(basis.ibfdd.add(int(live[basis.ibfdd.candidates.owner[live] == owner][0])))
    capacity = basis.capacity
    for _ in range(100_000):
        if basis.capacity > capacity:
            return growth
        tile = int(rng.choice(basis.function_ids()))
        atoms = basis.store.atoms_of(tile)
        slot = int(rng.integers(len(atoms)))
        if basis.atoms.key_of(atoms[slot])[2] < 6:
            growth.extend(basis.split(tile, slot))
    raise AssertionError("the basis did not outgrow its capacity")


@pytest.mark.parametrize("per_action", [False, True])
def test_step_equals_dense_sarsa_lambda_through_growth(per_action: bool) -> None:
    """1,000 random transitions (random states, rewards and episode ends, uniform exploration so that both
    learners take the same actions), with growth past the first capacity after 500 (every arena repacked): the
    weights equal a dense Sarsa(lambda) with alpha bounds (section 2.3.1; Dabney & Barto 2012) written here with
    numpy, to 1e-12."""
    rng = np.random.default_rng(7 + per_action)
    basis = RuleBasis(2, get_family("bspline", 2), 1, 1e9, 1e9, N_ACTIONS, per_action)
    sarsa = SarsaLambda(basis.capacity, N_ACTIONS)
    sarsa.set_inputs(basis.shrink, np.zeros(2), np.ones(2))
    sarsa.configure(GAMMA, LAMBDA, 0.0, False, "alpha_bounds", ALPHA0, 1.0, 0.0, 1e4, 0.01)
    cur, nxt = ActiveSet(basis), ActiveSet(basis)
    sarsa.attach([cur, nxt])
    w, e, alpha = np.zeros((basis.capacity, N_ACTIONS)), np.zeros((basis.capacity, N_ACTIONS)), ALPHA0
    uniforms = rng.random(4)
    obs = rng.random(2).astype(np.float32)
    a0, _ = sarsa.first_action(obs, cur, uniforms, 0)
    assert a0 == min(int(uniforms[1] * N_ACTIONS), N_ACTIONS - 1)  # epsilon 1: the uniform picks
    phi = dense_features(basis, obs)
    for t in range(1000):
        if t == 500:
            growth = grow(basis, rng)
            sarsa.apply(growth, basis.capacity, basis.shrink)
            more = np.zeros((basis.capacity - w.shape[0], N_ACTIONS))
            w, e = np.vstack([w, more]), np.vstack([e, more])
            for target, source, coef in growth.transfers:
                w[target] += coef * w[source]
            w[growth.removed], e[growth.removed] = 0.0, 0.0
            cur.fill()
            phi = dense_features(basis, cur.s)
        obs, reward = rng.random(2).astype(np.float32), float(rng.normal())
        end = rng.random() < 0.03
        mode = END if end else BOOTSTRAP
        uniforms = rng.random(4)
        result = sarsa.step(obs, cur, a0, reward, mode, uniforms, 0)
        assert result >= 0
        a1, delta, alpha_step = result // ACTION, sarsa.delta, sarsa.step_alpha
        # the dense Sarsa(lambda): delta, traces on a0, alpha bounds, w += alpha delta e, e *= gamma lambda
        phi1 = np.zeros_like(phi) if end else dense_features(basis, obs)
        if not end:
            assert a1 == min(int(uniforms[1] * N_ACTIONS), N_ACTIONS - 1)
        q_next = 0.0 if end else w[:, a1] @ phi1[:, a1]
        dense_delta = reward + GAMMA * q_next - w[:, a0] @ phi[:, a0]
        e[:, a0] += phi[:, a0]
        c = (0.0 if end else GAMMA * phi1[:, a1] @ e[:, a1]) - phi[:, a0] @ e[:, a0]
        if c < 0.0:
            alpha = min(alpha, -1.0 / c)
        w += alpha * dense_delta * e
        e *= GAMMA * LAMBDA
        assert delta == pytest.approx(dense_delta, abs=1e-12) and alpha_step == pytest.approx(alpha, rel=1e-12)
        if end:
            e[:] = 0.0
            obs = rng.random(2).astype(np.float32)
            a0, _ = sarsa.first_action(obs, cur, uniforms, 2)
            phi = dense_features(basis, obs)
        else:
            cur, nxt, a0, phi = nxt, cur, a1, phi1
    assert basis.capacity == sarsa.capacity == 2 * 1024 and basis.n_conjunctions == len(basis.owners)
    assert np.abs(w).max() > 0.1
    np.testing.assert_allclose(sarsa.weights, w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sarsa.traces.as_dense(), e, rtol=0, atol=1e-12)
    assert sarsa.alpha == pytest.approx(alpha, rel=1e-12)


def test_packed_state_survives_save_and_load_exactly(tmp_path) -> None:
    """Two environments in mid-episode with a grown per-action MAWB basis and per-(function, action) step sizes:
    the loaded model's arenas equal the saved one's part by part, and both continue bit-identically."""
    kwargs = dict(basis="mawb", per_action=True, split_tolerance=0.5, conjunction_tolerance=0.1)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", make_vec_env("MountainCar-v0", n_envs=2, seed=1), seed=1, step_size="auto",
        policy_kwargs=dict(features_extractor_kwargs=kwargs),
    )  # fmt: skip
    model.learn(1500)
    assert model.basis.n_splits + model.basis.n_conjunctions > 0  # it grew
    model.save(tmp_path / "m.zip")
    env = copy.deepcopy(model.get_env())  # the same environments in the same states: both continue the episodes
    loaded = AdaptiveLinearSarsa.load(tmp_path / "m.zip", env=env, force_reset=False)
    mine, theirs = model.extractor.sarsa, loaded.extractor.sarsa
    for name in ("weights", "log_alpha", "h", "eta"):
        np.testing.assert_array_equal(getattr(theirs, name), getattr(mine, name))
    assert len(theirs.trace_sets) == 2 and all(t.count[0] > 0 for t in mine.trace_sets)
    for a, b in zip(mine.trace_sets, theirs.trace_sets, strict=True):
        np.testing.assert_array_equal(b.ids[: a.count[0]], a.ids[: a.count[0]])
        np.testing.assert_array_equal(b.values[: a.count[0]], a.values[: a.count[0]])
        np.testing.assert_array_equal(b.as_dense(), a.as_dense())
    assert loaded.alpha == model.alpha and loaded._next_action == model._next_action
    for m in (model, loaded):
        m.learn(500, reset_num_timesteps=False)
    np.testing.assert_array_equal(theirs.weights, mine.weights)
    np.testing.assert_array_equal(theirs.log_alpha, mine.log_alpha)


def test_repacked_rewrites_the_last_parts_in_place() -> None:
    """The last int and float parts of packed arenas grow into the arenas' room without moving the parts before
    them (views of those stay valid), and a rewrite that does not fit changes nothing."""
    first, last = np.arange(3), np.array([7, 8])
    weights, tail = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([5.0])
    ints, floats = packed([first, last], [weights, tail], room=(2, 3))
    assert ints.shape[0] == 1 + 4 * 4 + 5 + 2 and floats.shape[0] == 5 + 3
    before = unpacked(ints, floats, 2, [1, 1, 2, 1])
    assert repacked(ints, floats, 2, 1, [np.array([9, 10, 11, 12])], 3, [np.array([6.0, 7.0, 8.0])])
    views = unpacked(ints, floats, 2, [1, 1, 2, 1])
    np.testing.assert_array_equal(views[1], [9, 10, 11, 12])
    np.testing.assert_array_equal(views[3], [6.0, 7.0, 8.0])
    assert views[2].shape == (2, 2) and np.shares_memory(views[0], before[0])
    np.testing.assert_array_equal(before[0], first)
    np.testing.assert_array_equal(before[2], weights)  # the first parts where they were
    # a part that is itself a view into the arena's tail is read before anything is written
    assert repacked(ints, floats, 2, 1, [views[1][1:]], 3, [views[3][::-1]])
    np.testing.assert_array_equal(unpacked(ints, floats, 2, [1], 1)[0], [10, 11, 12])
    np.testing.assert_array_equal(unpacked(ints, floats, 2, [1], 3)[0], [8.0, 7.0, 6.0])
    saved = ints.copy(), floats.copy()
    assert not repacked(ints, floats, 2, 1, [np.arange(6)], 3, [np.zeros(1)])  # 6 ints do not fit in 5 entries
    np.testing.assert_array_equal(ints, saved[0])
    np.testing.assert_array_equal(floats, saved[1])
    with pytest.raises(ValueError, match="the last parts of each arena"):
        repacked(ints, floats, 2, 1, [np.arange(2)], 3, [np.zeros(1), np.zeros(1)])  # a part 4 does not exist


def test_growth_places_the_active_sets_again_without_moving_the_weights() -> None:
    """A MAWB run that grows within its capacity: the active sets keep their arrays in the learner's arenas, and
    every growth (and the next ``learn``) rewrote the basis' search and the sets in place (the weights array stays
    the one of the start)."""
    kwargs = dict(basis="mawb", split_tolerance=0.5, conjunction_tolerance=0.1)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=1, policy_kwargs=dict(features_extractor_kwargs=kwargs)
    )
    start, capacity = model.basis.n_basis, model.basis.capacity
    seen: list[np.ndarray] = []

    def record(local: dict, _: dict) -> bool:
        seen.append(model.extractor.sarsa.weights)
        return True

    model.learn(600, callback=record)
    assert model.basis.n_basis > start + 20 and model.basis.capacity == capacity  # it grew, within its capacity
    assert len(seen) == 600 and all(weights is seen[0] for weights in seen)
    model.learn(10, reset_num_timesteps=False)  # another learn attaches new sets where the old ones were
    assert model.extractor.sarsa.weights is seen[0]
    sarsa = model.extractor.sarsa
    for slot in model._envs:
        for active in (slot.cur, slot.nxt):
            assert np.shares_memory(active.ints, sarsa.ints) and np.shares_memory(active.floats, sarsa.floats)
            assert active.query is not None and np.shares_memory(active.query.ints, sarsa.ints)
