"""One-dimensional atoms ``c * f(r * (x + shift) - k)`` in flat arrays: families, the atom table, one state's atoms."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from sb3_mawb.bases.growable import bind_rows, grown, restored, restored_rows
from sb3_mawb.wavelets import (
    KIND_BSPLINE,
    KIND_PERIODIC,
    Family,
    bspline_value,
    periodic_value,
    table_value,
)

#: rows of :class:`AtomTable`'s integer and float blocks, as compiled kernels read them
A_DIM, A_FAM, A_SCALE, A_RES, A_K = range(5)
A_C, A_VC, A_LENGTH = range(3)


class FamilyTable:
    """The families a basis uses, as arrays a numba kernel can read.

    ``ints[f] = (kind, order)``, ``floats[f] = (support_lo, support_hi, norm, period)``, ``tables[f, :lengths[f]]``
    the family's samples (section 3.2.4 families, docs/ALGORITHMS.md section 2).
    """

    def __init__(self, families: list[Family]) -> None:
        self.families = list(families)
        n = len(self.families)
        width = max([1] + [len(f.table) for f in self.families])
        self.ints = np.zeros((n, 2), dtype=np.int64)
        self.floats = np.zeros((n, 4), dtype=np.float64)
        self.tables = np.zeros((n, width), dtype=np.float64)
        self.lengths = np.zeros(n, dtype=np.int64)
        for i, fam in enumerate(self.families):
            self.ints[i] = (fam.kind, fam.order)
            period = float(fam.support[1]) if fam.kind == KIND_PERIODIC else 0.0
            self.floats[i] = (fam.support[0], fam.support[1], fam.norm, period)
            self.tables[i, : len(fam.table)] = fam.table
            self.lengths[i] = len(fam.table)

    def index(self, family: Family) -> int:
        """The id of ``family`` in this table."""
        return self.families.index(family)


@njit(cache=True)
def atom_value(
    fam_ints: np.ndarray,
    fam_floats: np.ndarray,
    fam_tables: np.ndarray,
    fam_lengths: np.ndarray,
    fam: int,
    u: float,
) -> float:
    """Unnormalised ``f(u)`` of family ``fam``; the caller passes ``u = r * (x + shift) - k``.

    The per-step kernels (tensor and adaptive active sets, AWR) hoist ``kind == KIND_BSPLINE`` and the order out
    of their loops and call ``bspline_value`` directly, falling back to this function for tabulated families.
    Measured on the AWR kernel at 26 active functions: 10.8 us through this function, 4.2 us through an inlined
    wrapper that takes the branch, 2.7 us with the branch written in the kernel; so the branch stays there.
    """
    kind = fam_ints[fam, 0]
    if kind == KIND_BSPLINE:
        return bspline_value(fam_ints[fam, 1], u)
    n = fam_lengths[fam]
    if kind == KIND_PERIODIC:
        return periodic_value(fam_tables[fam, :n], fam_floats[fam, 3], u)
    return table_value(fam_tables[fam, :n], fam_floats[fam, 0], fam_floats[fam, 1], u)


@njit(cache=True)
def active_translations(fam_ints: np.ndarray, fam_floats: np.ndarray, fam: int, u0: float) -> tuple[int, int]:
    """Inclusive range ``(k_first, k_last)`` of translations whose atom can be nonzero at ``u0 = r * (x + shift)``.

    For support ``[a, b]``, ``f(u0 - k) != 0`` needs ``a < u0 - k < b`` (section 6.3: ``floor(2^j s) - n ...
    floor(2^j s)`` for order-n B-splines). Periodic families are nonzero for every translation: the caller
    iterates over all of them.
    """
    a = fam_floats[fam, 0]
    b = fam_floats[fam, 1]
    return int(math.floor(u0 - b)) + 1, int(math.floor(u0 - a))


def support_length(a: float, b: float, resolution: int, translation: int) -> float:
    """``|[(k + a) / r, (k + b) / r] ∩ [0, 1]|``: the measure of one atom's support inside the unit interval."""
    return max(0.0, min(1.0, (translation + b) / resolution) - max(0.0, (translation + a) / resolution))


class AtomTable:
    """One-dimensional atoms ``c f(r s_d - k)`` with ``r = base_resolution * 2**scale``, in flat arrays.

    Per atom: ``dim``, ``fam``, ``scale``, ``res``, ``k`` (int64) and ``c`` (the normaliser ``sqrt(r) / norm``,
    or 1 for binary features), ``vc`` (the factor of the value the learner sees: ``c`` when values are
    normalised, else 1), ``length`` (``|support ∩ [0, 1]|``, a factor of ``||Omega||``, docs/ALGORITHMS.md
    section 3). Atoms of one (dim, family, resolution) form a *group*: a dense block of atom ids over that
    resolution's translations, so a state finds its active atoms group by group in ``O(support width)`` (section
    6.3). The atoms active at a state are written into a caller-owned :class:`AtomQuery`, never kept here.

    :param families: the families atoms are drawn from (none periodic).
    :param base_resolutions: per family, the resolution at scale 0.
    :param binary: features take the value 1 where nonzero (IFDD tiles, docs/ALGORITHMS.md section 8).
    :param normalise_values: the learner sees normal (unit L2 norm) atoms; by default it sees ``f(r s - k)``
        itself (a partition of unity for B-splines) and only the measures use the normal atoms (section 5.3).
    """

    INT_FIELDS = ("dim", "fam", "scale", "res", "k")
    FLOAT_FIELDS = ("c", "vc", "length")
    GROUP_FIELDS = ("g_dim", "g_fam", "g_res", "g_klo", "g_width", "g_off")
    dim: np.ndarray
    fam: np.ndarray
    scale: np.ndarray
    res: np.ndarray
    k: np.ndarray
    c: np.ndarray
    vc: np.ndarray
    length: np.ndarray
    g_dim: np.ndarray
    g_fam: np.ndarray
    g_res: np.ndarray
    g_klo: np.ndarray
    g_width: np.ndarray
    g_off: np.ndarray
    #: the fields live as the rows of three blocks (``ints``, ``floats``, ``groups``; each field a contiguous view),
    #: so that a compiled kernel takes one array for each block: entering compiled code costs per array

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
        self.ints = np.zeros((len(self.INT_FIELDS), 16), dtype=np.int64)
        self.floats = np.zeros((len(self.FLOAT_FIELDS), 16))
        self.n_groups = 0
        self.groups = np.zeros((len(self.GROUP_FIELDS), 8), dtype=np.int64)
        self._bind()
        self.g_atoms = -np.ones(16, dtype=np.int64)
        self.g_pool_n = 0
        self._groups: dict[tuple[int, int, int], int] = {}
        self._atoms: dict[tuple[int, int, int, int], int] = {}
        self._ranges: dict[tuple[int, int], tuple[int, int]] = {}

    def _bind(self) -> None:
        """Point every field at its row of its block (again after a block was reallocated)."""
        bind_rows(self, self.ints, self.INT_FIELDS)
        bind_rows(self, self.floats, self.FLOAT_FIELDS)
        bind_rows(self, self.groups, self.GROUP_FIELDS)

    def resolution(self, fam: int, scale: int) -> int:
        """``base_resolution * 2**scale`` for family id ``fam``."""
        return self.base_resolutions[fam] * 2**scale

    def exists(self, dim: int, fam: int, scale: int, k: int) -> bool:
        """Whether ``f(r s_d - k)`` meets the open unit interval (only such atoms are ever stored)."""
        lo, hi = self._translation_range(fam, scale)
        return lo <= k <= hi

    def _translation_range(self, fam: int, scale: int) -> tuple[int, int]:
        """The first and last translation of family ``fam`` at ``scale`` that meet (0, 1) (computed once)."""
        bounds = self._ranges.get((fam, scale))
        if bounds is None:
            ks = self.families.families[fam].translations(self.resolution(fam, scale))
            bounds = self._ranges[(fam, scale)] = (int(ks[0]), int(ks[-1]))
        return bounds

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
        if self.n > self.ints.shape[1]:
            self.ints = grown(self.ints, self.n, 0, axis=-1)
            self.floats = grown(self.floats, self.n, 0, axis=-1)
            self._bind()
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
        if self.n_groups > self.groups.shape[1]:
            self.groups = grown(self.groups, self.n_groups, 0, axis=-1)
            self._bind()
        width = int(ks[-1] - ks[0] + 1)
        self.g_dim[g], self.g_fam[g], self.g_res[g] = dim, fam, res
        self.g_klo[g], self.g_width[g], self.g_off[g] = int(ks[0]), width, self.g_pool_n
        self.g_pool_n += width
        self.g_atoms = grown(self.g_atoms, self.g_pool_n, -1)
        self._groups[key] = g
        return g

    def query(self, s: np.ndarray, q: AtomQuery) -> int:
        """Write the atoms nonzero at the scaled state ``s`` into ``q``; return how many there are."""
        q.ensure(self.n)
        q.state[0] += 1
        f = self.families
        q.state[1] = stamp_atoms(
            s, f.ints, f.floats, f.tables, f.lengths, self.groups, self.g_atoms, self.n_groups, self.floats, q.mark,
            q.value, q.state[0], q.active,
        )  # fmt: skip
        return q.n

    def key_of(self, a: int) -> tuple[int, int, int, int]:
        """``(dim, fam, scale, k)`` of atom ``a``."""
        return int(self.dim[a]), int(self.fam[a]), int(self.scale[a]), int(self.k[a])

    def get_state(self) -> dict[str, Any]:
        """The atoms and groups as arrays (:meth:`set_state` restores them)."""
        state: dict[str, Any] = {"n": self.n, "n_groups": self.n_groups, "g_pool_n": self.g_pool_n}
        for name in self.INT_FIELDS + self.FLOAT_FIELDS:
            state[name] = getattr(self, name)[: self.n].copy()
        for name in self.GROUP_FIELDS:
            state[name] = getattr(self, name)[: self.n_groups].copy()
        state["g_atoms"] = self.g_atoms[: self.g_pool_n].copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned and rebuild the lookup dictionaries."""
        self.n, self.n_groups, self.g_pool_n = int(state["n"]), int(state["n_groups"]), int(state["g_pool_n"])
        self.ints = restored_rows(state, self.INT_FIELDS, np.int64, self.n)
        self.floats = restored_rows(state, self.FLOAT_FIELDS, np.float64, self.n)
        self.groups = restored_rows(state, self.GROUP_FIELDS, np.int64, self.n_groups)
        self._bind()
        self.g_atoms = restored(state["g_atoms"], np.int64, self.g_pool_n, -1)
        self._groups = {(int(self.g_dim[g]), int(self.g_fam[g]), int(self.g_res[g])): g for g in range(self.n_groups)}
        self._atoms = {(int(self.dim[a]), int(self.fam[a]), int(self.res[a]), int(self.k[a])): a for a in range(self.n)}


class AtomQuery:
    """The atoms nonzero at one state, in buffers the caller owns (one per state it holds, e.g. s and s').

    ``mark[a] == qid`` marks atom ``a`` nonzero, with its value (as the learner sees it) in ``value[a]``;
    ``active[:n]`` lists them. A new query bumps ``qid`` instead of clearing ``mark``. ``qid`` and ``n`` live in
    the array ``state`` so that compiled kernels can write them. Everything lives in two arenas, :attr:`ints`
    (``qid, n``, then ``mark``, then ``active``) and :attr:`floats` (``value``), which the learner's step takes;
    :attr:`arrays` is ``(mark, value, active, state)`` as the rules' kernels take them.
    """

    def __init__(self) -> None:
        self.ints = np.zeros(2 + 2 * 16, dtype=np.int64)
        self.ints[2:18] = -1
        self.floats = np.zeros(16)
        self._bind()

    def _bind(self) -> None:
        """Point the fields at their parts of the arenas (again after they were reallocated)."""
        m = self.floats.shape[0]
        self.state = self.ints[:2]
        self.mark = self.ints[2 : 2 + m]
        self.active = self.ints[2 + m :]
        self.value = self.floats
        self.arrays = (self.mark, self.value, self.active, self.state)

    @property
    def qid(self) -> int:
        """The id of the last query."""
        return int(self.state[0])

    @property
    def n(self) -> int:
        """The number of atoms active in the last query."""
        return int(self.state[1])

    def place(self, ints: np.ndarray, floats: np.ndarray) -> None:
        """Keep the arenas in ``ints`` and ``floats`` (views into a learner's arenas holding copies of them)."""
        self.ints, self.floats = ints, floats
        self._bind()

    def ensure(self, n_atoms: int) -> None:
        """Room for ``n_atoms`` atoms."""
        if n_atoms > self.mark.shape[0]:
            mark, active = grown(self.mark, n_atoms, -1), grown(self.active, n_atoms, 0)
            self.ints = np.concatenate([self.state, mark, active])
            self.floats = grown(self.value, n_atoms, 0.0)
            self._bind()


@njit(cache=True)
def stamp_atoms(
    s, fam_ints, fam_floats, fam_tables, fam_lengths, groups, g_atoms, n_groups, a_floats, a_stamp, a_value, query_id,
    out,
):  # pragma: no cover - compiled  # fmt: skip
    """Mark the atoms nonzero at ``s`` with ``query_id`` and their values; list them in ``out``; return the count.
    ``groups`` and ``a_floats`` are :class:`AtomTable`'s blocks."""
    g_dim, g_fam, g_res, g_klo, g_width, g_off = groups[0], groups[1], groups[2], groups[3], groups[4], groups[5]
    a_vc = a_floats[1]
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
