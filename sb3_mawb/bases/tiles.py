"""Tiles: products of atoms with an owner in flat arrays, indexed by an anchor atom, and the active tiles' kernels."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from sb3_mawb.bases.atoms import AtomQuery, AtomTable
from sb3_mawb.bases.growable import bind_rows, grown, restored, restored_rows

#: columns of :class:`TileSet`'s blocks of integer and float fields, as compiled kernels read them
START, LENGTH, ANCHOR, NEXT, PREV, ALIVE, OWNER = range(7)
OMEGA, MSCALE = range(2)


@njit(cache=True)
def tile_value(t, t_ints, pool, a_stamp, a_value, query_id):  # pragma: no cover - compiled
    """Whether every atom of tile ``t`` is active in the query ``query_id``, and then the product of their values
    (in the tile's atom order)."""
    v = 1.0
    start = t_ints[t, START]
    for p in range(start, start + t_ints[t, LENGTH]):
        b = pool[p]
        if a_stamp[b] != query_id:
            return False, 0.0
        v *= a_value[b]
    return True, v


@njit(cache=True)
def row_value(rows, k, a_stamp, a_value, query_id):  # pragma: no cover - compiled
    """:func:`tile_value` of the tile in row ``k`` of :func:`anchor_walk`'s ``rows``: the same test and product."""
    v = 1.0
    for p in range(2, 2 + rows[k, 1]):
        b = rows[k, p]
        if a_stamp[b] != query_id:
            return False, 0.0
        v *= a_value[b]
    return True, v


@njit(cache=True)
def collect_tiles(act, n_act, a_stamp, a_value, query_id, head, t_ints, pool, idx, val, own):  # pragma: no cover
    """Tiles anchored at an active atom whose atoms are all active, with their values (products) and owners; return
    the count (only the first ``len(idx)`` are written). ``t_ints`` is :class:`TileSet`'s block of integer fields."""
    n = 0
    for j in range(n_act):
        a = act[j]
        if a >= head.shape[0]:
            continue
        t = head[a]
        while t >= 0:
            ok, v = tile_value(t, t_ints, pool, a_stamp, a_value, query_id)
            if ok:
                if n < idx.shape[0]:
                    idx[n] = t
                    val[n] = v
                    own[n] = t_ints[t, OWNER]
                n += 1
            t = t_ints[t, NEXT]
    return n


@njit(cache=True)
def reads(owner, view, n_views):  # pragma: no cover - compiled
    """Whether the lists of ``view`` (one of ``n_views`` owners, or every owner when 1) hold a tile of ``owner``."""
    return n_views == 1 or owner < 0 or owner == view


@njit(cache=True)
def place(t, r, t_ints, t_floats, pool, rows, values):  # pragma: no cover - compiled
    """Write tile ``t`` into row ``r`` of :func:`anchor_walk`'s ``rows`` and ``values``."""
    rows[r, 0] = t
    rows[r, 1] = t_ints[t, LENGTH]
    for p in range(t_ints[t, LENGTH]):
        rows[r, 2 + p] = pool[t_ints[t, START] + p]
    values[r, 0] = t_floats[t, OMEGA]
    values[r, 1] = t_floats[t, MSCALE]


@njit(cache=True)
def anchor_walk(t_ints, t_floats, pool, n, n_heads, n_views):  # pragma: no cover - compiled
    """The anchor lists of tiles ``0..n-1`` as segments of contiguous rows, for walking them without chasing
    ``next``: per view ``v`` and anchor atom ``a`` (segment ``g = v * n_heads + a``), rows ``starts[g]`` to
    ``starts[g] + counts[g]`` hold the live tiles anchored at ``a`` that owner ``v`` reads (owner ``v`` or shared;
    every live tile with one view) in increasing id, each ``(id, length, atoms...)`` in ``rows`` (padded with -1)
    and ``(omega, mscale)`` in ``values``, with room for ``rooms[g]`` rows in all (:func:`walk_changes` adds to
    it); ``lengths[a]`` is the whole list's length (every owner). Returns those arrays and the rows used.

    A tile joins its anchor's linked list at the head (:meth:`TileSet.add`, :meth:`TileSet.add_many`) and ids only
    grow, so each list runs in decreasing id: a segment read from its end is the list, in its order."""
    counts = np.zeros(n_views * n_heads, dtype=np.int64)
    lengths = np.zeros(n_heads, dtype=np.int64)
    width = 0
    for t in range(n):
        if t_ints[t, ALIVE]:
            a = t_ints[t, ANCHOR]
            lengths[a] += 1
            width = max(width, t_ints[t, LENGTH])
            for v in range(n_views):
                if reads(t_ints[t, OWNER], v, n_views):
                    counts[v * n_heads + a] += 1
    rooms = counts + counts // 4 + 4  # room for a quarter more
    starts = np.zeros(n_views * n_heads, dtype=np.int64)
    for g in range(1, n_views * n_heads):
        starts[g] = starts[g - 1] + rooms[g - 1]
    used = starts[-1] + rooms[-1]
    rows = -np.ones((used, 3 + width), dtype=np.int64)  # one atom to spare for longer tiles added later
    values = np.zeros((used, 2))
    counts[:] = 0
    for t in range(n):
        if t_ints[t, ALIVE]:
            for v in range(n_views):
                if reads(t_ints[t, OWNER], v, n_views):
                    g = v * n_heads + t_ints[t, ANCHOR]
                    place(t, starts[g] + counts[g], t_ints, t_floats, pool, rows, values)
                    counts[g] += 1
    return (starts, counts, rooms, lengths, rows, values), used


@njit(cache=True)
def walk_changes(
    changes, first, t_ints, t_floats, pool, starts, counts, rooms, lengths, rows, values
):  # pragma: no cover - compiled
    """Apply tiles added (``t``) and removed (``-t - 1``), in the order of ``changes`` from ``first`` on, to the
    segments of :func:`anchor_walk` in place. Returns ``(len(changes), -1)`` when all were applied, else the index of
    the first change not applied and the segment it found full (then moved to more room and resumed), or -1 if the
    tile's anchor or length is beyond the arrays' (then they are built again)."""
    n_heads = lengths.shape[0]
    n_views = counts.shape[0] // n_heads
    for i in range(first, changes.shape[0]):
        change = changes[i]
        t = change if change >= 0 else -change - 1
        a = t_ints[t, ANCHOR]
        owner = t_ints[t, OWNER]
        if a >= n_heads or t_ints[t, LENGTH] > rows.shape[1] - 2:
            return i, -1
        if change >= 0:
            for v in range(n_views):
                g = v * n_heads + a
                if reads(owner, v, n_views) and counts[g] == rooms[g]:
                    return i, g
        lengths[a] += 1 if change >= 0 else -1
        for v in range(n_views):
            if not reads(owner, v, n_views):
                continue
            g = v * n_heads + a
            end = starts[g] + counts[g]
            if change >= 0:  # the largest id so far: the segment's end
                place(t, end, t_ints, t_floats, pool, rows, values)
                counts[g] += 1
            else:
                r = starts[g]
                while rows[r, 0] != t:
                    r += 1
                for q in range(r, end - 1):  # the rows after it move up one, in order
                    rows[q] = rows[q + 1]
                    values[q] = values[q + 1]
                counts[g] -= 1
    return changes.shape[0], -1


class TileSet:
    """Products of atoms (one per dimension, sorted by dimension) with an owner, in flat arrays, indexed by an anchor
    atom.

    Per tile: ``start``/``length`` into the atom ``pool``, ``owner`` (-1: shared by every action; ``a``: in action
    ``a``'s own basis), ``omega`` (``||Omega||``, the product of its atoms' support lengths inside [0, 1],
    docs/ALGORITHMS.md section 3), ``mscale`` (the factor turning its value into the value of the normal function,
    ``prod c / vc`` over its atoms: what the measures of chapter 4 read), ``alive``. Each live tile is listed under
    its *anchor* (its finest-resolution atom) in a doubly linked list (``head`` per atom, ``next``/``prev`` per tile),
    so a state's active tiles are found from its active atoms alone (section 6.3) and insert/remove are O(1). Tile
    identity is ``(owner, *atoms)`` (a dict), so a tile is never stored twice for one owner. Ids are never reused.
    :meth:`walk` gives the same lists as contiguous rows per owner, kept up to date as tiles come and go.

    :param atoms: the atom table the tiles draw from (it may be shared by several tile sets).
    """

    INT_FIELDS = ("start", "length", "anchor", "next", "prev", "alive", "owner")
    FLOAT_FIELDS = ("omega", "mscale")
    start: np.ndarray
    length: np.ndarray
    anchor: np.ndarray
    next: np.ndarray
    prev: np.ndarray
    alive: np.ndarray
    owner: np.ndarray
    omega: np.ndarray
    mscale: np.ndarray
    #: the fields live as the columns of two blocks, ``ints`` ``(capacity, 7)`` and ``floats`` ``(capacity, 2)``
    #: (each field a view): a compiled kernel takes one array for each, and walking the active tiles (or the tens of
    #: thousands of IBFDD candidates of the 99-lane car) reads one cache line of integers per tile, not four

    def __init__(self, atoms: AtomTable) -> None:
        self.atoms = atoms
        self.n = 0
        self.n_alive = 0
        self.ints = np.zeros((16, len(self.INT_FIELDS)), dtype=np.int64)
        self.floats = np.zeros((16, len(self.FLOAT_FIELDS)))
        self._bind()
        self.pool = np.zeros(64, dtype=np.int64)
        self.pool_n = 0
        self.head = -np.ones(16, dtype=np.int64)
        self._keys: dict[tuple[int, ...], int] = {}
        #: :meth:`walk`'s views, arrays, rows used and rows used when last built; the tiles added (``t``) and
        #: removed (``-t - 1``) since it was last asked for
        self._walk: tuple[int, tuple[np.ndarray, ...], int, int] | None = None
        self._changes: list[int] = []

    def _bind(self) -> None:
        """Point every field at its column of its block (again after a block was reallocated)."""
        bind_rows(self, self.ints, self.INT_FIELDS, axis=1)
        bind_rows(self, self.floats, self.FLOAT_FIELDS, axis=1)

    def find(self, owner: int, atoms: tuple[int, ...]) -> int:
        """The id of the live tile of ``owner`` with atoms ``atoms`` (sorted by dimension), or -1."""
        return self._keys.get((int(owner), *atoms), -1)

    def canonical(self, atom_ids: list[int] | tuple[int, ...]) -> tuple[int, ...]:
        """The atoms sorted by dimension; a ValueError if two share a dimension."""
        key = tuple(sorted((int(a) for a in atom_ids), key=lambda a: int(self.atoms.dim[a])))
        dims = [int(self.atoms.dim[a]) for a in key]
        if len(set(dims)) != len(dims):
            raise ValueError(f"A tile has one atom per dimension; atoms {key} repeat a dimension ({dims}).")
        return key

    def atoms_of(self, tile: int) -> tuple[int, ...]:
        """The atom ids of ``tile`` (sorted by dimension)."""
        s = int(self.start[tile])
        return tuple(self.pool[s : s + int(self.length[tile])].tolist())

    def add(self, owner: int, atoms: tuple[int, ...]) -> int:
        """Store the tile of ``owner`` with atoms ``atoms`` (from :meth:`canonical`; must not exist); return its id."""
        key = (int(owner), *atoms)
        if key in self._keys:
            raise ValueError(f"Tile {atoms} of owner {owner} already exists (id {self._keys[key]}).")
        t = self.n
        self.n += 1
        if self.n > self.ints.shape[0]:
            self.ints = grown(self.ints, self.n, 0)
            self.floats = grown(self.floats, self.n, 0)
            self._bind()
        n_atoms = len(atoms)
        if self.pool_n + n_atoms > self.pool.shape[0]:
            self.pool = grown(self.pool, self.pool_n + n_atoms, 0)
        at = self.atoms
        omega = mscale = 1.0
        anchor, finest = -1, (-1, -1)
        for q, a in enumerate(atoms):
            self.pool[self.pool_n + q] = a
            omega *= float(at.length[a])
            mscale *= float(at.c[a] / at.vc[a])
            rank = (int(at.res[a]), int(at.dim[a]))
            if rank > finest:
                anchor, finest = a, rank
        self.start[t], self.length[t], self.owner[t] = self.pool_n, n_atoms, owner
        self.pool_n += n_atoms
        self.omega[t], self.mscale[t], self.anchor[t], self.alive[t] = omega, mscale, anchor, 1
        self._link(t)
        self._keys[key] = t
        self.n_alive += 1
        self._changed([t])
        return t

    def add_many(self, owners: np.ndarray, atoms: np.ndarray) -> np.ndarray:
        """Store many tiles at once, exactly as calling :meth:`add` on each row in order would (the same ids,
        fields, anchor lists and pool), in array operations; return their ids.

        :param owners: ``(n,)`` the owner of each tile.
        :param atoms: ``(n, k)`` each tile's atoms, sorted by dimension (as :meth:`canonical` gives); no row may
            repeat a dimension, an existing tile or another row.
        """
        owners = np.asarray(owners, dtype=np.int64)
        atoms = np.asarray(atoms, dtype=np.int64)
        if atoms.ndim != 2 or atoms.shape[0] != owners.shape[0]:
            raise ValueError(f"add_many takes atoms (n, k) for owners (n,), got {atoms.shape} and {owners.shape}.")
        n, k = atoms.shape
        at = self.atoms
        dims = at.dim[atoms]
        if k > 1 and np.any(dims[:, 1:] <= dims[:, :-1]):
            raise ValueError("add_many takes atoms sorted by dimension, one per dimension (see canonical).")
        keys = list(zip(owners.tolist(), *atoms.T.tolist(), strict=True)) if n else []
        new_keys = dict(zip(keys, range(self.n, self.n + n), strict=True))
        if len(new_keys) < n or not self._keys.keys().isdisjoint(new_keys):
            raise ValueError("add_many was given a tile twice, or a tile that already exists.")
        ids = np.arange(self.n, self.n + n, dtype=np.int64)
        self.ints = grown(self.ints, self.n + n, 0)
        self.floats = grown(self.floats, self.n + n, 0)
        self._bind()
        self.pool = grown(self.pool, self.pool_n + n * k, 0)
        self.pool[self.pool_n : self.pool_n + n * k] = atoms.ravel()
        omega, mscale = np.ones(n), np.ones(n)
        for q in range(k):  # one factor at a time, in the order add multiplies them
            omega *= at.length[atoms[:, q]]
            mscale *= at.c[atoms[:, q]] / at.vc[atoms[:, q]]
        rank = at.res[atoms] * (int(dims.max(initial=0)) + 1) + dims  # add's (resolution, dimension) order
        anchor = atoms[np.arange(n), np.argmax(rank, axis=1)] if k else np.full(n, -1)
        self.start[ids] = self.pool_n + k * np.arange(n)
        self.length[ids], self.owner[ids], self.alive[ids] = k, owners, 1
        self.omega[ids], self.mscale[ids], self.anchor[ids] = omega, mscale, anchor
        self.pool_n += n * k
        while self.head.shape[0] <= anchor.max(initial=-1):  # doubling, as add's one-at-a-time growth does
            self.head = grown(self.head, self.head.shape[0] + 1, -1)
        # each tile goes to the head of its anchor's list: within one anchor, tile i's next is the one added before
        order = np.argsort(anchor, kind="stable")
        sorted_anchor, sorted_ids = anchor[order], ids[order]
        first = np.r_[True, sorted_anchor[1:] != sorted_anchor[:-1]] if n else np.zeros(0, bool)
        last = np.r_[first[1:], True] if n else first
        before = np.r_[-1, sorted_ids[:-1]] if n else sorted_ids
        after = np.r_[sorted_ids[1:], -1] if n else sorted_ids
        old_head = self.head[sorted_anchor]
        self.next[sorted_ids] = np.where(first, old_head, before)
        self.prev[sorted_ids] = np.where(last, -1, after)
        heads = sorted_anchor[first]
        old = old_head[first]
        self.prev[old[old >= 0]] = sorted_ids[first][old >= 0]
        self.head[heads] = sorted_ids[last]
        self.n += n
        self.n_alive += n
        self._keys.update(new_keys)
        self._changed(ids.tolist())
        return ids

    def _link(self, t: int) -> None:
        """Put live tile ``t`` at the head of its anchor's list."""
        anchor = int(self.anchor[t])
        if anchor >= self.head.shape[0]:
            self.head = grown(self.head, anchor + 1, -1)
        first = int(self.head[anchor])
        self.next[t], self.prev[t] = first, -1
        if first >= 0:
            self.prev[first] = t
        self.head[anchor] = t

    def remove(self, t: int) -> None:
        """Delete live tile ``t`` (O(1)); its id is not reused."""
        if not self.alive[t]:
            raise ValueError(f"Tile {t} is not live.")
        prev, nxt = int(self.prev[t]), int(self.next[t])
        if prev >= 0:
            self.next[prev] = nxt
        else:
            self.head[int(self.anchor[t])] = nxt
        if nxt >= 0:
            self.prev[nxt] = prev
        self.alive[t] = 0
        key = (int(self.owner[t]), *self.atoms_of(t))
        del self._keys[key]
        self.n_alive -= 1
        self._changed([-t - 1])

    def _changed(self, changes: list[int]) -> None:
        """Note tiles added (``t``) or removed (``-t - 1``) for :meth:`walk` (once it was asked for); past an eighth
        of the tiles, it is built again instead."""
        if self._walk is not None:
            self._changes += changes
            if len(self._changes) > self.n // 8 + 64:
                self._walk, self._changes = None, []

    def walk(self, n_views: int) -> tuple[np.ndarray, ...]:
        """The anchor lists as :func:`anchor_walk` lays them out for ``n_views`` owners (1: every tile in one view):
        ``(starts, counts, rooms, lengths, rows, values)``, built once and then updated in place as tiles are added
        and removed (:func:`walk_changes`); a full segment moves to the end of the rows with twice the room, and
        the rows are built again once they take twice the room they took when built. Walking a list here visits the
        tiles its linked list does, in its order, reading consecutive rows that hold what a walk needs (atoms,
        ``omega``, ``mscale``): the loads no longer wait on one another (a linked list's next tile is known only
        once the previous one was read) nor scatter over three blocks, which on the 99-lane car's hundreds of
        thousands of candidates is where the walk's time went.

        :param n_views: the owners the lists are split by (each also sees the shared tiles).
        :return: the same tuple until one of its arrays is replaced (the caller packs it again only then).
        """
        if self._walk is not None and self._walk[0] == n_views:
            if not self._changes:
                return self._walk[1]
            self._apply_changes(np.asarray(self._changes, dtype=np.int64))
        if self._walk is None or self._walk[0] != n_views:
            arrays, used = anchor_walk(self.ints, self.floats, self.pool, self.n, self.head.shape[0], n_views)
            self._walk = (n_views, arrays, int(used), int(used))
        self._changes = []
        return self._walk[1]

    def _apply_changes(self, changes: np.ndarray) -> None:
        """Bring :meth:`walk`'s arrays up to date with ``changes`` (or drop them to be built again)."""
        assert self._walk is not None
        n_views, arrays, used, built = self._walk
        starts, counts, rooms, lengths, rows, values = arrays
        done = 0
        while done < changes.shape[0]:
            done, full = walk_changes(changes, done, self.ints, self.floats, self.pool, *arrays)
            if done == changes.shape[0]:
                break
            if full < 0 or used > 2 * built:
                self._walk = None  # a longer tile or a new anchor, or as much space left behind as built: again
                return
            begin, room = starts[full], 2 * rooms[full]
            rows, values = grown(rows, used + room, -1), grown(values, used + room, 0.0)
            rows[used : used + counts[full]] = rows[begin : begin + counts[full]]
            values[used : used + counts[full]] = values[begin : begin + counts[full]]
            starts[full], rooms[full], used = used, room, used + room
            arrays = (starts, counts, rooms, lengths, rows, values)
        self._walk = (n_views, arrays, used, built)

    def collect(self, q: AtomQuery, idx: np.ndarray, val: np.ndarray, own: np.ndarray) -> int:
        """Ids, values and owners of the live tiles whose atoms are all active in ``q``; return the count (which
        may exceed ``len(idx)``: then only ``len(idx)`` were written)."""
        return collect_tiles(
            q.active, q.state[1], q.mark, q.value, q.state[0], self.head, self.ints, self.pool, idx, val, own
        )

    def live_ids(self) -> np.ndarray:
        """The ids of the live tiles."""
        return np.flatnonzero(self.alive[: self.n]).astype(np.int64)

    def get_state(self) -> dict[str, Any]:
        """Tiles, pool and anchor lists as arrays."""
        state: dict[str, Any] = {"n": self.n, "n_alive": self.n_alive, "pool_n": self.pool_n}
        for name in self.INT_FIELDS + self.FLOAT_FIELDS:
            state[name] = getattr(self, name)[: self.n].copy()
        state["pool"] = self.pool[: self.pool_n].copy()
        state["head"] = self.head.copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned and rebuild the identity dictionary."""
        self.n, self.n_alive, self.pool_n = int(state["n"]), int(state["n_alive"]), int(state["pool_n"])
        self.ints = restored_rows(state, self.INT_FIELDS, np.int64, self.n, axis=1)
        self.floats = restored_rows(state, self.FLOAT_FIELDS, np.float64, self.n, axis=1)
        self._bind()
        self.pool = restored(state["pool"], np.int64, self.pool_n)
        self.head = restored(state["head"], np.int64, 1, -1)
        self._keys = {(int(self.owner[t]), *self.atoms_of(t)): t for t in range(self.n) if self.alive[t]}
        self._walk, self._changes = None, []
