"""IBFDD: add the most relevant product of two basis functions as a new function (chapter 6, algorithm 5)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from sb3_mawb.adaptation.measures import WIDTH, check_decay, read_measure, update_measure, variant_code
from sb3_mawb.bases.adaptive import GrowingBasis, TileSet, TraceLike


class IBFDD:
    """The conjunction rule of algorithm 5 (SPEC section 9), acting on a :class:`GrowingBasis`.

    Candidates are tiles of their own :class:`TileSet` over the basis' atoms, seeded with every cross-dimension
    pair of the initial one-dimensional atoms. Each step the relevance (``relevance`` variant, default decayed and
    attenuated, eq. 4.4) and count of every candidate active at s are updated; the single active candidate with
    the largest ``|rho| >= conjunction_tolerance`` joins the basis with weight 0 (parents stay, Q is unchanged).

    New candidates (the option we implement): the added function times *every* partner sharing none of its
    dimensions -- each initial atom, and (unless ``initial_partners_only``, which MAWB sets, SPEC section 10) each
    earlier-added conjunction -- unless the product is already a basis function or a candidate. The author's code
    pairs it only with partners active at the current state.

    :param basis: the basis it grows.
    :param conjunction_tolerance: ``tau_c``.
    :param relevance: the relevance variant (SPEC section 6).
    :param decay: the EWMA weight ``eps``.
    :param initial_partners_only: build new candidates from initial atoms only (MAWB).
    """

    def __init__(
        self, basis: GrowingBasis, conjunction_tolerance: float, relevance: str = "both", decay: float = 0.99,
        initial_partners_only: bool = False,
    ) -> None:  # fmt: skip
        self.basis = basis
        self.conjunction_tolerance = float(conjunction_tolerance)
        self.relevance = relevance
        self.variant = variant_code(relevance)
        self.decay = check_decay(decay)
        self.initial_partners_only = bool(initial_partners_only)
        self.candidates = TileSet(basis.atoms)
        self.stats = np.zeros((64, WIDTH))
        self.added: list[tuple[int, ...]] = []
        atoms = basis.initial_atoms
        dims = basis.atoms.dim
        for i, a in enumerate(atoms):
            for b in atoms[i + 1 :]:
                if dims[a] != dims[b]:
                    self._add_candidate(self.candidates.canonical((a, b)))
        self._idx = np.zeros(max(16, self.candidates.n_alive), dtype=np.int64)
        self._val = np.zeros(self._idx.shape[0])

    @property
    def n_candidates(self) -> int:
        """The number of live candidates."""
        return self.candidates.n_alive

    def _add_candidate(self, key: tuple[int, ...]) -> None:
        """Store a candidate with zero statistics."""
        c = self.candidates.add(key)
        if c >= self.stats.shape[0]:
            grown = np.zeros((max(c + 1, 2 * self.stats.shape[0]), WIDTH))
            grown[: self.stats.shape[0]] = self.stats
            self.stats = grown
        self.stats[c] = 0.0

    def active_candidates(self, s: np.ndarray) -> int:
        """Stamp the atoms at ``s`` and collect the active candidates into the internal buffers; return the count."""
        n_act = self.basis.atoms.stamp_state(s)
        n = self.candidates.collect(n_act, self._idx, self._val)
        if n > self._idx.shape[0]:
            self._idx = np.zeros(2 * n, dtype=np.int64)
            self._val = np.zeros(2 * n)
            n = self.candidates.collect(n_act, self._idx, self._val)
        return n

    def step(
        self, s: np.ndarray, idx: np.ndarray, val: np.ndarray, n: int, delta: float, weights: np.ndarray,
        traces: TraceLike | None,
    ) -> np.ndarray:  # fmt: skip
        """Update the active candidates' relevance; add at most one conjunction (algorithm 5)."""
        nc = self.active_candidates(s)
        best, best_abs = _candidate_update(
            self._idx,
            self._val,
            nc,
            delta,
            self.stats,
            self.candidates.omega,
            self.candidates.mscale,
            self.variant,
            self.decay,
        )
        if best < 0 or best_abs < self.conjunction_tolerance or not self.basis.can_grow(1):
            return weights
        return self.add(best, weights, traces)

    def add(self, candidate: int, weights: np.ndarray, traces: TraceLike | None) -> np.ndarray:
        """Move ``candidate`` into the basis with weight 0 and make the new candidates it implies."""
        b = self.basis
        key = self.candidates.atoms_of(candidate)
        self.candidates.remove(candidate)
        weights, _ = b.add_tile(key, np.zeros(weights.shape[1]), weights, traces)
        b.n_conjunctions += 1
        dims = {int(b.atoms.dim[a]) for a in key}
        partners: list[tuple[int, ...]] = [(a,) for a in b.initial_atoms]
        if not self.initial_partners_only:
            partners += self.added
        for p in partners:
            if any(int(b.atoms.dim[a]) in dims for a in p):
                continue
            new = self.candidates.canonical(key + p)
            if new in self.candidates or b.store.find(new) >= 0:
                continue
            self._add_candidate(new)
        self.added.append(key)
        return weights

    def relevance_of(self, candidate: int) -> float:
        """The relevance of a candidate in the chosen variant."""
        row = self.stats[candidate]
        omega = float(self.candidates.omega[candidate])
        return float(read_measure(row[0], row[1], row[2], omega, self.variant, self.decay))

    def get_state(self) -> dict[str, Any]:
        """Candidates, their statistics and the added conjunctions as arrays."""
        state: dict[str, Any] = {f"cand.{k}": v for k, v in self.candidates.get_state().items()}
        state["stats"] = self.stats[: self.candidates.n].copy()
        state["added_len"] = np.asarray([len(k) for k in self.added], dtype=np.int64)
        state["added_atoms"] = np.asarray([a for k in self.added for a in k], dtype=np.int64)
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        self.candidates.set_state({k[5:]: v for k, v in state.items() if k.startswith("cand.")})
        stats = np.asarray(state["stats"], dtype=np.float64).reshape(-1, WIDTH)
        self.stats = np.zeros((max(64, stats.shape[0]), WIDTH))
        self.stats[: stats.shape[0]] = stats
        atoms = [int(a) for a in np.asarray(state["added_atoms"])]
        self.added = []
        pos = 0
        for length in np.asarray(state["added_len"]):
            self.added.append(tuple(atoms[pos : pos + int(length)]))
            pos += int(length)
        self._idx = np.zeros(max(16, self.candidates.n_alive), dtype=np.int64)
        self._val = np.zeros(self._idx.shape[0])


@njit(cache=True)
def _candidate_update(idx, val, n, delta, stats, omega, mscale, variant, eps):  # pragma: no cover - compiled
    """Add ``delta * phi`` (``phi`` the normal function, section 5.3) to each active candidate's relevance; return
    the one with the largest ``|rho|``."""
    best = -1
    best_abs = -1.0
    for j in range(n):
        c = idx[j]
        update_measure(stats, c, 0, delta * val[j] * mscale[c], eps)
        r = abs(read_measure(stats[c, 0], stats[c, 1], stats[c, 2], omega[c], variant, eps))
        if r > best_abs:
            best_abs = r
            best = c
    return best, best_abs
