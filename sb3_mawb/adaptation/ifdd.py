"""IFDD and IFDD+: binary tile features grown by conjunctions of co-active features (chapter 6, algorithms 3-4)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from sb3_mawb.bases.adaptive import GrowingBasis, TraceLike
from sb3_mawb.wavelets import get_family


class IFDDBasis(GrowingBasis):
    """Incremental feature dependency discovery on one disjoint tiling (SPEC section 8; Geramifard et al. 2011,
    2013).

    Features are binary tiles: ``n_tiles`` order-0 B-splines per dimension, value 1 where nonzero. The active
    features are *sparsified* as in RLPy: among the features whose atoms are all active, largest first (then
    newest first), a feature is active only if none of its atoms is claimed by a feature taken before it, so while
    a conjunction is active its parents are not. Candidates are the pairwise unions of the active features; a
    candidate's relevance is ``|sum delta|`` (IFDD) or ``|sum delta| / sqrt(T)`` (IFDD+) over the steps where both
    parents were active, and *every* candidate reaching ``threshold`` joins with weight ``w_g + w_h`` per action.
    Only active candidates are updated (the author's code updates all of them; SPEC section 15).

    :param n_dims: the number of state dimensions D.
    :param n_tiles: tiles per dimension.
    :param threshold: the discovery threshold.
    :param plus: IFDD+ (True) or IFDD (False).
    :param max_basis_size: the growth cap (one warning when reached).
    """

    def __init__(
        self, n_dims: int, n_tiles: int = 6, threshold: float = 1.0, plus: bool = True,
        max_basis_size: int | None = None,
    ) -> None:  # fmt: skip
        if n_tiles < 1:
            raise ValueError(f"n_tiles must be a positive integer, got {n_tiles}.")
        super().__init__(
            n_dims, get_family("bspline", 0), 0, base_resolution=n_tiles, binary=True,
            max_basis_size=max_basis_size, max_scale=0,
        )  # fmt: skip
        self.n_tiles = int(n_tiles)
        self.threshold = float(threshold)
        self.plus = bool(plus)
        self._claim = np.zeros(16, dtype=np.int64)
        self._raw_idx = np.zeros(self.capacity, dtype=np.int64)
        self._raw_val = np.zeros(self.capacity)
        #: candidate key -> row of ``cand_stats`` (sum of delta, count)
        self.candidate_rows: dict[tuple[int, ...], int] = {}
        self.cand_stats = np.zeros((16, 2))
        self.cand_keys: list[tuple[int, ...]] = []

    @property
    def n_candidates(self) -> int:
        """Candidates seen and not yet added."""
        return len(self.candidate_rows)

    def active_into(self, s: np.ndarray, idx: np.ndarray, val: np.ndarray) -> int:
        """The sparsified active features at ``s`` (all values 1), largest conjunction first."""
        n_act = self.atoms.stamp_state(s)
        if self._raw_idx.shape[0] < self.capacity:
            self._raw_idx = np.zeros(self.capacity, dtype=np.int64)
            self._raw_val = np.zeros(self.capacity)
        n_raw = self.store.collect(n_act, self._raw_idx, self._raw_val)
        if self._claim.shape[0] < self.atoms.n:
            self._claim = np.zeros(2 * self.atoms.n, dtype=np.int64)
        at, ti = self.atoms, self.store
        return _sparsify(self._raw_idx, n_raw, ti.length, ti.start, ti.pool, self._claim, at.query_id, idx, val)

    def relevance(self, row: int) -> float:
        """``|sum delta|`` (IFDD) or ``|sum delta| / sqrt(T)`` (IFDD+) of candidate row ``row``."""
        total, count = self.cand_stats[row]
        if self.plus:
            return abs(total) / math.sqrt(count) if count > 0 else 0.0
        return abs(total)

    def adapt(
        self, s: np.ndarray, idx: np.ndarray, val: np.ndarray, n: int, delta: float, weights: np.ndarray,
        traces: TraceLike,
    ) -> np.ndarray:  # fmt: skip
        """Update the candidates made of pairs of the active features ``idx[:n]``; add every one over the threshold
        with weight ``w_g + w_h`` (algorithms 3-4)."""
        found: list[tuple[tuple[int, ...], int, int]] = []
        for x in range(n):
            g = int(idx[x])
            key_g = self.store.atoms_of(g)
            for y in range(x + 1, n):
                h = int(idx[y])
                key = self.store.canonical(key_g + self.store.atoms_of(h))
                if self.store.find(key) >= 0:
                    continue
                row = self.candidate_rows.get(key)
                if row is None:
                    row = len(self.cand_keys)
                    self.cand_keys.append(key)
                    self.candidate_rows[key] = row
                    if row >= self.cand_stats.shape[0]:
                        grown = np.zeros((2 * self.cand_stats.shape[0], 2))
                        grown[:row] = self.cand_stats[:row]
                        self.cand_stats = grown
                self.cand_stats[row, 0] += delta
                self.cand_stats[row, 1] += 1.0
                if self.relevance(row) >= self.threshold:
                    found.append((key, g, h))
        for key, g, h in found:
            if key not in self.candidate_rows or not self.can_grow(1):
                continue
            del self.candidate_rows[key]
            weights, _ = self.add_tile(key, weights[g] + weights[h], weights, traces)
            self.n_conjunctions += 1
        return weights

    def get_state(self) -> dict[str, Any]:
        """The store plus the candidates (keys as a flat pool) and their sums."""
        state = super().get_state()
        state["cand_len"] = np.asarray([len(k) for k in self.cand_keys], dtype=np.int64)
        state["cand_atoms"] = np.asarray([a for k in self.cand_keys for a in k], dtype=np.int64)
        state["cand_stats"] = self.cand_stats[: len(self.cand_keys)].copy()
        state["cand_live"] = np.asarray([k in self.candidate_rows for k in self.cand_keys], dtype=np.int64)
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        super().set_state(state)
        atoms = [int(a) for a in np.asarray(state["cand_atoms"])]
        self.cand_keys, pos = [], 0
        for length in np.asarray(state["cand_len"]):
            self.cand_keys.append(tuple(atoms[pos : pos + int(length)]))
            pos += int(length)
        stats = np.asarray(state["cand_stats"], dtype=np.float64).reshape(-1, 2)
        self.cand_stats = np.zeros((max(16, 2 * stats.shape[0]), 2))
        self.cand_stats[: stats.shape[0]] = stats
        live = np.asarray(state["cand_live"])
        self.candidate_rows = {k: r for r, k in enumerate(self.cand_keys) if live[r]}


@njit(cache=True)
def _sparsify(raw, n_raw, t_len, t_start, pool, claim, query_id, idx, val):  # pragma: no cover - compiled
    """RLPy's sparsification: largest (then newest) feature first, each claims its atoms; value 1."""
    order_key = np.empty(n_raw, dtype=np.int64)
    for j in range(n_raw):
        order_key[j] = -(t_len[raw[j]] * (1 << 40) + raw[j])
    order = np.argsort(order_key)
    m = 0
    for o in order:
        t = raw[o]
        free = True
        for p in range(t_start[t], t_start[t] + t_len[t]):
            if claim[pool[p]] == query_id:
                free = False
                break
        if not free:
            continue
        for p in range(t_start[t], t_start[t] + t_len[t]):
            claim[pool[p]] = query_id
        idx[m] = t
        val[m] = 1.0
        m += 1
    return m
