"""The growing tile store of adaptive bases: atoms, tiles, the active-function index, split and conjunction."""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any, Protocol

import numpy as np
from numba import njit

from sb3_mawb.bases.atoms import FamilyTable, active_translations, atom_value
from sb3_mawb.bases.base import Basis
from sb3_mawb.wavelets import KIND_BSPLINE, KIND_PERIODIC, Family, bspline_value


class TraceLike(Protocol):
    """What a basis needs of the learner's eligibility traces (``sb3_mawb.sarsa.kernels.TraceStore``)."""

    def ensure_capacity(self, capacity: int) -> None:
        """Make room for ids up to ``capacity - 1``."""

    def drop_function(self, function_id: int) -> None:
        """Forget every trace of one function."""


def _grown(array: np.ndarray, size: int, fill: float | int) -> np.ndarray:
    """``array`` enlarged (capacity doubling) to hold at least ``size`` rows; new rows hold ``fill``."""
    if size <= array.shape[0]:
        return array
    new_len = max(size, 2 * array.shape[0], 16)
    out = np.full((new_len, *array.shape[1:]), fill, dtype=array.dtype)
    out[: array.shape[0]] = array
    return out


def support_length(a: float, b: float, resolution: int, translation: int) -> float:
    """``|[(k + a) / r, (k + b) / r] ∩ [0, 1]|``: the measure of one atom's support inside the unit interval."""
    return max(0.0, min(1.0, (translation + b) / resolution) - max(0.0, (translation + a) / resolution))


class AtomTable:
    """One-dimensional atoms ``c f(r s_d - k)`` with ``r = base_resolution * 2**scale``, in flat arrays.

    Per atom: ``dim``, ``fam``, ``scale``, ``res``, ``k`` (int64) and ``c`` (the normaliser ``sqrt(r) / norm``,
    or 1 for binary features), ``vc`` (the factor of the value the learner sees: ``c`` when values are
    normalised, else 1), ``length`` (``|support ∩ [0, 1]|``, a factor of ``||Omega||``, SPEC section 3).
    Atoms of one (dim, family, resolution) form a *group*: a dense block of atom ids over that resolution's
    translations, so a state finds its active atoms group by group in ``O(support width)`` (SPEC section 12).
    ``stamp`` / ``value`` hold the last query: ``stamp[a] == query id`` marks atom ``a`` nonzero there.

    :param families: the families atoms are drawn from (none periodic).
    :param base_resolutions: per family, the resolution at scale 0.
    :param binary: features take the value 1 where nonzero (IFDD tiles, SPEC section 8).
    :param normalise_values: the learner sees normal (unit L2 norm) atoms; by default it sees ``f(r s - k)``
        itself (a partition of unity for B-splines) and only the measures use the normal atoms (section 5.3).
    """

    INT_FIELDS = ("dim", "fam", "scale", "res", "k", "stamp")
    FLOAT_FIELDS = ("c", "vc", "length", "value")
    GROUP_FIELDS = ("g_dim", "g_fam", "g_res", "g_klo", "g_width", "g_off")

    def __init__(
        self, families: FamilyTable, base_resolutions: list[int], binary: bool = False, normalise_values: bool = False
    ) -> None:
        for fam in families.families:
            if fam.kind == KIND_PERIODIC:
                raise ValueError(
                    f"Adaptive bases need a non-periodic family, got {fam.name!r} variant {fam.variant!r}; "
                    "use variant='full' or 'tailless'."
                )
        self.families = families
        self.base_resolutions = [int(r) for r in base_resolutions]
        self.binary = bool(binary)
        self.normalise_values = bool(normalise_values)
        self.n = 0
        for name in self.INT_FIELDS:
            setattr(self, name, np.zeros(16, dtype=np.int64))
        for name in self.FLOAT_FIELDS:
            setattr(self, name, np.zeros(16))
        self.stamp[:] = -1
        self.n_groups = 0
        for name in self.GROUP_FIELDS:
            setattr(self, name, np.zeros(8, dtype=np.int64))
        self.g_atoms = -np.ones(16, dtype=np.int64)
        self.g_pool_n = 0
        self.query_id = 0
        self.active = np.zeros(16, dtype=np.int64)
        self._groups: dict[tuple[int, int, int], int] = {}
        self._atoms: dict[tuple[int, int, int, int], int] = {}

    def resolution(self, fam: int, scale: int) -> int:
        """``base_resolution * 2**scale`` for family id ``fam``."""
        return self.base_resolutions[fam] * 2**scale

    def exists(self, dim: int, fam: int, scale: int, k: int) -> bool:
        """Whether ``f(r s_d - k)`` meets the open unit interval (only such atoms are ever stored)."""
        ks = self.families.families[fam].translations(self.resolution(fam, scale))
        return bool(ks[0] <= k <= ks[-1])

    def atom(self, dim: int, fam: int, scale: int, k: int) -> int:
        """The id of the atom ``(dim, fam, scale, k)``, created on first use."""
        res = self.resolution(fam, scale)
        key = (dim, fam, res, k)
        a = self._atoms.get(key)
        if a is not None:
            return a
        family = self.families.families[fam]
        g = self._group(dim, fam, res, family)
        off = int(k - self.g_klo[g])
        if not 0 <= off < self.g_width[g]:
            raise ValueError(f"Translation {k} of {family.name} at resolution {res} does not meet (0, 1).")
        a = self.n
        self.n += 1
        for name in self.INT_FIELDS + self.FLOAT_FIELDS:
            setattr(self, name, _grown(getattr(self, name), self.n, -1 if name == "stamp" else 0))
        self.active = _grown(self.active, self.n, 0)
        self.dim[a], self.fam[a], self.scale[a], self.res[a], self.k[a] = dim, fam, scale, res, k
        self.c[a] = 1.0 if self.binary else family.normaliser(res)
        self.vc[a] = self.c[a] if self.normalise_values else 1.0
        self.length[a] = support_length(family.support[0], family.support[1], res, k)
        self.g_atoms[self.g_off[g] + off] = a
        self._atoms[key] = a
        return a

    def _group(self, dim: int, fam: int, res: int, family: Family) -> int:
        """The group of ``(dim, fam, res)``, created (with a dense block over its translations) on first use."""
        key = (dim, fam, res)
        g = self._groups.get(key)
        if g is not None:
            return g
        ks = family.translations(res)
        g = self.n_groups
        self.n_groups += 1
        for name in self.GROUP_FIELDS:
            setattr(self, name, _grown(getattr(self, name), self.n_groups, 0))
        width = int(ks[-1] - ks[0] + 1)
        self.g_dim[g], self.g_fam[g], self.g_res[g] = dim, fam, res
        self.g_klo[g], self.g_width[g], self.g_off[g] = int(ks[0]), width, self.g_pool_n
        self.g_pool_n += width
        self.g_atoms = _grown(self.g_atoms, self.g_pool_n, -1)
        self._groups[key] = g
        return g

    def stamp_state(self, s: np.ndarray) -> int:
        """Mark the atoms nonzero at the scaled state ``s`` (new query id); return how many there are."""
        self.query_id += 1
        f = self.families
        return _stamp_atoms(
            s, f.ints, f.floats, f.tables, f.lengths, self.g_dim, self.g_fam, self.g_res, self.g_klo, self.g_width,
            self.g_off, self.g_atoms, self.n_groups, self.vc, self.stamp, self.value, self.query_id, self.active,
        )  # fmt: skip

    def key_of(self, a: int) -> tuple[int, int, int, int]:
        """``(dim, fam, scale, k)`` of atom ``a``."""
        return int(self.dim[a]), int(self.fam[a]), int(self.scale[a]), int(self.k[a])

    def get_state(self) -> dict[str, Any]:
        """The atoms and groups as arrays (:meth:`set_state` restores them)."""
        state: dict[str, Any] = {"n": self.n, "n_groups": self.n_groups, "g_pool_n": self.g_pool_n}
        for name in ("dim", "fam", "scale", "res", "k", "c", "vc", "length"):
            state[name] = getattr(self, name)[: self.n].copy()
        for name in self.GROUP_FIELDS:
            state[name] = getattr(self, name)[: self.n_groups].copy()
        state["g_atoms"] = self.g_atoms[: self.g_pool_n].copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned and rebuild the lookup dictionaries."""
        self.n, self.n_groups, self.g_pool_n = int(state["n"]), int(state["n_groups"]), int(state["g_pool_n"])
        for name in ("dim", "fam", "scale", "res", "k", "c", "vc", "length"):
            arr = np.asarray(state[name])
            setattr(self, name, _grown(arr.astype(getattr(self, name).dtype).copy(), max(self.n, 1), 0))
        self.stamp = -np.ones(self.dim.shape[0], dtype=np.int64)
        self.value = np.zeros(self.dim.shape[0])
        self.active = np.zeros(self.dim.shape[0], dtype=np.int64)
        for name in self.GROUP_FIELDS:
            setattr(self, name, _grown(np.asarray(state[name], dtype=np.int64).copy(), max(self.n_groups, 1), 0))
        self.g_atoms = _grown(np.asarray(state["g_atoms"], dtype=np.int64).copy(), max(self.g_pool_n, 1), -1)
        self._groups = {(int(self.g_dim[g]), int(self.g_fam[g]), int(self.g_res[g])): g for g in range(self.n_groups)}
        self._atoms = {(int(self.dim[a]), int(self.fam[a]), int(self.res[a]), int(self.k[a])): a for a in range(self.n)}


@njit(cache=True)
def _stamp_atoms(
    s, fam_ints, fam_floats, fam_tables, fam_lengths, g_dim, g_fam, g_res, g_klo, g_width, g_off, g_atoms,
    n_groups, a_vc, a_stamp, a_value, query_id, out,
):  # pragma: no cover - compiled  # fmt: skip
    m = 0
    for g in range(n_groups):
        fam = g_fam[g]
        u0 = g_res[g] * s[g_dim[g]]
        k_first, k_last = active_translations(fam_ints, fam_floats, fam, u0)
        k_lo = g_klo[g]
        k_first = max(k_first, k_lo)
        k_last = min(k_last, k_lo + g_width[g] - 1)
        spline = fam_ints[fam, 0] == KIND_BSPLINE  # direct B-spline calls are ~4x cheaper than atom_value's
        order = fam_ints[fam, 1]
        for k in range(k_first, k_last + 1):
            a = g_atoms[g_off[g] + k - k_lo]
            if a < 0:
                continue
            if spline:
                v = bspline_value(order, u0 - k)
            else:
                v = atom_value(fam_ints, fam_floats, fam_tables, fam_lengths, fam, u0 - k)
            if v != 0.0:
                a_stamp[a] = query_id
                a_value[a] = a_vc[a] * v
                out[m] = a
                m += 1
    return m


@njit(cache=True)
def _collect_tiles(
    act, n_act, a_stamp, a_value, query_id, head, t_next, t_start, t_len, pool, idx, val
):  # pragma: no cover - compiled
    """Tiles anchored at an active atom whose atoms are all active, with their values (products)."""
    n = 0
    for j in range(n_act):
        a = act[j]
        if a >= head.shape[0]:
            continue
        t = head[a]
        while t >= 0:
            v = 1.0
            ok = True
            for p in range(t_start[t], t_start[t] + t_len[t]):
                b = pool[p]
                if a_stamp[b] != query_id:
                    ok = False
                    break
                v *= a_value[b]
            if ok:
                if n < idx.shape[0]:
                    idx[n] = t
                    val[n] = v
                n += 1
            t = t_next[t]
    return n


class TileSet:
    """Products of atoms (one per dimension, sorted by dimension) in flat arrays, indexed by an anchor atom.

    Per tile: ``start``/``length`` into the atom ``pool``, ``omega`` (``||Omega||``, the product of its atoms'
    support lengths inside [0, 1], SPEC section 3), ``mscale`` (the factor turning its value into the value of
    the normal function, ``prod c / vc`` over its atoms: what the measures of chapter 4 read), ``alive``. Each
    live tile is listed under its *anchor* (its finest-resolution atom) in a doubly linked list (``head`` per
    atom, ``next``/``prev`` per tile), so a state's active tiles are found from its active atoms alone (SPEC
    section 12) and insert/remove are O(1). Tile identity is the tuple of atom ids (a dict), so a tile is never
    stored twice. Ids are never reused.

    :param atoms: the atom table the tiles draw from (it may be shared by several tile sets).
    """

    INT_FIELDS = ("start", "length", "anchor", "next", "prev", "alive")

    def __init__(self, atoms: AtomTable) -> None:
        self.atoms = atoms
        self.n = 0
        self.n_alive = 0
        for name in self.INT_FIELDS:
            setattr(self, name, np.zeros(16, dtype=np.int64))
        self.omega = np.zeros(16)
        self.mscale = np.zeros(16)
        self.pool = np.zeros(64, dtype=np.int64)
        self.pool_n = 0
        self.head = -np.ones(16, dtype=np.int64)
        self._keys: dict[tuple[int, ...], int] = {}

    def find(self, key: tuple[int, ...]) -> int:
        """The id of the live tile with atoms ``key`` (sorted by dimension), or -1."""
        return self._keys.get(key, -1)

    def __contains__(self, key: tuple[int, ...]) -> bool:
        return key in self._keys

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
        return tuple(int(a) for a in self.pool[s : s + int(self.length[tile])])

    def add(self, key: tuple[int, ...]) -> int:
        """Store the tile with atoms ``key`` (from :meth:`canonical`; must not exist); return its id."""
        if key in self._keys:
            raise ValueError(f"Tile {key} already exists (id {self._keys[key]}).")
        t = self.n
        self.n += 1
        for name in self.INT_FIELDS:
            setattr(self, name, _grown(getattr(self, name), self.n, 0))
        self.omega = _grown(self.omega, self.n, 0.0)
        self.mscale = _grown(self.mscale, self.n, 0.0)
        self.pool = _grown(self.pool, self.pool_n + len(key), 0)
        self.pool[self.pool_n : self.pool_n + len(key)] = key
        self.start[t], self.length[t] = self.pool_n, len(key)
        self.pool_n += len(key)
        self.omega[t] = math.prod(float(self.atoms.length[a]) for a in key)
        self.mscale[t] = math.prod(float(self.atoms.c[a] / self.atoms.vc[a]) for a in key)
        anchor = max(key, key=lambda a: (int(self.atoms.res[a]), int(self.atoms.dim[a])))
        self.anchor[t] = anchor
        self.alive[t] = 1
        self._link(t)
        self._keys[key] = t
        self.n_alive += 1
        return t

    def _link(self, t: int) -> None:
        """Put live tile ``t`` at the head of its anchor's list."""
        anchor = int(self.anchor[t])
        self.head = _grown(self.head, anchor + 1, -1)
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
        del self._keys[self.atoms_of(t)]
        self.n_alive -= 1

    def collect(self, n_act: int, idx: np.ndarray, val: np.ndarray) -> int:
        """Ids and values of the live tiles whose atoms are all active in the atoms' last query; return the count
        (which may exceed ``len(idx)``: then only ``len(idx)`` were written)."""
        at = self.atoms
        return _collect_tiles(
            at.active, n_act, at.stamp, at.value, at.query_id, self.head, self.next, self.start, self.length,
            self.pool, idx, val,
        )  # fmt: skip

    def live_ids(self) -> np.ndarray:
        """The ids of the live tiles."""
        return np.flatnonzero(self.alive[: self.n]).astype(np.int64)

    def get_state(self) -> dict[str, Any]:
        """Tiles, pool and anchor lists as arrays."""
        state: dict[str, Any] = {"n": self.n, "n_alive": self.n_alive, "pool_n": self.pool_n}
        for name in (*self.INT_FIELDS, "omega", "mscale"):
            state[name] = getattr(self, name)[: self.n].copy()
        state["pool"] = self.pool[: self.pool_n].copy()
        state["head"] = self.head.copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned and rebuild the identity dictionary."""
        self.n, self.n_alive, self.pool_n = int(state["n"]), int(state["n_alive"]), int(state["pool_n"])
        for name in self.INT_FIELDS:
            setattr(self, name, _grown(np.asarray(state[name], dtype=np.int64).copy(), max(self.n, 1), 0))
        self.omega = _grown(np.asarray(state["omega"], dtype=np.float64).copy(), max(self.n, 1), 0.0)
        self.mscale = _grown(np.asarray(state["mscale"], dtype=np.float64).copy(), max(self.n, 1), 0.0)
        self.pool = _grown(np.asarray(state["pool"], dtype=np.int64).copy(), max(self.pool_n, 1), 0)
        self.head = np.asarray(state["head"], dtype=np.int64).copy()
        self._keys = {self.atoms_of(t): t for t in range(self.n) if self.alive[t]}


class GrowingBasis(Basis):
    """A basis of tiles that grows by splits (chapter 5) and conjunctions (chapter 6); the store for the rules.

    Starts from the D one-dimensional atom sets at ``scale`` (SPEC section 3: ``D * (2^j + n)`` tiles), or from
    the full tensor product at ``scale`` (``initial="tensor"``: AWR refines the fixed basis, section 5.4).

    The learner sees ``f(r s - k)`` products (for B-splines a partition of unity) and the measures see the normal
    functions: "for the purposes of computing the relevance, the functions concerned are assumed to be normal ...
    but this requirement need not carry over to the value function itself" (section 5.3), as the author's code
    does. Normal values in Q (``normalise_values=True``, SPEC section 2's literal reading) make a fine tile's
    value grow as ``2^(j/2)`` per dimension; with the single alpha of alpha bounds that starves every coarser
    function of step size, and MAWB on MountainCar-v0 then diverges. Ids live
    in ``[0, capacity)``; removed ids keep zero weights. ``max_active`` is ``capacity`` (a safe bound on the
    number of functions active at one state). ``max_basis_size`` caps :attr:`n_basis`: reaching it stops growth
    with one warning.

    :param n_dims: the number of state dimensions D.
    :param family: the one-dimensional family (non-periodic).
    :param scale: the initial scale j.
    :param base_resolution: resolution at scale 0 (default the family's; IFDD uses ``n_tiles``).
    :param binary: features are 1 where nonzero (IFDD).
    :param max_basis_size: the most functions the basis may hold (None: no cap).
    :param max_scale: the finest scale a split may reach (7 in the author's code).
    :param initial: ``"atoms"`` (the D one-dimensional sets) or ``"tensor"`` (the full tensor product).
    :param normalise_values: give the learner normal functions (see above).
    """

    adaptive = True

    def __init__(
        self,
        n_dims: int,
        family: Family,
        scale: int,
        base_resolution: int | None = None,
        binary: bool = False,
        max_basis_size: int | None = None,
        max_scale: int = 7,
        initial: str = "atoms",
        normalise_values: bool = False,
    ) -> None:
        if initial not in ("atoms", "tensor"):
            raise ValueError(f"initial must be 'atoms' or 'tensor', got {initial!r}.")
        if scale < 0 or max_scale < scale:
            raise ValueError(f"Need 0 <= scale <= max_scale, got scale={scale}, max_scale={max_scale}.")
        if max_basis_size is not None and max_basis_size < 1:
            raise ValueError(f"max_basis_size must be a positive integer or None, got {max_basis_size}.")
        self.n_dims = int(n_dims)
        self.family = family
        self.scale = int(scale)
        self.max_scale = int(max_scale)
        self.max_basis_size = max_basis_size
        self.family_table = FamilyTable([family])
        base = family.base_resolution if base_resolution is None else int(base_resolution)
        self.atoms = AtomTable(self.family_table, [base], binary, normalise_values)
        self.store = TileSet(self.atoms)
        self.initial_atoms: list[int] = []
        per_dim = []
        for d in range(self.n_dims):
            ks = family.translations(self.atoms.resolution(0, self.scale))
            atoms_d = [self.atoms.atom(d, 0, self.scale, int(k)) for k in ks]
            self.initial_atoms.extend(atoms_d)
            per_dim.append(atoms_d)
        if initial == "atoms":
            for a in self.initial_atoms:
                self.store.add((a,))
        else:
            for key in itertools.product(*per_dim):
                self.store.add(key)
        self.adapting = True
        self.version = 0
        self.n_splits = 0
        self.n_conjunctions = 0
        self.full_warned = False
        self._capacity = max(1024, 2 * self.store.n)
        self._shrink = np.ones(self._capacity)

    @property
    def n_basis(self) -> int:
        """The number of live basis functions."""
        return self.store.n_alive

    @property
    def capacity(self) -> int:
        """The number of weight rows (ids ever issued fit below it)."""
        return self._capacity

    @property
    def max_active(self) -> int:
        """An upper bound on the functions active at one state (the capacity)."""
        return self._capacity

    @property
    def n_candidates(self) -> int:
        """The number of candidate functions (0 for splits only)."""
        return 0

    @property
    def shrink(self) -> np.ndarray:
        """Ones (wavelets take the plain step size, SPEC section 5)."""
        return self._shrink

    def function_ids(self) -> np.ndarray:
        """The live ids."""
        return self.store.live_ids()

    def active_into(self, s: np.ndarray, idx: np.ndarray, val: np.ndarray) -> int:
        """Ids and values of the live tiles nonzero at ``s`` (see :class:`Basis`), from the active index."""
        n_act = self.atoms.stamp_state(s)
        n = self.store.collect(n_act, idx, val)
        if n > idx.shape[0]:
            raise RuntimeError(
                f"{n} functions are active but the buffer holds {idx.shape[0]}; size buffers by basis.max_active "
                f"({self.max_active}) after the basis grows."
            )
        return n

    def tiles(self) -> dict[str, np.ndarray]:
        """What each live function covers, in the order of :meth:`function_ids` (see :meth:`Basis.tiles`): ``lo``,
        ``hi`` ``(n_basis, D)`` (support inside the cube; the whole interval along dimensions it does not depend
        on), ``scale`` (its finest scale) and ``n_factors`` (the number of dimensions it depends on)."""
        ids = self.function_ids()
        lo, hi = np.zeros((len(ids), self.n_dims)), np.ones((len(ids), self.n_dims))
        scale = np.zeros(len(ids), dtype=np.int64)
        n_factors = np.zeros(len(ids), dtype=np.int64)
        a_sup, b_sup = self.family.support
        for row, t in enumerate(ids):
            key = self.store.atoms_of(int(t))
            n_factors[row] = len(key)
            for a in key:
                d, r, k = int(self.atoms.dim[a]), int(self.atoms.res[a]), int(self.atoms.k[a])
                lo[row, d], hi[row, d] = max(0.0, (k + a_sup) / r), min(1.0, (k + b_sup) / r)
                scale[row] = max(scale[row], int(self.atoms.scale[a]))
        return {"lo": lo, "hi": hi, "scale": scale, "n_factors": n_factors}

    def can_grow(self, n_new: int) -> bool:
        """Whether ``n_new`` more functions fit under ``max_basis_size``; warns once when they do not."""
        if self.max_basis_size is None or self.n_basis + n_new <= self.max_basis_size:
            return True
        if not self.full_warned:
            warnings.warn(
                f"The adaptive basis reached max_basis_size={self.max_basis_size} ({self.n_basis} functions); "
                "it stops growing and keeps learning its weights. Raise max_basis_size to let it grow further.",
                RuntimeWarning,
                stacklevel=3,
            )
            self.full_warned = True
        return False

    def reserve(self, weights: np.ndarray, traces: TraceLike | None) -> np.ndarray:
        """Grow the capacity (doubling) so every issued id has a weight row; return the (maybe new) weights."""
        if self.store.n > self._capacity:
            while self._capacity < self.store.n:
                self._capacity *= 2
            self._shrink = np.ones(self._capacity)
            self.on_capacity(self._capacity)
        if weights.shape[0] < self._capacity:
            new = np.zeros((self._capacity, weights.shape[1]))
            new[: weights.shape[0]] = weights
            weights = new
            if traces is not None:
                traces.ensure_capacity(self._capacity)
        return weights

    def on_capacity(self, capacity: int) -> None:
        """Hook for subclasses keeping per-id arrays: the capacity became ``capacity``."""

    def on_new_tile(self, tile: int, parent: int, slot: int, t: int) -> None:
        """Hook: ``tile`` was added, as child ``t`` of ``parent`` in ``slot`` (``parent = -1`` for a conjunction)."""

    def add_tile(
        self, key: tuple[int, ...], weight: np.ndarray, weights: np.ndarray, traces: TraceLike | None
    ) -> tuple[np.ndarray, int]:
        """Add the tile with atoms ``key`` and weight row ``weight`` (a conjunction, chapter 6); zero traces.

        :return: the (maybe reallocated) weights and the new id.
        """
        t = self.store.add(key)
        weights = self.reserve(weights, traces)
        weights[t] = weight
        self.version += 1
        self.on_new_tile(t, -1, -1, -1)
        return weights, t

    def children(self, tile: int, slot: int) -> list[tuple[int, tuple[int, ...], float]]:
        """The children of ``tile`` split in the dimension of atom ``slot`` (eq. 5.1): ``(t, key, factor)`` with
        ``factor = h_t`` (``h_t c_j / c_{j+1}`` when values are normalised), only children that meet the unit cube
        (the rest vanish on it)."""
        key = self.store.atoms_of(tile)
        a = key[slot]
        dim, fam, scale, k = self.atoms.key_of(a)
        mask = self.family.mask
        if mask is None:
            raise ValueError(f"{self.family.name} has no two-scale relation; tiles of it cannot be split.")
        ratio = 1.0 / math.sqrt(2.0) if self.atoms.normalise_values and not self.atoms.binary else 1.0
        out = []
        for t, h in enumerate(mask):
            kc = 2 * k + t
            if not self.atoms.exists(dim, fam, scale + 1, kc):
                continue
            child = self.atoms.atom(dim, fam, scale + 1, kc)
            out.append((t, key[:slot] + (child,) + key[slot + 1 :], float(h) * ratio))
        return out

    def split(self, tile: int, slot: int, weights: np.ndarray, traces: TraceLike | None) -> np.ndarray:
        """Replace ``tile`` by its children in the dimension of its atom ``slot`` (SPEC section 7, eq. 5.1).

        Each child gets ``w_parent h_t`` (``w_parent h_t c_j / c_{j+1}`` with normalised values; Q is unchanged
        on the cube); a child already in the basis
        receives that increment instead of being added again; new children start with zero traces. The parent's
        weights are zeroed and its traces dropped.

        :return: the (maybe reallocated) weights.
        """
        parent_w = weights[tile].copy()
        for t, key, factor in self.children(tile, slot):
            existing = self.store.find(key)
            if existing >= 0:
                weights[existing] += factor * parent_w
                continue
            c = self.store.add(key)
            weights = self.reserve(weights, traces)
            weights[c] = factor * parent_w
            self.on_new_tile(c, tile, slot, t)
        weights[tile] = 0.0
        if traces is not None:
            traces.drop_function(tile)
        self.store.remove(tile)
        self.n_splits += 1
        self.version += 1
        return weights

    def get_state(self) -> dict[str, Any]:
        """Atoms, tiles, counters (and subclasses' statistics) as arrays and numbers."""
        state: dict[str, Any] = {f"atoms.{k}": v for k, v in self.atoms.get_state().items()}
        state.update({f"store.{k}": v for k, v in self.store.get_state().items()})
        state.update(
            version=self.version, n_splits=self.n_splits, n_conjunctions=self.n_conjunctions,
            capacity=self._capacity, adapting=int(self.adapting), full_warned=int(self.full_warned),
            initial_atoms=np.asarray(self.initial_atoms, dtype=np.int64),
        )  # fmt: skip
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned (the basis must be built from the same keywords)."""
        self.atoms.set_state({k[6:]: v for k, v in state.items() if k.startswith("atoms.")})
        self.store.set_state({k[6:]: v for k, v in state.items() if k.startswith("store.")})
        self.version = int(state["version"])
        self.n_splits = int(state["n_splits"])
        self.n_conjunctions = int(state["n_conjunctions"])
        self._capacity = int(state["capacity"])
        self._shrink = np.ones(self._capacity)
        self.adapting = bool(int(state["adapting"]))
        self.full_warned = bool(int(state["full_warned"]))
        self.initial_atoms = [int(a) for a in np.asarray(state["initial_atoms"])]
        self.on_capacity(self._capacity)
