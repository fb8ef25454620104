"""The tile store: splits and conjunctions keep Q (per action and shared), no duplicate tiles, the active index equals
brute force, and queries carry no hidden state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_mawb.adaptation import RuleBasis
from sb3_mawb.bases.atoms import AtomQuery
from sb3_mawb.bases.base import Growth
from sb3_mawb.bases.growing import GrowingBasis
from sb3_mawb.sarsa.sarsa_lambda import SarsaLambda
from sb3_mawb.wavelets import get_family


def brute_force(basis: GrowingBasis, s: np.ndarray) -> dict[int, float]:
    """Every live tile evaluated directly from its family: ``prod_d f(r s_d - k)`` (times the normalisers ``c``
    when the basis gives the learner normal functions), the nonzero ones."""
    out = {}
    for t in basis.store.live_ids():
        v = 1.0
        for a in basis.store.atoms_of(int(t)):
            dim, _, scale, k = basis.atoms.key_of(a)
            r = basis.atoms.resolution(0, scale)
            v *= basis.family.atom(s[dim], r, k)[()]
            if not basis.atoms.normalise_values:
                v /= basis.family.normaliser(r)
        if v != 0.0:
            out[int(t)] = v
    return out


def dense_q(basis: GrowingBasis, weights: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Q(s, .) from every live function evaluated directly, each counted only for its owner (or every action)."""
    q = np.zeros(weights.shape[1])
    for t, v in brute_force(basis, s).items():
        owner = int(basis.store.owner[t])
        if owner < 0:
            q += weights[t] * v
        else:
            q[owner] += weights[t, owner] * v
    return q


def q_of(basis: GrowingBasis, lq: SarsaLambda, states: np.ndarray) -> np.ndarray:
    """Q(s, .) for each state through the active index and the linear Q."""
    query = basis.new_query()
    idx = np.empty(basis.max_active, dtype=np.int64)
    val = np.empty(basis.max_active)
    own = np.empty(basis.max_active, dtype=np.int64)
    out = np.empty((len(states), lq.n_actions))
    for row, s in enumerate(states):
        n = basis.active_owned(s, query, idx, val, own)
        lq.q_values(idx, val, own, n, out[row])
    return out


def grown_basis(order: int, n_dims: int = 2, n_actions: int = 3, per_action: bool = True, **kw) -> RuleBasis:
    """An AWR+IBFDD basis with no automatic growth (tolerances unreachable); growth is driven by the tests."""
    return RuleBasis(n_dims, get_family("bspline", order), 1, 1e9, 1e9, n_actions, per_action, **kw)


def random_q(basis: GrowingBasis, rng: np.random.Generator) -> SarsaLambda:
    """A linear Q with random weights on every live function, zero for the actions that do not own it."""
    lq = SarsaLambda(basis.capacity, basis.n_actions)
    for t in basis.function_ids():
        owner = int(basis.store.owner[t])
        if owner < 0:
            lq.weights[t] = rng.normal(size=basis.n_actions)
        else:
            lq.weights[t, owner] = rng.normal()
    return lq


def candidate_of(basis: RuleBasis, owner: int, pick: int = 0) -> int:
    """The ``pick``-th live IBFDD candidate of ``owner``."""
    live = basis.ibfdd.candidates.live_ids()
    return int(live[basis.ibfdd.candidates.owner[live] == owner][pick])


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_split_in_one_action_keeps_its_q_and_leaves_the_others_bit_identical(order: int) -> None:
    rng = np.random.default_rng(order)
    basis = grown_basis(order)
    conj = basis.ibfdd.add(candidate_of(basis, 1)).added[0]
    lq = random_q(basis, rng)
    lq.weights[conj, 1] = rng.normal()  # a nonzero conjunction, to test the split of a multi-dimensional tile
    states = rng.random((1000, 2))
    before = q_of(basis, lq, states)
    first = [t for t in basis.function_ids() if basis.store.owner[t] == 1][0]
    lq.apply(basis.split(int(first), 0), basis.capacity)  # a one-dimensional tile of action 1
    lq.apply(basis.split(conj, 1), basis.capacity)  # the conjunction, in its second dimension
    child = int(basis.function_ids()[-1])
    lq.apply(basis.split(child, 0), basis.capacity)  # a child, in its other dimension
    after = q_of(basis, lq, states)
    assert np.max(np.abs(after[:, 1] - before[:, 1])) <= 1e-9
    assert np.array_equal(after[:, [0, 2]], before[:, [0, 2]])
    assert basis.n_splits == 3
    assert not basis.store.alive[first] and not lq.weights[first].any()
    assert (basis.store.owner[basis.function_ids()[-4:]] == 1).all()


def test_conjunction_in_one_action_changes_no_q_and_is_not_duplicated() -> None:
    rng = np.random.default_rng(3)
    basis = grown_basis(2, n_dims=3, n_actions=2)
    lq = random_q(basis, rng)
    states = rng.random((1000, 3))
    before = q_of(basis, lq, states)
    n_cand = basis.n_candidates
    cand = candidate_of(basis, 0, 5)
    key = basis.ibfdd.candidates.atoms_of(cand)
    growth = basis.ibfdd.add(cand)
    lq.apply(growth, basis.capacity)
    assert np.array_equal(q_of(basis, lq, states), before)
    assert basis.store.find(0, key) == growth.added[0] and basis.store.find(1, key) < 0
    assert basis.ibfdd.candidates.find(0, key) < 0 and basis.ibfdd.candidates.find(1, key) >= 0
    # the new conjunction times every initial atom of the third dimension (4 at scale 1, order 2), for action 0 only
    assert basis.n_candidates == n_cand - 1 + 4
    with pytest.raises(ValueError, match="already exists"):
        basis.store.add(0, key)


@pytest.mark.parametrize(
    ("order", "per_action", "normalise_values"),
    [(1, True, False), (2, False, False), (2, False, True), (3, True, False)],
)
def test_cross_split_keeps_q_and_removes_the_parent(order: int, per_action: bool, normalise_values: bool) -> None:
    rng = np.random.default_rng(order)
    basis = grown_basis(order, n_dims=3, per_action=per_action, normalise_values=normalise_values)
    owner = basis.owners[-1]
    parent = [int(t) for t in basis.function_ids() if basis.store.owner[t] == owner][0]  # an atom of dimension 0
    lq = random_q(basis, rng)
    # the product with one of its partners is already a function: it receives the parent's weight on top of its own
    partner = basis.atoms.atom(2, 0, 2, 0)
    existing = basis.add_tile(owner, basis.store.canonical(basis.store.atoms_of(parent) + (partner,)))
    lq.apply(Growth(added=[existing]), basis.capacity)
    lq.weights[existing] = rng.normal(size=basis.n_actions) * (1.0 if owner < 0 else np.eye(3)[owner])
    states = rng.random((2000, 3))
    before, n_before = q_of(basis, lq, states), basis.n_basis
    growth = basis.cross_split(parent, 2, 2)
    lq.apply(growth, basis.capacity)
    after = q_of(basis, lq, states)
    assert np.max(np.abs(after - before)) <= 1e-12  # the translates at scale 2 sum to one along dimension 2
    for s in states[:50]:
        np.testing.assert_allclose(dense_q(basis, lq.weights, s), after[np.flatnonzero((states == s).all(1))[0]],
                                   atol=1e-12)  # fmt: skip
    products = 2**2 + order  # the translations of scale 2 (table 3.4)
    assert len(growth.added) == products - 1 and growth.removed == [parent]
    assert basis.n_basis == n_before + products - 2 and not basis.store.alive[parent]
    assert not lq.weights[parent].any()
    assert sorted(int(basis.atoms.dim[a]) for a in basis.store.atoms_of(growth.added[0])) == [0, 2]
    tile = basis.function_ids()[-1]
    with pytest.raises(ValueError, match="without an atom on dimension 2"):
        basis.cross_split(int(tile), 2, 1)  # a product already resolves dimension 2: refused, the basis unchanged
    assert basis.n_basis == n_before + products - 2 and np.array_equal(q_of(basis, lq, states), after)


@pytest.mark.parametrize("order", [0, 2])
def test_splitting_neighbours_merges_shared_children(order: int) -> None:
    basis = grown_basis(order, n_dims=1, n_actions=2, per_action=False)
    lq = random_q(basis, np.random.default_rng(1))
    states = np.random.default_rng(1).random((1000, 1))
    before = q_of(basis, lq, states)
    n0 = basis.n_basis
    lq.apply(basis.split(0, 0), basis.capacity)
    lq.apply(basis.split(1, 0), basis.capacity)
    keys = [basis.store.atoms_of(int(t)) for t in basis.function_ids()]
    assert len(keys) == len(set(keys))
    # order n: each split gives n + 2 children (those meeting the cube); neighbours k, k+1 share n children
    fam = basis.family
    kids = set()
    for k in fam.translations(2)[:2]:
        kids |= {2 * int(k) + t for t in range(order + 2) if int(k) * 2 + t in set(fam.translations(4).tolist())}
    assert basis.n_basis == n0 - 2 + len(kids)
    assert np.max(np.abs(q_of(basis, lq, states) - before)) <= 1e-9


@pytest.mark.parametrize("normalise_values", [False, True])
def test_split_child_weights_follow_the_mask(normalise_values: bool) -> None:
    """Order 1 at scale 1: splitting ``k = 0`` gives children ``2k + t`` with ``w h_t``, h = (1/2, 1, 1/2), or
    ``w h_t c_1 / c_2 = w h_t / sqrt(2)`` when the learner sees normal functions."""
    basis = grown_basis(1, n_dims=1, n_actions=1, normalise_values=normalise_values)
    ratio = 1 / math.sqrt(2) if normalise_values else 1.0
    lq = SarsaLambda(basis.capacity, 1)
    tile = [t for t in basis.function_ids() if basis.atoms.key_of(basis.store.atoms_of(int(t))[0])[3] == 0][0]
    lq.weights[tile] = 2.0
    lq.apply(basis.split(int(tile), 0), basis.capacity)
    got = {basis.atoms.key_of(basis.store.atoms_of(int(t))[0])[2:]: lq.weights[t, 0] for t in basis.function_ids()}
    assert got == {(2, 0): 0.5 * 2 * ratio, (2, 1): 1.0 * 2 * ratio, (2, 2): 0.5 * 2 * ratio, (1, -1): 0.0, (1, 1): 0.0}


@settings(max_examples=8, deadline=None, derandomize=True)  # reproducible in CI
@given(seed=st.integers(0, 2**31 - 1), order=st.integers(0, 4), per_action=st.booleans())
def test_linear_q_equals_dense_evaluation_after_hundreds_of_growth_events(seed: int, order: int, per_action: bool):
    rng = np.random.default_rng(seed)
    basis = grown_basis(order, n_dims=3, n_actions=3, per_action=per_action)
    lq = random_q(basis, rng)
    n_split = n_conj = 0
    while (n_split < 100 or n_conj < 100) and n_split < 400:
        if (rng.random() < 0.5 or n_split >= 100) and basis.n_candidates:
            growth = basis.ibfdd.add(int(rng.choice(basis.ibfdd.candidates.live_ids())))
            n_conj += 1
        else:
            tile = int(rng.choice(basis.function_ids()))
            key = basis.store.atoms_of(tile)
            slot = int(rng.integers(len(key)))
            if basis.atoms.scale[key[slot]] >= 4:
                continue
            growth = basis.split(tile, slot)
            n_split += 1
        lq.apply(growth, basis.capacity)
        for t in growth.added:  # learning would move the new weights; give them values too
            owner = int(basis.store.owner[t])
            lq.weights[t, slice(None) if owner < 0 else owner] += rng.normal()
    assert n_split >= 100 and (n_conj >= 100 or basis.n_candidates == 0)
    states = rng.random((30, 3))
    got = q_of(basis, lq, states)
    want = np.array([dense_q(basis, lq.weights, s) for s in states])
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    # the active index equals brute force, with the owners
    query = AtomQuery()
    idx = np.empty(basis.max_active, dtype=np.int64)
    val = np.empty(basis.max_active)
    own = np.empty(basis.max_active, dtype=np.int64)
    for s in states[:10]:
        n = basis.active_owned(s, query, idx, val, own)
        assert dict(zip(idx[:n].tolist(), val[:n].tolist(), strict=True)) == pytest.approx(brute_force(basis, s))
        assert (own[:n] == basis.store.owner[idx[:n]]).all()


def test_queries_of_two_states_in_any_order_give_the_same_active_sets() -> None:
    """With one shared 'last query' stamp, collecting the candidates of s after evaluating s' read s' atoms."""
    rng = np.random.default_rng(5)
    basis = grown_basis(2, n_dims=2, n_actions=2)
    for _ in range(5):
        basis.split(int(rng.choice(basis.function_ids())), 0)
    s, s_next = np.array([0.1, 0.2]), np.array([0.9, 0.7])

    def active(q: AtomQuery) -> tuple[set[int], set[int]]:
        idx = np.empty(basis.max_active, dtype=np.int64)
        val, own = np.empty(basis.max_active), np.empty(basis.max_active, dtype=np.int64)
        n = basis.store.collect(q, idx, val, own)
        cand = np.empty(basis.ibfdd.n_candidates, dtype=np.int64)
        nc = basis.ibfdd.candidates.collect(q, cand, np.empty(cand.shape[0]), np.empty_like(cand))
        return set(idx[:n].tolist()), set(cand[:nc].tolist())

    q_s, q_next = basis.new_query(), basis.new_query()
    basis.atoms.query(s, q_s)
    first = active(q_s)
    basis.atoms.query(s_next, q_next)  # another state queried in between
    assert active(q_s) == first
    assert active(q_next) != first
    fresh = basis.new_query()
    basis.atoms.query(s, fresh)
    assert active(fresh) == first


def test_max_basis_size_warns_once_and_stops_growth() -> None:
    basis = RuleBasis(1, get_family("bspline", 0), 1, 1e9, None, max_basis_size=3, per_action=False)
    with pytest.warns(RuntimeWarning, match="max_basis_size=3"):
        assert basis.can_grow(2) is False
    assert basis.can_grow(1) is True
    assert basis.can_grow(5) is False
    assert basis.full_warned


def test_per_action_basis_counts_functions_over_actions() -> None:
    per = grown_basis(2, n_dims=2, n_actions=3)
    shared = grown_basis(2, n_dims=2, n_actions=3, per_action=False)
    assert per.n_basis == 3 * shared.n_basis == 3 * 2 * 4
    assert per.n_basis_per_action().tolist() == [8, 8, 8] == shared.n_basis_per_action().tolist()
    per.ibfdd.add(candidate_of(per, 2))
    assert per.n_basis_per_action().tolist() == [8, 8, 9] and per.n_basis == 25


def linked_lists(tiles, n_views: int) -> tuple[list[list[list[int]]], list[int]]:
    """Per view and anchor atom, the tiles its linked list holds that the view's owner reads, by following ``next``
    from ``head``; and each list's whole length."""
    views: list[list[list[int]]] = [[] for _ in range(n_views)]
    lengths = []
    for a in range(tiles.head.shape[0]):
        chain = []
        t = int(tiles.head[a])
        while t >= 0:
            chain.append(t)
            t = int(tiles.next[t])
        lengths.append(len(chain))
        for v in range(n_views):
            views[v].append([t for t in chain if n_views == 1 or tiles.owner[t] < 0 or tiles.owner[t] == v])
    return views, lengths


@pytest.mark.parametrize("per_action", [True, False])
def test_the_walk_rows_are_the_anchor_lists_through_growth_and_removal(per_action: bool) -> None:
    """``TileSet.walk`` lays out exactly what following the linked lists gives, in their order (the IBFDD walk and
    its ties depend on it), updated in place or built again: on the candidates of a basis after each of nine
    conjunctions (each removes one candidate and adds its partners one by one), shared tiles mixed into a per-action
    set, more tiles on one anchor than its segment holds (it moves to more room), tiles longer than the rows, a
    removal with nothing added, and a restore."""
    basis = grown_basis(2, n_dims=4, per_action=per_action)
    ibfdd, tiles = basis.ibfdd, basis.ibfdd.candidates
    n_views = basis.n_actions if per_action else 1
    ways = []

    def check() -> None:
        before = None if tiles._walk is None else tiles._walk[1][0]
        starts, counts, rooms, lengths, rows, values = tiles.walk(n_views)
        ways.append("updated" if starts is before else "built")
        assert np.all(counts <= rooms)
        views, expected_lengths = linked_lists(tiles, n_views)
        n_heads = lengths.shape[0]
        assert lengths.tolist() == expected_lengths[:n_heads] and sum(lengths) == tiles.n_alive
        for v in range(n_views):
            for a in range(n_heads):
                g = v * n_heads + a
                segment = slice(starts[g], starts[g] + counts[g])  # read from its end
                assert rows[segment, 0][::-1].tolist() == views[v][a]
                for row, value in zip(rows[segment], values[segment], strict=True):
                    atoms = tiles.atoms_of(int(row[0]))
                    assert row[1] == len(atoms) and tuple(row[2 : 2 + len(atoms)]) == atoms
                    assert np.all(row[2 + len(atoms) :] == -1)
                    assert tuple(value) == (tiles.omega[row[0]], tiles.mscale[row[0]])

    check()
    for owner in basis.owners:
        for pick in (0, 5, 11):
            ibfdd.add(candidate_of(basis, owner, pick))
            check()
    if per_action:  # shared tiles among owned ones: every view sees them, in list order
        atoms = basis.initial_atoms
        tiles.add_many(np.full(2, -1), np.asarray([tiles.canonical((atoms[0], atoms[-1], atoms[-5])),
                                                  tiles.canonical((atoms[1], atoms[-2], atoms[-6]))]))  # fmt: skip
        check()
    by_dim = [[a for a in basis.initial_atoms if basis.atoms.dim[a] == d] for d in range(4)]
    owner, anchor = basis.owners[-1], by_dim[3][-1]
    segment = (owner if per_action else 0) * tiles.head.shape[0] + anchor
    room = tiles.walk(n_views)[2][segment]
    for extra in ((), (by_dim[2][0],)):  # more tiles on one anchor than its segment has room for, then longer ones
        for x in by_dim[0]:
            for y in by_dim[1]:
                key = tiles.canonical((x, y, *extra, anchor))
                if tiles.find(owner, key) < 0:
                    tiles.add(owner, key)
        check()
    assert ways[-2:] == ["updated", "built"] and tiles.walk(n_views)[2][segment] > room
    tiles.remove(int(tiles.live_ids()[3]))
    check()
    tiles.set_state(tiles.get_state())
    check()
    assert ways[0] == ways[-1] == "built" and {"updated", "built"} <= set(ways[1:-1])
