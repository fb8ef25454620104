"""IBFDD (chapter 6) and MAWB (chapter 7): candidate seeding, the single most relevant addition, partners."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_mawb.adaptation import AdaptiveBasis, make_adaptive_basis
from sb3_mawb.wavelets import get_family


def test_seeding_counts_cross_dimension_pairs() -> None:
    basis = make_adaptive_basis(3, "ibfdd", order=2, scale=1)
    assert basis.n_basis == 12 and basis.n_candidates == 3 * 16
    big = make_adaptive_basis(100, "mawb", order=2, scale=0)  # the 100-D configuration: 3 atoms per dimension
    assert big.n_basis == 300 and big.n_candidates == (300 * 297) // 2


def test_ibfdd_adds_the_single_most_relevant_candidate_with_weight_zero() -> None:
    """Haar at scale 1 in 2-D: delta = 1 only on the quarter [1/2, 1)^2, so the candidate (x0 tile 1) x (x1 tile 1)
    has the largest relevance; plain relevance ``||Omega|| mean(delta phi) = 1/4 * 2`` = 0.5 there."""
    basis = AdaptiveBasis(2, get_family("bspline", 0), 1, None, 0.45, relevance="plain")
    weights = np.zeros((basis.capacity, 1))
    weights[: basis.store.n, 0] = 1.0
    rng = np.random.default_rng(0)
    added_at = None
    for step, s in enumerate(rng.random((400, 2))):
        delta = 1.0 if (s[0] >= 0.5 and s[1] >= 0.5) else 0.0
        idx, val = basis.active(s)
        weights = basis.adapt(s, idx, val, len(idx), delta, weights, None)
        if basis.n_conjunctions:
            added_at = step
            break
    assert added_at is not None and basis.n_conjunctions == 1 and basis.n_basis == 5
    conj = basis.store.n - 1
    keys = [basis.atoms.key_of(a) for a in basis.store.atoms_of(conj)]
    assert keys == [(0, 0, 1, 1), (1, 0, 1, 1)]
    assert weights[conj, 0] == 0.0
    # its relevance while a candidate: 2 (phi = 2 on the quarter) times omega 1/4 = 0.5 >= 0.45; every active
    # state so far was in the quarter, so the first active sample already read 0.5
    assert basis.n_candidates == 3  # 4 pairs, one added; no disjoint partner is left in 2-D


def test_mawb_partners_are_initial_atoms_only_and_ibfdd_also_pairs_conjunctions() -> None:
    for kind, partners_only in (("mawb", True), ("ibfdd", False)):
        basis = make_adaptive_basis(4, kind, order=0, scale=0, conjunction_tolerance=1e9)
        weights = np.zeros((basis.capacity, 1))
        ib = basis.ibfdd
        assert ib.initial_partners_only is partners_only
        # add the (0, 1) and (2, 3) pairs by hand
        for dims in ((0, 1), (2, 3)):
            c = next(int(c) for c in ib.candidates.live_ids()
                     if [int(basis.atoms.dim[a]) for a in ib.candidates.atoms_of(int(c))] == list(dims))  # fmt: skip
            weights = ib.add(c, weights, None)
        four = basis.store.canonical(tuple(basis.initial_atoms))
        # only IBFDD forms conjunction x conjunction: (0,1) x (2,3)
        assert (four in ib.candidates) is (not partners_only)


def test_mawb_learns_and_grows_on_mountain_car() -> None:
    from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa

    kw = dict(basis="mawb", order=2, scale=1, split_tolerance=0.5, conjunction_tolerance=0.05, max_basis_size=60)
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=dict(features_extractor_kwargs=kw)
    )
    with pytest.warns(RuntimeWarning, match="max_basis_size=60"):
        model.learn(5000)
    basis = model.policy.features_extractor.basis
    assert basis.n_splits > 0 and basis.n_conjunctions > 0
    assert 55 <= basis.n_basis <= 60
    live = basis.function_ids()
    assert not np.any(model.policy.features_extractor.weights[np.setdiff1d(np.arange(basis.store.n), live)])
