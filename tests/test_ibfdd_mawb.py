"""IBFDD (chapter 6) and MAWB (chapter 7): candidate seeding, the single most relevant addition, partners."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import detection_bound

from sb3_mawb.adaptation import RuleBasis, make_adaptive_basis, read_measure
from sb3_mawb.adaptation.auto import DEFAULT_CONFIDENCE, consider, evidence_rank, screen_floor, watch
from sb3_mawb.adaptation.ibfdd import FOUND_CHUNK, candidate_measures
from sb3_mawb.wavelets import get_family


def active(basis: RuleBasis, s: np.ndarray) -> tuple:
    """``(query, idx, val, own, n)`` of the functions active at ``s``."""
    query = basis.new_query()
    idx, val = np.empty(basis.max_active, dtype=np.int64), np.empty(basis.max_active)
    own = np.empty(basis.max_active, dtype=np.int64)
    return query, idx, val, own, basis.active_owned(s, query, idx, val, own)


def test_seeding_counts_cross_dimension_pairs() -> None:
    basis = make_adaptive_basis(3, "ibfdd", per_action=False, order=2, scale=1)
    assert basis.n_basis == 12 and basis.n_candidates == 3 * 16
    per_action = make_adaptive_basis(3, "ibfdd", n_actions=2, per_action=True, order=2, scale=1)  # one set each
    assert per_action.n_basis == 24 and per_action.n_candidates == 2 * 3 * 16
    big = make_adaptive_basis(100, "mawb", per_action=False, order=2, scale=0)  # the 100-D start: 3 atoms per dim
    assert big.n_basis == 300 and big.n_candidates == (300 * 297) // 2


def test_ibfdd_adds_the_single_most_relevant_candidate_with_weight_zero() -> None:
    """Haar at scale 1 in 2-D: delta = 1 only on the quarter [1/2, 1)^2, so the candidate (x0 tile 1) x (x1 tile 1)
    has the largest relevance; plain relevance ``||Omega|| mean(delta phi) = 1/4 * 2`` = 0.5 there."""
    basis = RuleBasis(2, get_family("bspline", 0), 1, None, 0.45, relevance="plain")
    rng = np.random.default_rng(0)
    growth = None
    for s in rng.random((400, 2)):
        delta = 1.0 if (s[0] >= 0.5 and s[1] >= 0.5) else 0.0
        growth = basis.adapt(s, *active(basis, s), 0, delta)
        if growth:
            break
    assert growth is not None and basis.n_conjunctions == 1 and basis.n_basis == 5
    conj = basis.store.n - 1
    assert growth.added == [conj] and growth.transfers == [] and growth.removed == []  # weight 0: no transfer
    keys = [basis.atoms.key_of(a) for a in basis.store.atoms_of(conj)]
    assert keys == [(0, 0, 1, 1), (1, 0, 1, 1)]
    # its relevance as a candidate: phi = 2 (the normal Haar tile at scale 1 in 2-D) times delta 1 times
    # ||Omega|| = 1/4 on every sample it saw, so the plain mean is 0.5 >= 0.45 at its first sample
    cand = basis.ibfdd.candidates
    row = next(c for c in range(cand.n) if not cand.alive[c] and cand.atoms_of(c) == basis.store.atoms_of(conj))
    t, total, decayed = basis.ibfdd.stats[row]
    assert t == 1 and read_measure(t, total, decayed, cand.omega[row], 0, 0.99) == pytest.approx(0.5)
    assert basis.n_candidates == 3  # 4 pairs, one added; no disjoint partner is left in 2-D


def test_mawb_partners_are_initial_atoms_only_and_ibfdd_also_pairs_conjunctions() -> None:
    for kind, partners_only in (("mawb", True), ("ibfdd", False)):
        basis = make_adaptive_basis(4, kind, per_action=False, order=0, scale=0, conjunction_tolerance=1e9)
        ib = basis.ibfdd
        assert ib.initial_partners_only is partners_only
        # add the (0, 1) and (2, 3) pairs by hand
        for dims in ((0, 1), (2, 3)):
            c = next(int(c) for c in ib.candidates.live_ids()
                     if [int(basis.atoms.dim[a]) for a in ib.candidates.atoms_of(int(c))] == list(dims))  # fmt: skip
            ib.add(c)
        four = basis.store.canonical(tuple(basis.initial_atoms))
        # only IBFDD forms conjunction x conjunction: (0,1) x (2,3)
        assert (ib.candidates.find(-1, four) >= 0) is (not partners_only)


@pytest.mark.parametrize("per_action", [True, False])
def test_mawb_grows_to_its_cap_on_mountain_car(per_action: bool) -> None:
    from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

    kw = dict(
        basis="mawb", order=2, scale=1, split_tolerance=0.5, conjunction_tolerance=0.05, max_basis_size=60,
        per_action=per_action,
    )  # fmt: skip
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=dict(features_extractor_kwargs=kw)
    )
    with pytest.warns(RuntimeWarning, match="max_basis_size=60"):
        model.learn(5000)
    basis = model.policy.features_extractor.basis
    assert basis.n_splits > 0 and basis.n_conjunctions > 0
    assert 55 <= basis.n_basis <= 60
    live = basis.function_ids()
    weights = model.policy.features_extractor.weights
    assert not np.any(weights[np.setdiff1d(np.arange(basis.store.n), live)])  # removed parents hold no weight
    owner = basis.store.owner[live]
    for a in range(3):  # a function of one action holds weight 0 for the others
        assert not np.any(weights[live[(owner >= 0) & (owner != a)], a])
    assert np.count_nonzero(weights[live]) > 0.5 * len(live)  # the weights did learn


def test_rules_stop_measuring_once_nothing_they_grow_fits_under_the_cap() -> None:
    """At the cap (warned once) neither AWR (a split adds mask - 1 functions) nor IBFDD (one) can grow again, so they
    skip their measures: the statistics stand still while the weights keep learning."""
    from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

    kw = dict(basis="mawb", split_tolerance=0.5, conjunction_tolerance=0.1, max_basis_size=20)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=dict(features_extractor_kwargs=kw)
    )
    with pytest.warns(RuntimeWarning, match="max_basis_size=20"):
        model.learn(3000)
    basis = model.basis
    assert basis.n_basis == 20 and basis.spent(1) and basis.spent(basis.awr.mask_len - 1)
    awr, ibfdd, weights = basis.awr.stats.copy(), basis.ibfdd.stats.copy(), model.extractor.weights.copy()
    model.learn(1000, reset_num_timesteps=False)
    np.testing.assert_array_equal(basis.awr.stats, awr)
    np.testing.assert_array_equal(basis.ibfdd.stats, ibfdd)
    assert basis.n_basis == 20 and not np.array_equal(model.extractor.weights, weights)
    fresh = make_adaptive_basis(2, "mawb", 3, False, split_tolerance=0.5, conjunction_tolerance=0.1)
    assert not fresh.spent(1)  # no cap was refused yet (and none is set)


def _listed(ib, query) -> int:
    """The candidates in the lists of the atoms active in ``query``, counted by walking them in Python."""
    from sb3_mawb.bases.tiles import NEXT

    head, ints = ib.candidates.head, ib.candidates.ints
    total = 0
    for a in query.active[: query.n]:
        if a < head.shape[0]:
            c = head[a]
            while c >= 0:
                total, c = total + 1, ints[c, NEXT]
    return total


def test_auto_conjunctions_measure_the_candidate_lists_in_rotation() -> None:
    """40-D at scale 0 (120 atoms, 7,020 candidates, most active at a state): the first cycle is one step that walks
    every active atom's list; the next cycle's stride brings the candidates walked a step to at most
    WALK_PER_ACTIVE_FUNCTION per active function, and at its phase ``p`` only the lists of the atoms ``a`` with
    ``(a + p) % stride == 0`` are walked, so after the cycle every active candidate holds exactly 2 samples. The
    thesis' tolerance measures every list every step. The rotation is saved."""
    from sb3_mawb.adaptation.auto import COL_T, WALK_PER_ACTIVE_FUNCTION

    basis = make_adaptive_basis(40, "ibfdd", per_action=False, order=2, scale=0)
    ib = basis.ibfdd
    assert ib.auto and basis.n_candidates == 120 * 117 // 2
    s = np.full(40, 0.3)
    query, idx, val, own, n = active(basis, s)
    listed = _listed(ib, query)
    basis.adapt(s, query, idx, val, own, n, 0, 1.0)
    assert (ib.phase, ib.cycle, ib.walked, ib.walk) == (0, 1, 0, listed)
    on = np.flatnonzero(ib.evidence[: ib.candidates.n, COL_T] > 0)
    assert len(on) > 0.9 * listed  # every active candidate got its first sample
    stride = -(-listed // (WALK_PER_ACTIVE_FUNCTION * n))
    assert stride > 3
    for p in range(stride):
        query, idx, val, own, n = active(basis, s)
        basis.adapt(s, query, idx, val, own, n, 0, 1.0)
        assert ib.cycle == stride
        t = ib.evidence[on, COL_T]
        assert t.min() == 1.0 if p < stride - 1 else t.min() == 2.0
        assert t.max() == 2.0 and 0 < np.count_nonzero(t == 2.0) <= (p + 1) * len(on) / stride * 1.5
        if p == 1:
            state = basis.get_state()
            again = make_adaptive_basis(40, "ibfdd", per_action=False, order=2, scale=0)
            again.set_state(state)
            assert (again.ibfdd.phase, again.ibfdd.cycle, again.ibfdd.walked, again.ibfdd.walk) == (
                2, stride, ib.walked, listed
            )  # fmt: skip
    np.testing.assert_array_equal(ib.evidence[on, COL_T], 2.0)
    assert (ib.phase, ib.walk) == (0, listed)  # the cycle walked each list once
    # the thesis' numeric tolerance: every active candidate every step
    thesis = make_adaptive_basis(40, "ibfdd", per_action=False, order=2, scale=0, conjunction_tolerance=1e9)
    for _ in range(3):
        query, idx, val, own, n = active(thesis, s)
        thesis.adapt(s, query, idx, val, own, n, 0, 1.0)
        assert thesis.ibfdd.cycle == 1
    assert np.all(thesis.ibfdd.stats[on, 0] == 3.0)


def _opposite_actions_run(seed: int, effect: float, steps: int) -> tuple[int, int]:
    """Auto IBFDD on 2 dimensions of binary tiles (2 per dimension: 4 candidates, the quadrants), one basis shared
    by 2 actions; the state is uniform, the action alternates, and the TD error is standard normal noise plus
    ``+effect`` (action 0) or ``-effect`` (action 1) in the quadrant [1/2, 1)^2. Returns the step of the first
    conjunction and the samples its candidate's row held then (``(-1, 0)``: none in ``steps``)."""
    from sb3_mawb.adaptation.auto import COL_T

    basis = make_adaptive_basis(2, "ibfdd", n_actions=2, per_action=False, family="tiles", n_tiles=2)
    ib = basis.ibfdd
    rng = np.random.default_rng(seed)
    for step in range(steps):
        s, action = rng.random(2), step % 2
        sign = 1.0 if action == 0 else -1.0
        delta = rng.standard_normal() + (sign * effect if s.min() >= 0.5 else 0.0)
        rows = ib.evidence[: ib.candidates.n * 2, COL_T].copy()
        if basis.adapt(s, *active(basis, s), action, delta):
            return step, int(rows.max()) + 1
    return -1, 0


def test_shared_basis_keeps_the_evidence_of_each_action_apart() -> None:
    """With one basis shared by the actions, the tuning-free test keeps one evidence row per candidate and action
    (the weights it would feed are per action): a step adds its sample to the row of the action taken only."""
    from sb3_mawb.adaptation.auto import COL_Q, COL_S, COL_T

    basis = make_adaptive_basis(2, "ibfdd", n_actions=3, per_action=False, family="tiles", n_tiles=2)
    ib = basis.ibfdd
    assert ib.rows_per_candidate == 3 and ib.evidence.shape[0] >= 3 * basis.n_candidates
    s = np.array([0.7, 0.2])
    basis.adapt(s, *active(basis, s), 2, 0.5)
    on = np.flatnonzero(ib.evidence[: 3 * ib.candidates.n, COL_T])
    assert len(on) == 1 and on[0] % 3 == 2  # the one candidate active at s, row of action 2
    x = (0.5 - basis.error_mean) * ib.candidates.floats[on[0] // 3, 1]  # centred error x the normal value
    assert ib.evidence[on[0], COL_S] == pytest.approx(x, rel=1e-12) and ib.evidence[on[0], COL_Q] == x * x
    again = make_adaptive_basis(2, "ibfdd", n_actions=3, per_action=False, family="tiles", n_tiles=2)
    again.set_state(basis.get_state())
    np.testing.assert_array_equal(again.ibfdd.evidence[: 3 * ib.candidates.n], ib.evidence[: 3 * ib.candidates.n])
    thesis = make_adaptive_basis(2, "ibfdd", n_actions=3, per_action=False, family="tiles", n_tiles=2,
                                 conjunction_tolerance=0.1)  # fmt: skip
    assert thesis.ibfdd.rows_per_candidate == 1  # the thesis' tolerance reads the relevance of chapter 4 as before
    per_action = make_adaptive_basis(2, "ibfdd", n_actions=3, per_action=True, family="tiles", n_tiles=2)
    assert per_action.ibfdd.rows_per_candidate == 1  # each action's basis has candidates of its own


@pytest.mark.parametrize("seed", range(3))
def test_relevance_of_opposite_sign_per_action_is_accepted_within_the_bound(seed: int) -> None:
    """The quadrant's TD error is +0.5 under one action and -0.5 under the other: summed over the actions its
    evidence is noise (never accepted in 4,000 steps before the evidence was kept per action); per action the
    candidate's row is accepted within ``detection_bound(0.5, 10^-3 / (4 candidates x 2 actions))`` samples,
    taking the TD error's centring (an EWMA of the mixed errors, mean 0) as part of the noise."""
    bound = detection_bound(0.5, confidence=1e-3 / 8)
    step, samples = _opposite_actions_run(seed, 0.5, 4_000)
    assert 0 <= step and samples <= bound


def test_noise_under_both_actions_is_not_accepted() -> None:
    assert [_opposite_actions_run(seed, 0.0, 20_000)[0] for seed in range(2)] == [-1, -1]


def test_tuning_free_mawb_starts_from_the_tensor_product_where_it_fits() -> None:
    """At scale 1 (4 order-2 B-splines per dimension, 3 active at a state) the tensor product fits where it has at
    most 100,000 functions and a state activates at most 1,000: CartPole's 4^4 = 256 (3^4 = 81 active), MountainCar's
    4^2 and Acrobot's 4^6 = 4,096 (729 active; its default scale, :func:`tensor_start_scale`) start there and grow by
    splits only, up to the same 100,000; Acrobot
    per action (3 x 729 = 2,187 active) and the 10-lane car at scale 0 (3^10 = 59,049, every function active) start
    from the atoms with candidates under the conjunction rule's 96 D budget; ``initial_basis`` given or the thesis'
    tolerances keep the atoms."""
    from sb3_mawb.adaptation.factory import MAX_TENSOR_START_ACTIVE, active_per_dimension, tensor_start_fits

    cartpole = make_adaptive_basis(4, "mawb", n_actions=2, scale=1)
    assert (cartpole.n_basis, cartpole.n_candidates, cartpole.ibfdd, cartpole.max_basis_size) == (256, 0, None, 100_000)
    assert make_adaptive_basis(2, "mawb", n_actions=3, scale=1).n_basis == 16  # MountainCar: 4^2
    acrobot = make_adaptive_basis(6, "mawb", n_actions=3)
    assert (acrobot.n_basis, acrobot.n_candidates, acrobot.max_basis_size) == (4096, 0, 100_000)
    per_action = make_adaptive_basis(6, "mawb", n_actions=3, per_action=True)
    assert (per_action.n_basis, per_action.n_candidates, per_action.max_basis_size) == (3 * 24, 3 * 15 * 16, 1728)
    car = make_adaptive_basis(10, "mawb", n_actions=3, scale=0)
    assert (car.n_basis, car.n_candidates, car.max_basis_size) == (30, 45 * 9, 960)
    assert make_adaptive_basis(4, "mawb", n_actions=2, initial_basis="atoms").n_basis == 16
    thesis = make_adaptive_basis(
        4, "mawb", n_actions=2, per_action=True, split_tolerance=0.5, conjunction_tolerance=0.1
    )
    assert (thesis.n_basis, thesis.n_candidates) == (2 * 16, 2 * 6 * 16)
    assert [active_per_dimension(get_family(*f)) for f in (("bspline", 2), ("bspline", 0), ("haar",), ("db2",))] == [
        3, 1, 1, 3,
    ]  # fmt: skip
    assert MAX_TENSOR_START_ACTIVE == 1000
    assert tensor_start_fits(6, 4, 3, 1, 100_000) and not tensor_start_fits(6, 4, 3, 1, 4095)  # 4,096 functions
    assert not tensor_start_fits(6, 4, 3, 2, 100_000)  # 2 x 729 = 1,458 active
    assert not tensor_start_fits(7, 4, 3, 1, 100_000)  # 3^7 = 2,187 active
    assert tensor_start_fits(9, 2, 3, 1, 100_000)  # 2^9 = 512 functions, all active
    assert not tensor_start_fits(9, 4, 1, 1, 100_000) and tensor_start_fits(9, 4, 1, 1, 262_144)  # Haar: 4^9 functions


def test_tuning_free_start_is_one_scale_finer_where_it_has_at_most_16_functions_per_active_one() -> None:
    """Order-2 B-splines have ``2^j + 2`` atoms per dimension at scale j, 3 of them active at a state, so the
    scale-2 tensor product has ``(6 / 3)^D = 2^D`` functions per active one: 4 on 2 dimensions (36 functions), 16
    on 4 (1,296, the fixed basis of the defaults benchmark): tuning-free AWR and MAWB start there; 64 on 6, so
    Acrobot-v1 keeps scale 1 (4^6 = 4,096); on 10 the scale-1 tensor product (4^10 > 100,000) does not fit and MAWB
    keeps the scale-1 atoms (10 x 4). Haar has ``2^j`` translates per dimension, one active at a state: ``4^D``
    per active one at scale 2, so 1-D (4) and 2-D (16) go to scale 2 and 3-D (64) stays. One basis per action
    counts its copies in the functions and in the active ones alike (3 x 1,296 against 3 x 81 on 4-D). A scale,
    tiles or a start given, ``max_scale=1``, a smaller ``max_initial_functions``, or the thesis' tolerances keep
    the default scale."""
    from sb3_mawb.adaptation.factory import MAX_START_FUNCTIONS_PER_ACTIVE, tensor_start_scale

    assert MAX_START_FUNCTIONS_PER_ACTIVE == 16
    bspline, haar = get_family("bspline", 2), get_family("haar")
    scales = [tensor_start_scale(d, bspline, 1, 1, 1, 7, 100_000) for d in (1, 2, 3, 4, 5, 6, 10)]
    assert scales == [2, 2, 2, 2, 1, 1, 1]
    assert [tensor_start_scale(d, haar, 1, 1, 1, 7, 100_000) for d in (1, 2, 3)] == [2, 2, 1]
    assert tensor_start_scale(4, bspline, 1, 1, 1, 1, 100_000) == 1  # max_scale
    assert tensor_start_scale(4, bspline, 1, 1, 1, 7, 1_295) == 1  # 6^4 = 1,296 functions do not fit
    assert tensor_start_scale(4, bspline, 1, 1, 3, 7, 100_000) == 2  # 3 x 1,296 functions, 3 x 81 active
    room = make_adaptive_basis(2, "mawb", n_actions=4)
    assert (room.scale, room.n_basis, room.n_candidates, room.ibfdd, room.max_basis_size) == (2, 36, 0, None, 100_000)
    for basis in ("mawb", "awr"):
        assert make_adaptive_basis(4, basis, n_actions=2).n_basis == 1296
        acrobot = make_adaptive_basis(6, basis, n_actions=3)
        assert (acrobot.scale, acrobot.n_basis) == (1, 4096)
        for given in (dict(scale=1), dict(max_scale=1), dict(max_initial_functions=1_000), dict(split_tolerance=0.5)):
            assert make_adaptive_basis(4, basis, n_actions=2, **given).scale == 1, given
    car = make_adaptive_basis(10, "mawb", n_actions=3)
    assert (car.scale, car.n_basis, car.n_candidates) == (1, 40, 45 * 16)
    assert make_adaptive_basis(4, "mawb", n_actions=2, initial_basis="atoms").scale == 1
    tiles = make_adaptive_basis(2, "mawb", n_actions=4, family="tiles", n_tiles=4)
    assert (tiles.scale, tiles.n_basis) == (0, 16)


def test_tuning_free_split_budget_is_the_start_bound() -> None:
    """A tuning-free basis that only splits (AWR, MAWB from the tensor product) may grow to ``max_initial_functions``
    (100,000 by default, or the value given); one with conjunctions keeps 96 D functions per basis; a number given
    or the thesis' tolerances are as before."""
    assert make_adaptive_basis(6, "awr", n_actions=3).max_basis_size == 100_000
    assert make_adaptive_basis(2, "mawb", n_actions=3, max_initial_functions=500).max_basis_size == 500
    assert make_adaptive_basis(2, "awr", n_actions=3, max_basis_size=300).max_basis_size == 300
    assert make_adaptive_basis(6, "ibfdd", n_actions=3).max_basis_size == 96 * 6
    assert make_adaptive_basis(6, "mawb", n_actions=3, initial_basis="atoms").max_basis_size == 96 * 6
    assert make_adaptive_basis(6, "awr", n_actions=3, split_tolerance=0.5).max_basis_size is None


def test_tuning_free_ibfdd_starts_at_the_finest_scale_whose_pair_product_fits_the_budget() -> None:
    """Order-2 B-splines have ``2^j + 2`` atoms per dimension at scale j (4, 6, 10, 18, 34 for j = 1..5). With the
    budget of 96 functions per dimension, a pair's product ``n^2`` fits at scale 3 in 2-D (100 <= 192 < 324) and 3-D
    (100 <= 288), at scale 4 in 4-D (324 <= 384 < 1,156) and 6-D (324 <= 576); on 2 dimensions the whole tensor
    product (100) fits, so IBFDD starts from it with nothing to conjoin; on 40 dimensions scale 4 would hold
    780 x 324 = 252,720 candidates, above the 250,000 allowed, so it stays at scale 3 (78,000). A scale, tiles or a
    start given, or the thesis' tolerance, keep the atoms at the scale asked for."""
    from sb3_mawb.adaptation.factory import ibfdd_start_scale

    room = make_adaptive_basis(2, "ibfdd", n_actions=4)
    assert (room.scale, room.n_basis, room.n_candidates, room.ibfdd, room.max_basis_size) == (3, 100, 0, None, 192)
    pendulum = make_adaptive_basis(3, "ibfdd", n_actions=3)
    assert (pendulum.scale, pendulum.n_basis, pendulum.n_candidates) == (3, 3 * 10, 3 * 10**2)
    cartpole = make_adaptive_basis(4, "ibfdd", n_actions=2)
    assert (cartpole.scale, cartpole.n_basis, cartpole.n_candidates) == (4, 4 * 18, 6 * 18**2)
    acrobot = make_adaptive_basis(6, "ibfdd", n_actions=3)
    assert (acrobot.scale, acrobot.n_basis, acrobot.n_candidates) == (4, 6 * 18, 15 * 18**2)
    assert make_adaptive_basis(40, "ibfdd", n_actions=3).scale == 3
    per_action = make_adaptive_basis(2, "ibfdd", n_actions=4, per_action=True)  # 4 x 100 <= 4 x 192
    assert (per_action.scale, per_action.n_basis) == (3, 400)
    small = make_adaptive_basis(2, "ibfdd", n_actions=4, max_basis_size=40)  # 6^2 <= 40 < 10^2: scale 2
    assert (small.scale, small.n_basis, small.n_candidates) == (2, 36, 0)
    for given in (dict(scale=1), dict(initial_basis="atoms"), dict(conjunction_tolerance=0.1)):
        basis = make_adaptive_basis(2, "ibfdd", n_actions=4, **given)
        assert (basis.scale, basis.n_basis, basis.n_candidates) == (1, 8, 16)
    tiles = make_adaptive_basis(2, "ibfdd", n_actions=4, family="tiles", n_tiles=4)
    assert (tiles.scale, tiles.n_basis, tiles.n_candidates) == (0, 8, 16)
    assert make_adaptive_basis(2, "ibfdd", n_actions=4, max_basis_size=None).scale == 1  # no budget: no rule
    bspline = get_family("bspline", 2)
    assert ibfdd_start_scale(2, bspline, 1, 1, 1, 100, 7, 10**6, 10**6) == 3  # 10^2 = 100 fits exactly
    assert ibfdd_start_scale(2, bspline, 1, 1, 1, 99, 7, 10**6, 10**6) == 2
    assert ibfdd_start_scale(2, bspline, 1, 1, 1, 10**6, 2, 10**6, 10**6) == 2  # max_scale caps it
    assert ibfdd_start_scale(2, bspline, 1, 1, 1, 15, 7, 10**6, 10**6) == 1  # 6^2 > 15: the default stays


@pytest.mark.slow
def test_tuning_free_ibfdd_reaches_the_goal_of_the_discontinuous_room() -> None:
    """The Room's gap (0.8 of 10) is narrower than a scale-1 cell (2.5): from the scale-1 atoms every episode of
    the first 5,000 steps ends at the 1,000-step cap; from the budget's scale-3 start the last 10 episodes by then
    average about -64 (seed 0)."""
    import gymnasium as gym

    import sb3_mawb.envs  # noqa: F401  (registers the Room)
    from sb3_mawb import AdaptiveLinearSarsa

    returns = {}
    for name, fe in (("default", dict(basis="ibfdd")), ("scale 1", dict(basis="ibfdd", scale=1))):
        env = gym.wrappers.RecordEpisodeStatistics(gym.make("DiscontinuousRoom-v0"))
        model = AdaptiveLinearSarsa("WaveletPolicy", env, seed=0, policy_kwargs=dict(features_extractor_kwargs=fe))
        model.learn(5_000)
        returns[name] = np.mean(list(env.return_queue)[-10:])
    assert returns["scale 1"] == -1000.0
    assert returns["default"] > -200.0


def test_tuning_free_mawb_on_a_small_state_space_is_awr() -> None:
    """Where the tensor product fits, default MAWB and default AWR are the same learner: equal weights after 3,000
    CartPole-v1 steps."""
    import gymnasium as gym

    from sb3_mawb import AdaptiveLinearSarsa

    bounds = ([-2.4, -3.0, -0.21, -3.5], [2.4, 3.0, 0.21, 3.5])
    weights = []
    for basis in ("mawb", "awr"):
        fe = dict(basis=basis, observation_bounds=bounds)
        model = AdaptiveLinearSarsa("WaveletPolicy", gym.make("CartPole-v1"), seed=3,
                                    policy_kwargs=dict(features_extractor_kwargs=fe))  # fmt: skip
        model.learn(3_000)
        assert model.basis.n_splits > 0
        weights.append(model.extractor.weights.copy())
    np.testing.assert_array_equal(weights[0], weights[1])


def test_evidence_measured_in_chunks_equals_each_candidate_as_found() -> None:
    """With the tuning-free tolerance the walk adds its active candidates' evidence ``FOUND_CHUNK`` at a time; that
    gives the evidence, the watched candidates and their ranks of adding each candidate as the anchor lists give it
    (``TileSet.collect``'s order), exactly. 40-D order-2 start, per-action evidence (3 actions): 6,500-7,000 of the
    7,020 candidates active at each state, so 12-13 full chunks and a partial one; 60 states near one point, three
    in four of them with action 1 and the rest with action 2, so that candidates pass ``MIN_SAMPLES`` and the watch
    fills."""
    basis = make_adaptive_basis(40, "mawb", n_actions=3, per_action=False, order=2, scale=0)
    rule = basis.ibfdd
    assert rule.auto and rule.rows_per_candidate == 3
    arrays, constants = rule.packed()
    evidence, watched, ranks = arrays[10], arrays[11], arrays[12]
    mine_evidence, mine_watched, mine_ranks = evidence.copy(), watched.copy(), ranks.copy()
    cand = np.empty(rule.n_candidates, dtype=np.int64)
    vals, owns = np.empty(rule.n_candidates), np.empty(rule.n_candidates, dtype=np.int64)
    rng = np.random.default_rng(0)
    centre = rng.random(40)
    confidence = DEFAULT_CONFIDENCE / (rule.n_candidates * 3)
    floor = screen_floor(confidence)
    sizes = []
    for t in range(60):
        s = np.clip(centre + 0.02 * rng.standard_normal(40), 0.0, 1.0)
        query = basis.new_query()
        basis.atoms.query(s, query)
        action, centred = (2 if t % 4 == 3 else 1), float(rng.standard_normal())
        best, score, _ = candidate_measures(query.arrays, action, 0.0, centred, confidence, 1, 0, arrays, constants)
        n = rule.candidates.collect(query, cand, vals, owns)
        sizes.append(n)
        mine_best, mine_score = -1, 0.0
        for c, v in zip(cand[:n].tolist(), vals[:n].tolist(), strict=True):
            e = c * 3 + action
            x = centred * (v * rule.candidates.mscale[c])
            mine_best, mine_score = consider(mine_evidence, e, x, floor, confidence, mine_best, mine_score)
            rank = evidence_rank(mine_evidence, e)
            if rank > mine_ranks[-1]:
                watch(mine_watched, mine_ranks, e, rank)
        assert (best, score) == ((mine_best // 3 if mine_best >= 0 else -1), mine_score)
    assert min(sizes) > 3 * FOUND_CHUNK
    assert np.array_equal(evidence, mine_evidence) and np.array_equal(watched, mine_watched)
    assert np.array_equal(ranks, mine_ranks) and watched.min() >= 0  # the watch filled
