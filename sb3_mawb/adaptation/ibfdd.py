"""IBFDD: add the most relevant product of two basis functions as a new function (chapter 6, algorithm 5)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from sb3_mawb.adaptation.auto import (
    DEFAULT_CONFIDENCE,
    EVIDENCE_WIDTH,
    WALK_PER_ACTIVE_FUNCTION,
    WATCHED_CANDIDATES,
    consider,
    evidence_rank,
    screen_floor,
    watch,
)
from sb3_mawb.adaptation.measures import WIDTH, check_decay, read_measure, update_measure, variant_code
from sb3_mawb.bases.atoms import AtomQuery
from sb3_mawb.bases.base import Growth, with_prefix, without_prefix
from sb3_mawb.bases.growable import grown, restored
from sb3_mawb.bases.growing import GrowingBasis
from sb3_mawb.bases.tiles import ANCHOR, MSCALE, OWNER, TileSet, row_value, tile_value


class IBFDD:
    """The conjunction rule of algorithm 5 (docs/ALGORITHMS.md section 9), acting on a :class:`GrowingBasis`.

    Candidates are tiles of their own :class:`TileSet` over the basis' atoms, one set per owner (each action's
    basis, or the shared one), seeded with every cross-dimension pair of the initial one-dimensional atoms. Each step
    the relevance (``relevance`` variant, default decayed and attenuated, eq. 4.4) and count of every candidate
    active at s and owned by the action taken are updated; the single one with the largest
    ``|rho| >= conjunction_tolerance`` joins that owner's basis with weight 0 (parents stay, Q is unchanged).

    New candidates (the option we implement): the added function times *every* partner of the same owner sharing
    none of its dimensions -- each initial atom, and (unless ``initial_partners_only``, which MAWB sets, section 7.2)
    each earlier-added conjunction -- unless the product is already a basis function or a candidate. The author's
    code pairs it only with partners active at the current state.

    With ``conjunction_tolerance="auto"`` (the factory's default) each candidate keeps the count, sum and sum of
    squares of its samples ``(delta - mean delta) * phi``, and the active candidate with the strongest evidence past
    the time-uniform boundary of :mod:`sb3_mawb.adaptation.auto` joins (docs/ALGORITHMS.md section 9). A step then
    looks at no more than about :data:`~sb3_mawb.adaptation.auto.WALK_PER_ACTIVE_FUNCTION` candidates per active
    function: where more are active (tens of thousands at scale 0 on the 99-lane car) the active atoms' candidate
    lists are taken in rotation, in cycles of ``stride`` steps: at phase ``p`` of a cycle the lists of the atoms
    ``a`` with ``(a + p) % stride == 0``, so each atom's list once a cycle, ``stride`` set at the start of each cycle
    from the candidates the last cycle walked (:meth:`step_scalars`). The rotation does not look at the samples, so
    each candidate's test stays valid on the samples it gets. Besides the rotation's share, the
    :data:`~sb3_mawb.adaptation.auto.WATCHED_CANDIDATES` candidates of largest running evidence are measured at
    every step they are active (:func:`~sb3_mawb.adaptation.auto.watch`, valid for the same reason): a candidate
    whose evidence rises is not left waiting ``stride`` steps for each sample.

    IBFDD never splits, so its initial atoms set the finest resolution its basis has: tuning-free (no scale given)
    the factory starts it at the finest scale whose product of two dimensions fits the growth budget, and from the
    tensor product where that fits too, with nothing left to conjoin
    (:func:`~sb3_mawb.adaptation.factory.ibfdd_start_scale`).

    :param basis: the basis it grows.
    :param conjunction_tolerance: ``tau_c``, or ``"auto"``.
    :param relevance: the relevance variant (eqs. 4.1, 4.3, 4.4).
    :param decay: the EWMA weight ``eps``.
    :param initial_partners_only: build new candidates from initial atoms only (MAWB).
    """

    def __init__(
        self, basis: GrowingBasis, conjunction_tolerance: float | str, relevance: str = "both", decay: float = 0.99,
        initial_partners_only: bool = False,
    ) -> None:  # fmt: skip
        self.basis = basis
        self.auto = conjunction_tolerance == "auto"
        self.conjunction_tolerance = np.inf if self.auto else float(conjunction_tolerance)
        self.relevance = relevance
        self.variant = variant_code(relevance)
        self.decay = check_decay(decay)
        self.initial_partners_only = bool(initial_partners_only)
        self.candidates = TileSet(basis.atoms)
        self.stats = np.zeros((64, WIDTH))
        #: the growth evidence ``(T, S, Q)`` of every candidate (``conjunction_tolerance="auto"``)
        self.evidence = np.zeros((64, EVIDENCE_WIDTH))
        #: evidence rows per candidate: with ``conjunction_tolerance="auto"`` on a basis shared by every action, one
        #: per action (row ``c * rows_per_candidate + action`` of candidate ``c``), else 1
        self.rows_per_candidate = basis.n_actions if self.auto and not basis.per_action else 1
        #: per owner, the conjunctions added so far
        self.added: dict[int, list[tuple[int, ...]]] = {owner: [] for owner in basis.owners}
        #: ``conjunction_tolerance="auto"``: the rotation's step within its cycle, the cycle's stride, the candidates
        #: walked so far in this cycle and in the whole last cycle (0 before one: the first cycle is one full step)
        self.phase, self.cycle, self.walked, self.walk = 0, 1, 0, 0
        #: ``conjunction_tolerance="auto"``: the watched candidates (-1: an empty slot), their ranks and the rank to
        #: beat (:func:`~sb3_mawb.adaptation.auto.watch`)
        self.watched = -np.ones(WATCHED_CANDIDATES, dtype=np.int64)
        self.ranks = np.zeros(WATCHED_CANDIDATES + 1)
        self._add_initial_candidates()
        #: the owners whose candidates :meth:`TileSet.walk` lays out apart (one: a shared basis)
        self.n_views = basis.n_actions if basis.per_action else 1
        self._arrays: tuple | None = None
        self._walked: tuple | None = None

    def _add_initial_candidates(self) -> None:
        """Every pair of initial atoms on different dimensions, for each owner, in the order of a loop over owners,
        then atoms, then later atoms (the initial atoms are ordered by dimension, so each pair is canonical), except
        those already in the owner's basis, stored in one :meth:`TileSet.add_many`: at most
        ``owners x D (D - 1) / 2 x n^2`` candidates for ``n`` atoms per dimension, counted and bounded by the
        factory before this runs."""
        atoms = np.asarray(self.basis.initial_atoms, dtype=np.int64)
        first, second = np.triu_indices(atoms.shape[0], 1)
        cross = self.basis.atoms.dim[atoms[first]] != self.basis.atoms.dim[atoms[second]]
        pairs = np.stack([atoms[first[cross]], atoms[second[cross]]], axis=1)
        owners = np.repeat(np.asarray(self.basis.owners, dtype=np.int64), pairs.shape[0])
        pairs = np.tile(pairs, (len(self.basis.owners), 1))
        store = self.basis.store
        if np.any(store.length[: store.n] == 2):  # a tensor start on 2 dimensions: the pairs are basis functions
            new = [store.find(o, (a, b)) < 0 for o, a, b in zip(owners.tolist(), *pairs.T.tolist(), strict=True)]
            owners, pairs = owners[new], pairs[new]
        self.candidates.add_many(owners, pairs)
        self.stats = grown(self.stats, self.candidates.n, 0.0)
        self.evidence = grown(self.evidence, self.candidates.n * self.rows_per_candidate, 0.0)

    @property
    def n_candidates(self) -> int:
        """The number of live candidates (over every owner)."""
        return self.candidates.n_alive

    def _add_candidate(self, owner: int, atoms: tuple[int, ...]) -> None:
        """Store a candidate with zero statistics."""
        c = self.candidates.add(owner, atoms)
        per = self.rows_per_candidate
        self.stats = grown(self.stats, c + 1, 0.0)
        self.evidence = grown(self.evidence, (c + 1) * per, 0.0)
        self.stats[c] = 0.0
        self.evidence[c * per : (c + 1) * per] = 0.0
        self._arrays = None

    def packed(self) -> tuple[tuple, tuple]:
        """The arrays and constants :func:`candidate_measures` takes (one tuple each, packed again only after the
        candidates changed or their arrays were reallocated: entering compiled code costs per argument), the
        candidates' anchor lists as one owner's contiguous arrays (:meth:`TileSet.walk`)."""
        c = self.candidates
        walk = c.walk(self.n_views)
        if self._arrays is None or walk is not self._walked:  # a new tuple: some of the walk's arrays are new
            self._walked = walk
            self._arrays = (*walk, c.ints, c.pool, c.floats, self.stats, self.evidence, self.watched, self.ranks)
            self._constants = (self.variant, self.decay, self.auto, self.rows_per_candidate)
        return self._arrays, self._constants

    def step(
        self, s: np.ndarray, query: AtomQuery, idx: np.ndarray, val: np.ndarray, own: np.ndarray, n: int,
        action: int, delta: float,
    ) -> Growth | None:  # fmt: skip
        """Update the relevance of the active candidates of ``action`` (or shared); add at most one conjunction
        (algorithm 5)."""
        if self.basis.spent(1):  # the basis is at its cap: no conjunction can join, the measures would go unused
            return None
        arrays, constants = self.packed()
        best, score, walked = candidate_measures(
            query.arrays, action, delta, *self.step_scalars(delta, n), arrays, constants
        )
        return self.decide(best, score, walked)

    def step_scalars(self, delta: float, n: int) -> tuple[float, float, int, int]:
        """The per-step numbers :func:`candidate_measures` takes besides ``delta``: the centred TD error, the
        confidence of one test (``conjunction_tolerance="auto"``), the rotation's stride and phase. A new cycle
        (phase 0) takes the smallest stride that brings the candidates the last cycle walked to at most
        ``WALK_PER_ACTIVE_FUNCTION * n`` a step (1 in the thesis' mode).

        :param delta: the TD error.
        :param n: the number of functions active at this step.
        """
        if self.auto and self.phase == 0:
            self.cycle = max(1, -(-self.walk // (WALK_PER_ACTIVE_FUNCTION * max(n, 1))))
        return (
            delta - self.basis.error_mean,
            DEFAULT_CONFIDENCE / max(self.candidates.n_alive * self.rows_per_candidate, 1),
            self.cycle,
            self.phase,
        )

    def decide(self, best: int, score: float, walked: int) -> Growth | None:
        """Add the candidate :func:`candidate_measures` returned when it passes the tolerance (or the boundary) and
        fits under the cap; advance the rotation by this step, which walked ``walked`` candidates."""
        if self.auto:
            self.walked += walked
            self.phase += 1
            if self.phase == self.cycle:
                self.phase, self.walk, self.walked = 0, self.walked, 0
        below = not self.auto and score < self.conjunction_tolerance  # auto: only a candidate past the boundary
        if best < 0 or below or not self.basis.can_grow(1):
            return None
        return self.add(best)

    def add(self, candidate: int) -> Growth:
        """Move ``candidate`` into its owner's basis with weight 0 and make the new candidates it implies."""
        b = self.basis
        owner = int(self.candidates.owner[candidate])
        key = self.candidates.atoms_of(candidate)
        self.candidates.remove(candidate)
        gone = (self.watched >= 0) & (self.watched // self.rows_per_candidate == candidate)
        if gone.any():
            self.watched[gone] = -1
            self.ranks[-1] = 0.0
        tile = b.add_tile(owner, key)
        dims = {int(b.atoms.dim[a]) for a in key}
        partners: list[tuple[int, ...]] = [(a,) for a in b.initial_atoms]
        if not self.initial_partners_only:
            partners += self.added[owner]
        for p in partners:
            if any(int(b.atoms.dim[a]) in dims for a in p):
                continue
            new = self.candidates.canonical(key + p)
            if self.candidates.find(owner, new) >= 0 or b.store.find(owner, new) >= 0:
                continue
            self._add_candidate(owner, new)
        self.added[owner].append(key)
        return Growth(added=[tile])

    def get_state(self) -> dict[str, Any]:
        """Candidates, their statistics and the added conjunctions as arrays."""
        state: dict[str, Any] = with_prefix(self.candidates.get_state(), "cand")
        state["stats"] = self.stats[: self.candidates.n].copy()
        state["evidence"] = self.evidence[: self.candidates.n * self.rows_per_candidate].copy()
        order = [(owner, key) for owner, keys in self.added.items() for key in keys]
        state["added_owner"] = np.asarray([owner for owner, _ in order], dtype=np.int64)
        state["added_len"] = np.asarray([len(k) for _, k in order], dtype=np.int64)
        state["added_atoms"] = np.asarray([a for _, k in order for a in k], dtype=np.int64)
        state["rotation"] = np.asarray([self.phase, self.cycle, self.walked, self.walk], dtype=np.int64)
        if self.auto:  # the thesis' tolerance watches nothing: its saved state stays as it was
            state["watched"] = self.watched.copy()
            state["ranks"] = self.ranks.copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        self.candidates.set_state(without_prefix(state, "cand"))
        self.stats = restored(np.asarray(state["stats"]).reshape(-1, WIDTH), np.float64, 64)
        evidence = np.asarray(state["evidence"]).reshape(-1, EVIDENCE_WIDTH)
        per_action_evidence = evidence.shape[0] == self.candidates.n * self.rows_per_candidate
        if not per_action_evidence:  # saved before the evidence was kept per action: it starts afresh (still valid)
            evidence = np.zeros((self.candidates.n * self.rows_per_candidate, EVIDENCE_WIDTH))
        self.evidence = restored(evidence, np.float64, 64)
        atoms = [int(a) for a in np.asarray(state["added_atoms"])]
        self.added = {owner: [] for owner in self.basis.owners}
        pos = 0
        for owner, length in zip(np.asarray(state["added_owner"]), np.asarray(state["added_len"]), strict=True):
            self.added[int(owner)].append(tuple(atoms[pos : pos + int(length)]))
            pos += int(length)
        rotation = (
            [int(v) for v in state["rotation"]] if "rotation" in state else [0, 1, 0, 0]
        )  # saved before the rotation
        self.phase, self.cycle, self.walked, self.walk = rotation
        if "watched" in state and per_action_evidence:  # saved before the watch (or in the thesis' mode): none
            self.watched[:] = np.asarray(state["watched"], dtype=np.int64)
            self.ranks[:] = np.asarray(state["ranks"], dtype=np.float64)
        else:
            self.watched[:], self.ranks[:] = -1, 0.0
        self._arrays = None


#: active candidates whose samples the walk of :func:`candidate_measures` collects before adding them to the evidence
FOUND_CHUNK = 512


@njit(cache=True)
def consider_found(evidence, found, samples, m, floor, confidence, watched, ranks, best, score):  # pragma: no cover
    """:func:`~sb3_mawb.adaptation.auto.consider` the samples ``samples[:m]`` of the evidence rows ``found[:m]`` in
    that order, keeping each row whose rank passes the watch's (:func:`~sb3_mawb.adaptation.auto.watch`); return the
    updated ``(best, score)``.

    The rows are first read in a loop without branches (the sum of their first and last fields into ``samples[1]``,
    which nothing reads): their cache misses then overlap, where the update's branches on each row's count would
    wait for each miss in turn (0.8x the time of the walk's call on the 99-lane car)."""
    for i in range(m):
        e = found[i]
        samples[1, i] = evidence[e, 0] + evidence[e, EVIDENCE_WIDTH - 1]
    for i in range(m):
        e = found[i]
        best, score = consider(evidence, e, samples[0, i], floor, confidence, best, score)
        rank = evidence_rank(evidence, e)
        if rank > ranks[-1]:
            watch(watched, ranks, e, rank)
    return best, score


@njit(cache=True)
def candidate_measures(
    query, action, delta, centred, confidence, stride, phase, arrays, constants
):  # pragma: no cover - compiled
    """Add ``delta * phi`` (``phi`` the normal function, section 5.3) to the relevance of each candidate active at
    the state of ``query`` (``AtomQuery.arrays``) and owned by ``action`` (or shared); return the one with the
    largest ``|rho|``, that ``|rho|`` and the number of candidates walked. With ``auto``, also add ``centred * phi``
    to its growth evidence and return the candidate with the strongest evidence past the boundary and its score
    (``(-1, 0)`` if none); only the lists of the atoms ``a`` with ``(a + phase) % stride == 0`` are walked, and then
    the watched candidates not walked (:func:`~sb3_mawb.adaptation.auto.watch`) that are active and owned.

    The candidates are found as :meth:`TileSet.collect` finds tiles (from each active atom's anchor list, here the
    owner's share of it laid out by :meth:`TileSet.walk`) and measured in that order: the relevance as each is
    found, with no buffer of active candidates, whose number reaches tens of thousands on the 99-lane car; the
    evidence :data:`FOUND_CHUNK` candidates at a time (:func:`consider_found`), since each candidate's evidence
    sits at a scattered row (ids about 200 apart along a list) and a loop that does only those updates keeps many
    of their cache misses in flight at once (0.6-0.7x the time of measuring each as found on the 99-lane car,
    where 98 % of the walked candidates are active). ``arrays`` and ``constants`` are what :meth:`IBFDD.packed`
    returns."""
    mark, value, act, state = query
    starts, counts, _, lengths, rows, values, t_ints, pool, t_floats, stats, evidence, watched, ranks = arrays
    variant, eps, auto, per = constants
    mine = action if per > 1 else 0  # the evidence row of this action within a candidate's rows
    n_heads = lengths.shape[0]
    view = action * n_heads if counts.shape[0] > n_heads else 0  # this owner's lists (:meth:`TileSet.walk`)
    qid = state[0]
    best = -1
    best_abs = -1.0
    best_ev, ev_score = -1, 0.0
    floor = screen_floor(confidence)
    walked = 0
    found = np.empty(FOUND_CHUNK if auto else 0, dtype=np.int64)
    samples = np.empty((2, found.shape[0]))
    m = 0
    for j in range(state[1]):
        a = act[j]
        if a >= n_heads or (a + phase) % stride != 0:
            continue
        walked += lengths[a]
        g = view + a
        for k in range(starts[g] + counts[g] - 1, starts[g] - 1, -1):  # the list's order; owned by ``action`` or shared
            c = rows[k, 0]
            on, v = row_value(rows, k, mark, value, qid)
            if on:
                phi = v * values[k, 1]
                if auto:  # the evidence decides; the relevance (the thesis' measure) is not kept
                    found[m] = c * per + mine
                    samples[0, m] = centred * phi
                    m += 1
                    if m == FOUND_CHUNK:
                        best_ev, ev_score = consider_found(
                            evidence, found, samples, m, floor, confidence, watched, ranks, best_ev, ev_score
                        )
                        m = 0
                else:
                    update_measure(stats, c, 0, delta * phi, eps)
                    r = abs(read_measure(stats[c, 0], stats[c, 1], stats[c, 2], values[k, 0], variant, eps))
                    if r > best_abs:
                        best_abs = r
                        best = c
    best_ev, ev_score = consider_found(
        evidence, found, samples, m, floor, confidence, watched, ranks, best_ev, ev_score
    )  # the last chunk
    if auto and stride > 1:  # with stride 1 every active candidate was walked above
        for w in range(watched.shape[0]):
            e = watched[w]
            if e < 0:
                continue
            c = e // per
            a = t_ints[c, ANCHOR]
            o = t_ints[c, OWNER]
            if not (mark[a] == qid and (a + phase) % stride == 0) and (o < 0 or o == action) and e % per == mine:
                on, v = tile_value(c, t_ints, pool, mark, value, qid)
                if on:
                    x = centred * v * t_floats[c, MSCALE]
                    best_ev, ev_score = consider(evidence, e, x, floor, confidence, best_ev, ev_score)
            watch(watched, ranks, e, evidence_rank(evidence, e))  # its rank now, measured here or above
    if auto:
        return (best_ev // per if best_ev >= 0 else -1), ev_score, walked
    return best, best_abs, walked
