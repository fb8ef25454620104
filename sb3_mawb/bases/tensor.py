"""Fixed tensor-product bases: wavelet tilings, tile coding, and the multiresolution wavelet basis (section 3.3)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from numba import njit

from sb3_mawb.bases.atoms import FamilyTable, active_translations, atom_value
from sb3_mawb.bases.base import KERNEL_TENSOR, ActiveKernel, FixedBasis
from sb3_mawb.bases.growable import packed, part1, part2, part3
from sb3_mawb.wavelets import KIND_BSPLINE, KIND_PERIODIC, Family, bspline_value

#: above this many full translates a tailless family's count is the full count (see :func:`translation_count`)
EXACT_COUNT_LIMIT = 100_000
#: how offset tilings are displaced (see :func:`tiling_layout`): by ``(1, 3, 5, ...)`` or by ``(1, 1, 1, ...)``
TILE_OFFSETS = ("asymmetric", "uniform")
#: how wide offset tilings' tiles are (see :func:`tiling_layout`): every tiling covers ``[0, 1]`` with ``n`` tiles,
#: or the tiles are ``1 / n`` wide and an offset tiling needs ``n + 1`` per dimension
TILE_WIDTHS = ("cover", "exact")


@dataclass(frozen=True)
class Factor:
    """One dimension of a tensor block: the atoms ``c * f(r (stretch x + shift) - k)`` for ``k`` in ``translations``
    (``stretch`` differs from 1 only for the widened tiles of tile coding, see :func:`tiling_layout`)."""

    family: Family
    resolution: int
    shift: float = 0.0
    translations: tuple[int, ...] = ()
    stretch: float = 1.0

    @staticmethod
    def of(family: Family, resolution: int, shift: float | Fraction = 0.0, stretch: float | Fraction = 1) -> Factor:
        """The factor with every translation that meets ``[0, 1]`` (the family's own rule when unshifted).

        :param family: the one-dimensional family.
        :param resolution: ``r``.
        :param shift: the offset inside the atom; a :class:`~fractions.Fraction` keeps the count of translations
            exact where a float's rounding could add one that is zero on ``[0, 1]``.
        :param stretch: the factor on ``x`` inside the atom (exact as a Fraction, like ``shift``).
        """
        if shift == 0 and stretch == 1:
            ks = tuple(int(k) for k in family.translations(resolution))
        else:
            lo, hi = shifted_translations(family, resolution, shift, stretch)
            ks = tuple(range(lo, hi + 1))
        if not ks:
            raise ValueError(
                f"{family.name} (variant {family.variant!r}) keeps no translation at resolution {resolution}; "
                "use a finer scale (e.g. scale=1 or more for tailless Daubechies) or another variant."
            )
        return Factor(family, int(resolution), float(shift), ks, float(stretch))


def shifted_translations(
    family: Family, resolution: int, shift: float | Fraction, stretch: float | Fraction = 1
) -> tuple[int, int]:
    """The first and last ``k`` with ``f(r (stretch x + shift) - k)`` not identically zero on ``(0, 1)``, in exact
    rational arithmetic on the values given."""
    a, b = (Fraction(end) for end in family.support)
    shift, stretch = Fraction(shift), Fraction(stretch)
    return math.floor(resolution * shift - b) + 1, math.ceil(resolution * (stretch + shift) - a) - 1


def translation_count(
    family: Family, resolution: int, shift: float | Fraction = 0.0, stretch: float | Fraction = 1
) -> int:
    """How many translations :meth:`Factor.of` keeps, computed without listing them when the rule is arithmetic.

    Full variants and shifted factors count ``k_max - k_min + 1`` (a Python int, so no overflow at any
    resolution); toroidal families list their P translations. A tailless Daubechies family applies its energy
    rule to every translate, so it is listed exactly up to :data:`EXACT_COUNT_LIMIT` translates; beyond that
    the full count is returned, an upper bound that exceeds the exact one by at most the support width per edge.

    :param family: the one-dimensional family.
    :param resolution: ``r = base_resolution * 2^j`` (or tiles per dimension for tile coding).
    :param shift: the tiling's offset (tile coding).
    :param stretch: the tiling's factor on the state (widened tiles of tile coding).
    """
    if shift != 0 or stretch != 1:
        lo, hi = shifted_translations(family, resolution, shift, stretch)
        return max(0, hi - lo + 1)
    full = shifted_translations(family, resolution, 0.0)
    n_full = max(0, full[1] - full[0] + 1)
    if family.variant == "full" or (family.variant == "tailless" and n_full > EXACT_COUNT_LIMIT):
        return n_full
    return len(family.translations(resolution))


def tiling_layout(
    n_dims: int, n_tiles: int, n_tilings: int, tiling: int, offsets: str = "asymmetric", width: str = "cover"
) -> tuple[Fraction, list[Fraction]]:
    """Where tiling ``t`` of ``k = n_tilings`` lies: ``(stretch, shifts)`` of its tiles ``B_0(n (stretch s_d +
    shift_d) - j)``, exact, with ``n = n_tiles`` (Sutton and Barto 2018, section 9.5.4).

    The tile width is ``w = 1 / n`` (``width="exact"``) or ``w = 1 / (n - (k - 1) / k)`` (``"cover"``, MushroomRL's
    layout: every tiling covers ``[0, 1]`` with exactly ``n`` tiles per dimension). Tiling ``t`` is displaced from
    tiling 0 by ``v_d w / k`` in dimension ``d``, with the displacement vector ``v = t (1, 3, 5, ...) mod k``
    (``offsets="asymmetric"``, Miller and Glanz's, which Sutton and Barto recommend) or ``v = t (1, 1, ...)``
    (``"uniform"``, which puts every tiling's tiles on the diagonal). In the atom's units ``u = s / w + (k - 1 -
    v_d) / k``, so ``stretch = 1 / (n w)`` and ``shift_d = (k - 1 - v_d) / (k n)``. One tiling is the unshifted grid.

    :param n_dims: the number of state dimensions D.
    :param n_tiles: tiles per dimension n.
    :param n_tilings: the number of tilings k.
    :param tiling: which tiling, ``0 <= t < k``.
    :param offsets: ``"asymmetric"`` or ``"uniform"`` (:data:`TILE_OFFSETS`).
    :param width: ``"cover"`` or ``"exact"`` (:data:`TILE_WIDTHS`).
    :return: the stretch and the D shifts, as fractions.
    """
    k = n_tilings
    unit = [2 * d + 1 for d in range(n_dims)] if offsets == "asymmetric" else [1] * n_dims
    stretch = Fraction(n_tiles * k - (k - 1), n_tiles * k) if width == "cover" else Fraction(1)
    return stretch, [Fraction(k - 1 - (tiling * u) % k, k * n_tiles) for u in unit]


def tile_coding_size(
    n_dims: int,
    tile_family: Family,
    n_tiles: int,
    n_tilings: int = 1,
    offsets: str = "asymmetric",
    width: str = "cover",
) -> int:
    """The number of tiles :func:`tile_coding_basis` builds, without building it (the arguments as there)."""
    total = 0
    for t in range(n_tilings):
        stretch, shifts = tiling_layout(n_dims, n_tiles, n_tilings, t, offsets, width)
        total += math.prod(translation_count(tile_family, n_tiles, shift, stretch) for shift in shifts)
    return total


def multiresolution_size(n_dims: int, father: Family, mother: Family, scale: int, max_scale: int) -> int:
    """The number of tiles :func:`multiresolution_basis` builds, without building it.

    At each level ``l`` the cross tiles number ``(n_f + n_m)^D - n_f^D`` (every father/mother choice per
    dimension but the all-father one), with ``n_f``, ``n_m`` the father's and mother's translations at ``l``.
    """
    total = translation_count(father, father.base_resolution * 2**scale) ** n_dims
    for level in range(scale, max_scale + 1):
        n_f = translation_count(father, father.base_resolution * 2**level)
        n_m = translation_count(mother, mother.base_resolution * 2**level)
        total += (n_f + n_m) ** n_dims - n_f**n_dims
    return total


class TensorBasis(FixedBasis):
    """A union of tensor-product blocks over ``[0, 1]^D`` (eq. 3.x tilings of section 3.3.1).

    Block ``b`` holds every product ``prod_d c_d f_d(r_d (s_d + shift_d) - k_d)`` over its factors' translations;
    a state's active tiles are the products of each dimension's active atoms, so evaluation costs the number
    of active tiles (section 6.3).

    :param n_dims: the number of state dimensions D.
    :param blocks: a list of blocks, each a sequence of D :class:`Factor`.
    :param shrink: optional per-function step-size divisors.
    :param binary: every factor's constant ``c`` is 1 instead of the unit-L2-norm ``family.normaliser(r)``
        (binary tiles of tile coding: 1 on the tile, 0 elsewhere).
    """

    def __init__(
        self, n_dims: int, blocks: list[list[Factor]], shrink: np.ndarray | None = None, binary: bool = False
    ) -> None:
        if not blocks:
            raise ValueError("A tensor basis needs at least one block.")
        families: list[Family] = []
        for block in blocks:
            if len(block) != n_dims:
                raise ValueError(f"Each block needs one factor per dimension ({n_dims}), got {len(block)}.")
            for f in block:
                if f.family not in families:
                    families.append(f.family)
        self.families = FamilyTable(families)
        self.blocks = blocks
        self.binary = bool(binary)
        n_blocks = len(blocks)
        width = max(max(f.translations) - min(f.translations) + 1 for block in blocks for f in block)
        self._bd_int = np.zeros((n_blocks, n_dims, 4), dtype=np.int64)  # family, resolution, k_lo, n_full
        self._bd_float = np.zeros((n_blocks, n_dims, 3), dtype=np.float64)  # shift, normaliser c, stretch
        self._local = -np.ones((n_blocks, n_dims, width), dtype=np.int64)
        self._stride = np.zeros((n_blocks, n_dims), dtype=np.int64)
        self._offset = np.zeros(n_blocks, dtype=np.int64)
        total = 0
        max_active = 0
        for b, block in enumerate(blocks):
            self._offset[b] = total
            stride = 1
            active = 1
            for d in reversed(range(n_dims)):
                f = block[d]
                ks = np.asarray(f.translations, dtype=np.int64)
                k_lo = int(ks.min())
                self._bd_int[b, d] = (
                    self.families.index(f.family),
                    f.resolution,
                    k_lo,
                    int(ks.max()) - k_lo + 1,
                )
                self._bd_float[b, d] = (f.shift, 1.0 if self.binary else f.family.normaliser(f.resolution), f.stretch)
                self._local[b, d, ks - k_lo] = np.arange(len(ks))
                self._stride[b, d] = stride
                stride *= len(ks)
                if f.family.kind == KIND_PERIODIC:
                    active *= len(ks)
                else:
                    active *= min(len(ks), int(math.ceil(f.family.support[1] - f.family.support[0])) + 1)
            total += stride
            max_active += active
        super().__init__(n_dims, total, max_active, shrink)
        self._scratch_k = np.zeros((n_dims, width), dtype=np.int64)
        self._scratch_v = np.zeros((n_dims, width), dtype=np.float64)
        #: per dimension the active count, the position in the product loop and the running tile id; the running
        #: product of values (no allocation inside the compiled search)
        self._scratch_n = np.zeros((n_dims, 3), dtype=np.int64)
        self._scratch_p = np.zeros(n_dims, dtype=np.float64)

    def tiles(self) -> dict[str, np.ndarray]:
        """Supports, scales and factor counts of every tile, in id order (see :meth:`Basis.tiles`)."""
        lo = np.zeros((self.n_basis, self.n_dims))
        hi = np.ones((self.n_basis, self.n_dims))
        scale = np.zeros(self.n_basis, dtype=np.int64)
        for b, block in enumerate(self.blocks):
            start = self._offset[b]
            ranges = []
            for f in block:
                a, z = f.family.support
                ks = np.asarray(f.translations, dtype=np.float64)
                ends = [((e + ks) / f.resolution - f.shift) / f.stretch for e in (a, z)]
                ranges.append((np.clip(ends[0], 0, 1), np.clip(ends[1], 0, 1)))
            grids_lo = np.meshgrid(*[r[0] for r in ranges], indexing="ij")
            grids_hi = np.meshgrid(*[r[1] for r in ranges], indexing="ij")
            count = grids_lo[0].size
            for d in range(self.n_dims):
                lo[start : start + count, d] = grids_lo[d].ravel()
                hi[start : start + count, d] = grids_hi[d].ravel()
            finest = max(f.resolution // f.family.base_resolution for f in block)
            scale[start : start + count] = int(np.log2(max(finest, 1)))
        return {"lo": lo, "hi": hi, "scale": scale, "n_factors": np.full(self.n_basis, self.n_dims, dtype=np.int64)}

    def active_into(self, s: np.ndarray, idx: np.ndarray, val: np.ndarray) -> int:
        """Ids and values of the tiles nonzero at ``s`` (see :class:`Basis`)."""
        f = self.families
        return _tensor_active(
            s, f.ints, f.floats, f.tables, f.lengths, self._bd_int, self._bd_float, self._local,
            self._stride, self._offset, self._scratch_k, self._scratch_v, self._scratch_n, self._scratch_p, idx, val,
        )  # fmt: skip

    def kernel(self, query: object = None) -> ActiveKernel:
        """The arrays of :func:`tensor_kernel`, packed (see :meth:`Basis.kernel`)."""
        f = self.families
        ints = [f.ints, f.lengths, self._bd_int, self._local, self._stride, self._offset, self._scratch_k]
        ints.append(self._scratch_n)
        floats = [f.floats, f.tables, self._bd_float, self._scratch_v, self._scratch_p]
        return ActiveKernel(KERNEL_TENSOR, *packed(ints, floats))


@njit(cache=True)
def tensor_kernel(s, ints, floats, idx, val):  # pragma: no cover - compiled
    """:func:`_tensor_active` on the arenas of :meth:`TensorBasis.kernel`."""
    return _tensor_active(
        s, part2(ints, ints, 0), part2(floats, ints, 8), part2(floats, ints, 9), part1(ints, ints, 1),
        part3(ints, ints, 2), part3(floats, ints, 10), part3(ints, ints, 3), part2(ints, ints, 4), part1(ints, ints, 5),
        part2(ints, ints, 6), part2(floats, ints, 11), part2(ints, ints, 7), part1(floats, ints, 12), idx, val,
    )  # fmt: skip


@njit(cache=True)
def _tensor_active(
    s,
    fam_ints,
    fam_floats,
    fam_tables,
    fam_lengths,
    bd_int,
    bd_float,
    local,
    stride,
    offset,
    act_k,
    act_v,
    counts,
    prefix,
    idx,
    val,
):  # pragma: no cover - compiled
    n_out = 0
    n_blocks, n_dims = bd_int.shape[0], bd_int.shape[1]
    n_act, pos, tiles = counts[:, 0], counts[:, 1], counts[:, 2]
    for b in range(n_blocks):
        empty = False
        for d in range(n_dims):
            fam = bd_int[b, d, 0]
            r = bd_int[b, d, 1]
            k_lo = bd_int[b, d, 2]
            n_full = bd_int[b, d, 3]
            u0 = r * (s[d] * bd_float[b, d, 2] + bd_float[b, d, 0])  # stretch 1 (all but widened tiles): r (s + shift)
            c = bd_float[b, d, 1]
            if fam_ints[fam, 0] == KIND_PERIODIC:
                k_first, k_last = k_lo, k_lo + n_full - 1
            else:
                k_first, k_last = active_translations(fam_ints, fam_floats, fam, u0)
                k_first = max(k_first, k_lo)
                k_last = min(k_last, k_lo + n_full - 1)
            spline = fam_ints[fam, 0] == KIND_BSPLINE  # direct B-spline calls are ~4x cheaper than atom_value's
            order = fam_ints[fam, 1]
            m = 0
            for k in range(k_first, k_last + 1):
                li = local[b, d, k - k_lo]
                if li < 0:
                    continue
                if spline:
                    v = bspline_value(order, u0 - k)
                else:
                    v = atom_value(fam_ints, fam_floats, fam_tables, fam_lengths, fam, u0 - k)
                if v != 0.0:
                    act_k[d, m] = li * stride[b, d]
                    act_v[d, m] = c * v
                    m += 1
            n_act[d] = m
            if m == 0:
                empty = True
                break
        if empty:
            continue
        for d in range(n_dims):
            pos[d] = 0
        last = n_dims - 1
        changed = 0  # the running sums and products are current below this dimension
        while True:
            tile = offset[b] if changed == 0 else tiles[changed - 1]
            v = 1.0 if changed == 0 else prefix[changed - 1]
            for d in range(changed, last):  # the same products, in the same order, as from dimension 0
                tile += act_k[d, pos[d]]
                v *= act_v[d, pos[d]]
                tiles[d] = tile
                prefix[d] = v
            for q in range(n_act[last]):  # the last dimension in a plain loop: 10.3 to 5.4 us at 729 functions
                idx[n_out] = tile + act_k[last, q]
                val[n_out] = v * act_v[last, q]
                n_out += 1
            d = last - 1
            while d >= 0:
                pos[d] += 1
                if pos[d] < n_act[d]:
                    break
                pos[d] = 0
                d -= 1
            if d < 0:
                break
            changed = d
    return n_out


def wavelet_tensor_basis(n_dims: int, family: Family, scale: int) -> TensorBasis:
    """The full tensor product of ``family`` at ``scale`` in every dimension: ``(2^j + n)^D`` tiles (section 3.3.1)."""
    resolution = family.base_resolution * 2**scale
    return TensorBasis(n_dims, [[Factor.of(family, resolution) for _ in range(n_dims)]])


def tile_coding_basis(
    n_dims: int,
    tile_family: Family,
    n_tiles: int,
    n_tilings: int = 1,
    offsets: str = "asymmetric",
    width: str = "cover",
    binary: bool = True,
) -> TensorBasis:
    """Tile coding: ``n_tilings`` grids of ``n_tiles`` per dimension, laid out by :func:`tiling_layout`.

    One tiling (the default) is the disjoint tile coding of section 3.5.1; with ``binary=False`` it equals the
    order-0 B-spline (Haar) basis at resolution ``n_tiles``, whose tiles have unit L2 norm (height
    ``sqrt(n_tiles)^D``). Binary tiles (the default) are 1 on the tile, as tile coders have them (Sutton and Barto
    2018, section 9.5.4), so ``||phi(s)||^2 = n_tilings`` and the textbook step size ``0.1 / n_tilings`` applies.

    :param n_dims: the number of state dimensions D.
    :param tile_family: the tile's one-dimensional function (the order-0 B-spline).
    :param n_tiles: tiles per dimension n.
    :param n_tilings: the number of tilings k.
    :param offsets: ``"asymmetric"`` or ``"uniform"`` displacements of the tilings (:func:`tiling_layout`).
    :param width: ``"cover"`` (widened tiles, every tiling covers the cube) or ``"exact"`` (tiles ``1 / n`` wide).
    :param binary: tiles of height 1 (True) or of unit L2 norm (False, the thesis').
    """
    blocks = []
    for t in range(n_tilings):
        stretch, shifts = tiling_layout(n_dims, n_tiles, n_tilings, t, offsets, width)
        blocks.append([Factor.of(tile_family, n_tiles, shift, stretch) for shift in shifts])
    return TensorBasis(n_dims, blocks, binary=binary)


def multiresolution_basis(n_dims: int, father: Family, mother: Family, scale: int, max_scale: int) -> TensorBasis:
    """Father tiles at ``scale`` plus cross tiles with mother factors at scales ``scale..max_scale`` (section 3.3.1).

    At each level ``l`` the cross tiles are the products with factor ``G_d`` in {father, mother} at level ``l``
    and at least one mother factor; there are ``2^D - 1`` such blocks per level.
    """
    if max_scale < scale:
        raise ValueError(f"max_scale ({max_scale}) must be >= scale ({scale}).")
    blocks = [[Factor.of(father, father.base_resolution * 2**scale) for _ in range(n_dims)]]
    for level in range(scale, max_scale + 1):
        r_f = father.base_resolution * 2**level
        r_m = mother.base_resolution * 2**level
        for pattern in itertools.product((False, True), repeat=n_dims):
            if any(pattern):
                blocks.append([Factor.of(mother, r_m) if m else Factor.of(father, r_f) for m in pattern])
    return TensorBasis(n_dims, blocks)
