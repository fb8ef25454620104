"""The tile store: splits and conjunctions keep Q, no duplicate tiles, the active index equals brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_mawb.adaptation import AdaptiveBasis
from sb3_mawb.bases.adaptive import GrowingBasis
from sb3_mawb.sarsa.kernels import TraceStore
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


def q_of(basis: GrowingBasis, weights: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Q(s, .) for each state through the active index."""
    return np.array([weights[idx].T @ val for idx, val in (basis.active(s) for s in states)])


def grown_basis(order: int, n_dims: int = 2, normalise_values: bool = False) -> AdaptiveBasis:
    """An AWR+IBFDD basis with no automatic growth (tolerances unreachable); growth is driven by the tests."""
    return AdaptiveBasis(n_dims, get_family("bspline", order), 1, 1e9, 1e9, normalise_values=normalise_values)


@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_split_leaves_q_unchanged_in_1d_tiles_and_conjunctions(order: int) -> None:
    rng = np.random.default_rng(order)
    basis = grown_basis(order)
    traces = TraceStore(basis.capacity, 3)
    weights = rng.normal(size=(basis.capacity, 3))
    weights[basis.store.n :] = 0.0
    # a conjunction (weight nonzero here, to test the split of a multi-dimensional tile)
    cand = int(basis.ibfdd.candidates.live_ids()[0])
    weights = basis.ibfdd.add(cand, weights, traces)
    conj = basis.store.n - 1
    weights[conj] = rng.normal(size=3)
    states = rng.random((1000, 2))
    before = q_of(basis, weights, states)
    weights = basis.split(0, 0, weights, traces)  # a one-dimensional tile
    weights = basis.split(conj, 1, weights, traces)  # the conjunction, in its second dimension
    live = basis.function_ids()
    child = int(live[-1])
    weights = basis.split(child, 0, weights, traces)  # a child, in its other dimension
    after = q_of(basis, weights, states)
    assert np.max(np.abs(after - before)) <= 1e-9
    assert basis.n_splits == 3
    assert not basis.store.alive[0] and not weights[0].any()


@pytest.mark.parametrize("order", [0, 2])
def test_splitting_neighbours_merges_shared_children(order: int) -> None:
    basis = grown_basis(order, n_dims=1)
    weights = np.zeros((basis.capacity, 2))
    weights[: basis.store.n] = np.arange(basis.store.n * 2).reshape(-1, 2) + 1.0
    states = np.random.default_rng(1).random((1000, 1))
    before = q_of(basis, weights, states)
    n0 = basis.n_basis
    weights = basis.split(0, 0, weights, None)
    weights = basis.split(1, 0, weights, None)
    keys = [basis.store.atoms_of(int(t)) for t in basis.function_ids()]
    assert len(keys) == len(set(keys))
    # order n: each split gives n + 2 children (those meeting the cube); neighbours k, k+1 share n children at 2k+2..
    fam = basis.family
    kids = set()
    for k in fam.translations(2)[:2]:
        kids |= {2 * int(k) + t for t in range(order + 2) if int(k) * 2 + t in set(fam.translations(4).tolist())}
    assert basis.n_basis == n0 - 2 + len(kids)
    assert np.max(np.abs(q_of(basis, weights, states) - before)) <= 1e-9


@pytest.mark.parametrize("normalise_values", [False, True])
def test_split_child_weights_follow_the_mask(normalise_values: bool) -> None:
    """Order 1 at scale 1: splitting ``k = 0`` gives children ``2k + t`` with ``w h_t``, h = (1/2, 1, 1/2), or
    ``w h_t c_1 / c_2 = w h_t / sqrt(2)`` when the learner sees normal functions."""
    basis = grown_basis(1, n_dims=1, normalise_values=normalise_values)
    ratio = 1 / math.sqrt(2) if normalise_values else 1.0
    weights = np.zeros((basis.capacity, 1))
    tile = [t for t in basis.function_ids() if basis.atoms.key_of(basis.store.atoms_of(int(t))[0])[3] == 0][0]
    weights[tile] = 2.0
    weights = basis.split(int(tile), 0, weights, None)
    got = {basis.atoms.key_of(basis.store.atoms_of(int(t))[0])[3]: weights[t, 0] for t in basis.function_ids()}
    assert got[0] == pytest.approx(0.5 * 2 * ratio)
    assert got[1] == pytest.approx(1.0 * 2 * ratio)
    assert got[2] == pytest.approx(0.5 * 2 * ratio)


def test_conjunction_leaves_q_unchanged_and_is_not_duplicated() -> None:
    rng = np.random.default_rng(3)
    basis = grown_basis(2, n_dims=3)
    weights = np.zeros((basis.capacity, 2))
    weights[: basis.store.n] = rng.normal(size=(basis.store.n, 2))
    states = rng.random((1000, 3))
    before = q_of(basis, weights, states)
    n_cand = basis.n_candidates
    cand = int(basis.ibfdd.candidates.live_ids()[5])
    key = basis.ibfdd.candidates.atoms_of(cand)
    weights = basis.ibfdd.add(cand, weights, None)
    assert np.max(np.abs(q_of(basis, weights, states) - before)) <= 1e-12
    assert basis.store.find(key) >= 0 and key not in basis.ibfdd.candidates
    # IBFDD: the new conjunction times every initial atom of the third dimension (4 at scale 1, order 2)
    assert basis.n_candidates == n_cand - 1 + 4
    with pytest.raises(ValueError, match="already exists"):
        basis.store.add(key)


@settings(max_examples=25, deadline=None, derandomize=True)  # reproducible in CI
@given(seed=st.integers(0, 2**31 - 1), order=st.integers(0, 4), n_ops=st.integers(0, 30))
def test_active_index_matches_brute_force(seed: int, order: int, n_ops: int) -> None:
    rng = np.random.default_rng(seed)
    basis = grown_basis(order, n_dims=3)
    weights = np.zeros((basis.capacity, 1))
    for _ in range(n_ops):
        if rng.random() < 0.5 and basis.n_candidates:
            live = basis.ibfdd.candidates.live_ids()
            weights = basis.ibfdd.add(int(rng.choice(live)), weights, None)
        else:
            tile = int(rng.choice(basis.function_ids()))
            key = basis.store.atoms_of(tile)
            slot = int(rng.integers(len(key)))
            if basis.atoms.scale[key[slot]] < 4:
                weights = basis.split(tile, slot, weights, None)
    for s in rng.random((20, 3)):
        idx, val = basis.active(s)
        assert len(set(idx.tolist())) == len(idx)
        got = dict(zip(idx.tolist(), val.tolist(), strict=True))
        want = brute_force(basis, s)
        assert got.keys() == want.keys()
        for t, v in want.items():
            assert got[t] == pytest.approx(v, rel=1e-12, abs=1e-14)
        # candidates too
        n = basis.ibfdd.active_candidates(s)
        cand = set(basis.ibfdd._idx[:n].tolist())
        want_c = set()
        for c in basis.ibfdd.candidates.live_ids():
            v = 1.0
            for a in basis.ibfdd.candidates.atoms_of(int(c)):
                dim, _, scale, k = basis.atoms.key_of(a)
                v *= basis.family.atom(s[dim], basis.atoms.resolution(0, scale), k)[()]
            if v != 0.0:
                want_c.add(int(c))
        assert cand == want_c


def test_max_basis_size_warns_once_and_stops_growth() -> None:
    basis = AdaptiveBasis(1, get_family("bspline", 0), 1, 1e9, None, max_basis_size=3)
    with pytest.warns(RuntimeWarning, match="max_basis_size=3"):
        assert basis.can_grow(2) is False
    assert basis.can_grow(1) is True
    assert basis.can_grow(5) is False  # no second warning (pytest would fail on an unexpected one only if strict)
    assert basis.full_warned
