"""IFDD / IFDD+ (chapter 6): relevance and discovery on a hand-computed sequence; sparsification."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sb3_mawb.adaptation import IFDDBasis, make_adaptive_basis


def tile_of(basis: IFDDBasis, dim: int, k: int) -> int:
    """The one-dimensional tile ``k`` of dimension ``dim``."""
    for t in basis.function_ids():
        key = basis.store.atoms_of(int(t))
        if len(key) == 1 and basis.atoms.key_of(key[0])[::3] == (dim, k):
            return int(t)
    raise AssertionError(f"no tile {k} in dimension {dim}")


def test_ifdd_plus_relevance_and_discovery_on_a_hand_sequence() -> None:
    basis = IFDDBasis(2, n_tiles=4, threshold=2.0, plus=True)
    weights = np.zeros((basis.capacity, 2))
    g, h = tile_of(basis, 0, 1), tile_of(basis, 1, 2)
    weights[g], weights[h] = (1.0, -2.0), (0.5, 3.0)
    s = np.array([0.3, 0.6])  # tile 1 of dim 0, tile 2 of dim 1
    idx, val = basis.active(s)
    assert sorted(idx.tolist()) == sorted([g, h]) and val.tolist() == [1.0, 1.0]
    key = basis.store.canonical(basis.store.atoms_of(g) + basis.store.atoms_of(h))
    # |sum delta| / sqrt(T): 1.5/1, 2.5/sqrt(2) = 1.77, then 4.5/sqrt(3) = 2.598 >= 2 -> added at the third step
    for delta, want in ((1.5, 1.5), (1.0, 2.5 / math.sqrt(2))):
        weights = basis.adapt(s, idx, val, len(idx), delta, weights, None)
        assert basis.relevance(basis.candidate_rows[key]) == pytest.approx(want)
        assert basis.n_basis == 8
    weights = basis.adapt(s, idx, val, len(idx), 2.0, weights, None)
    assert basis.n_basis == 9 and basis.n_conjunctions == 1 and key not in basis.candidate_rows
    conj = basis.store.find(key)
    np.testing.assert_array_equal(weights[conj], [1.5, 1.0])  # w_g + w_h per action
    # sparsification: where the conjunction is active, its parents are not
    idx, val = basis.active(s)
    assert idx.tolist() == [conj] and val.tolist() == [1.0]
    idx, _ = basis.active(np.array([0.3, 0.1]))
    assert g in idx.tolist() and conj not in idx.tolist()


def test_ifdd_relevance_is_the_absolute_sum() -> None:
    basis = IFDDBasis(2, n_tiles=2, threshold=2.5, plus=False)
    weights = np.zeros((basis.capacity, 1))
    s = np.array([0.1, 0.9])
    idx, val = basis.active(s)
    for delta in (1.0, -3.0, -0.4):  # |1| , |-2|, |-2.4|: below 2.5 each time
        weights = basis.adapt(s, idx, val, len(idx), delta, weights, None)
    row = next(iter(basis.candidate_rows.values()))
    assert basis.relevance(row) == pytest.approx(2.4) and basis.n_basis == 4
    weights = basis.adapt(s, idx, val, len(idx), -0.1, weights, None)
    assert basis.n_basis == 5 and basis.n_candidates == 0


def test_sparsification_prefers_larger_then_newer_conjunctions() -> None:
    basis = IFDDBasis(3, n_tiles=2, threshold=0.0, plus=False)
    weights = np.zeros((basis.capacity, 1))
    s = np.array([0.1, 0.1, 0.1])
    idx, val = basis.active(s)
    assert len(idx) == 3
    weights = basis.adapt(s, idx, val, len(idx), 1.0, weights, None)  # every pair reaches the 0 threshold
    assert basis.n_conjunctions == 3
    idx, _ = basis.active(s)
    # the newest pair claims its two atoms; the remaining one-dimensional tile is active alone
    sizes = sorted(len(basis.store.atoms_of(int(t))) for t in idx)
    assert sizes == [1, 2]
    assert max(int(t) for t in idx) == basis.store.n - 1
    weights = basis.adapt(s, idx, val := np.ones(len(idx)), len(idx), 1.0, weights, None)
    idx, _ = basis.active(s)
    assert [len(basis.store.atoms_of(int(t))) for t in idx] == [3]


def test_ifdd_rejects_wavelet_families_and_unknown_keywords() -> None:
    with pytest.raises(ValueError, match="binary tiles"):
        make_adaptive_basis(2, "ifdd", family="bspline")
    with pytest.raises(TypeError, match="does not take"):
        make_adaptive_basis(2, "ifdd+", split_tolerance=1.0)
