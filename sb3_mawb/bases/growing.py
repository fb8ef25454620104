"""The growing store of adaptive bases: atoms and tiles that grow by splits and conjunctions."""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any

import numpy as np
from numba import njit

from sb3_mawb.bases.atoms import AtomQuery, AtomTable, FamilyTable, stamp_atoms
from sb3_mawb.bases.base import KERNEL_GROWING, ActiveKernel, AdaptiveBasis, Growth, with_prefix, without_prefix
from sb3_mawb.bases.growable import packed, part1, part2
from sb3_mawb.bases.tiles import TileSet, collect_tiles
from sb3_mawb.version import __version__
from sb3_mawb.wavelets import Family


@njit(cache=True)
def growing_kernel(s, ints, floats, q_ints, q_floats, idx, val, own):  # pragma: no cover - compiled
    """Atoms then tiles active at ``s`` (:meth:`GrowingBasis.active_owned` in one call) on the arenas of
    :meth:`GrowingBasis.kernel` and of an :class:`~sb3_mawb.bases.atoms.AtomQuery`; the count may exceed
    ``len(idx)`` (then only ``len(idx)`` were written)."""
    m = q_floats.shape[0]
    state, mark, act = q_ints[:2], q_ints[2 : 2 + m], q_ints[2 + m :]
    fi, fl, groups, g_atoms = part2(ints, ints, 0), part1(ints, ints, 1), part2(ints, ints, 2), part1(ints, ints, 3)
    ff, ft, a_floats = part2(floats, ints, 8), part2(floats, ints, 9), part2(floats, ints, 10)
    n_groups = part1(ints, ints, 4)[0]
    state[0] += 1
    state[1] = stamp_atoms(s, fi, ff, ft, fl, groups, g_atoms, n_groups, a_floats, mark, q_floats, state[0], act)
    return collect_tiles(
        act, state[1], mark, q_floats, state[0], part1(ints, ints, 5), part2(ints, ints, 6), part1(ints, ints, 7),
        idx, val, own,
    )  # fmt: skip


class GrowingBasis(AdaptiveBasis):
    """A basis of tiles that grows by splits (chapter 5) and conjunctions (chapter 6); the store for the rules.

    Each owner (every action with ``per_action=True``, the thesis' form; one shared owner ``-1`` otherwise) starts
    from the D one-dimensional atom sets at ``scale`` (``D * (2^j + n)`` tiles, docs/ALGORITHMS.md section 3), or
    from the full tensor product at ``scale`` (``initial="tensor"``: AWR refines the fixed basis, section 5.4). The
    atoms (one-dimensional functions) are shared by every owner; the tiles are not.

    The learner sees ``f(r s - k)`` products (for B-splines a partition of unity) and the measures see the normal
    functions: "for the purposes of computing the relevance, the functions concerned are assumed to be normal ...
    but this requirement need not carry over to the value function itself" (section 5.3), as the author's code
    does. Normal values in Q (``normalise_values=True``) make a fine tile's value grow as ``2^(j/2)`` per dimension;
    with the single alpha of alpha bounds that starves every coarser function of step size, and MAWB on
    MountainCar-v0 then diverges. Ids live in ``[0, capacity)``; removed ids are never reused. ``max_active`` is
    ``capacity`` (a safe bound on the number of functions active at one state). ``max_basis_size`` caps
    :attr:`n_basis` (counted over all owners, as the thesis counts functions): reaching it stops growth with one
    warning.

    :param n_dims: the number of state dimensions D.
    :param family: the one-dimensional family (non-periodic).
    :param scale: the initial scale j.
    :param n_actions: the number of actions.
    :param per_action: one basis per action (True) or one shared by every action (False).
    :param base_resolution: resolution at scale 0 (default the family's; IFDD uses ``n_tiles``).
    :param binary: features are 1 where nonzero (IFDD).
    :param max_basis_size: the most functions the basis may hold (None: no cap).
    :param max_scale: the finest scale a split may reach (7 in the author's code).
    :param initial: ``"atoms"`` (the D one-dimensional sets) or ``"tensor"`` (the full tensor product).
    :param normalise_values: give the learner normal functions (see above).
    """

    def __init__(
        self,
        n_dims: int,
        family: Family,
        scale: int,
        n_actions: int = 1,
        per_action: bool = False,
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
        if n_actions < 1:
            raise ValueError(f"n_actions must be >= 1, got {n_actions}.")
        self.n_dims = int(n_dims)
        self.family = family
        self.scale = int(scale)
        self.n_actions = int(n_actions)
        self.per_action = bool(per_action)
        self.owners = list(range(self.n_actions)) if self.per_action else [-1]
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
        initial_keys = [(a,) for a in self.initial_atoms] if initial == "atoms" else itertools.product(*per_dim)
        for key in initial_keys:
            for owner in self.owners:
                self.store.add(owner, tuple(key))
        self.adapting = True
        self.n_splits = 0
        self.n_conjunctions = 0
        self.full_warned = False
        #: the running mean TD error that centres the growth evidence of ``"auto"`` tolerances (0.99 EWMA)
        self.error_mean = 0.0
        self._capacity = max(1024, 2 * self.store.n)
        self._shrink = np.ones(self._capacity)
        #: the arenas of :meth:`kernel` and the :attr:`version` they were packed at
        self._kernel: tuple[int, ActiveKernel] | None = None

    @property
    def n_basis(self) -> int:
        """The number of live basis functions (over every action)."""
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
    def shrink(self) -> np.ndarray:
        """Ones (wavelets take the plain step size, docs/ALGORITHMS.md section 5)."""
        return self._shrink

    def n_basis_per_action(self) -> np.ndarray:
        """Live functions available to each action (shared ones count for every action)."""
        live = self.store.live_ids()
        owner = self.store.owner[live]
        shared = int(np.sum(owner < 0))
        return np.array([shared + int(np.sum(owner == a)) for a in range(self.n_actions)], dtype=np.int64)

    def function_ids(self) -> np.ndarray:
        """The live ids."""
        return self.store.live_ids()

    def new_query(self) -> AtomQuery:
        """A fresh buffer for the atoms active at one state."""
        return AtomQuery()

    def active_owned(self, s: np.ndarray, query: AtomQuery, idx: np.ndarray, val: np.ndarray, own: np.ndarray) -> int:
        """Ids, values and owners of the live tiles nonzero at ``s``, from the active index (section 6.3)."""
        self.atoms.query(s, query)
        n = self.store.collect(query, idx, val, own)
        if n > idx.shape[0]:
            raise RuntimeError(
                f"{n} functions are active but the buffer holds {idx.shape[0]}; size buffers by basis.max_active "
                f"({self.max_active}) after the basis grows."
            )
        return n

    def kernel(self, query: AtomQuery | None = None) -> ActiveKernel:
        """The arenas of :func:`growing_kernel`: :meth:`active_owned` compiled, writing ``query`` (see
        :meth:`Basis.kernel`; ask again after :attr:`version` changed). Packed once per version: every active set
        of every environment reads the same arenas, which the search does not write."""
        if query is not None:
            query.ensure(self.atoms.n)
        if self._kernel is None or self._kernel[0] != self.version:
            at, f, ti = self.atoms, self.family_table, self.store
            arenas = packed(
                [f.ints, f.lengths, at.groups, at.g_atoms, np.full(1, at.n_groups), ti.head, ti.ints, ti.pool],
                [f.floats, f.tables, at.floats],
            )
            self._kernel = (self.version, ActiveKernel(KERNEL_GROWING, *arenas))
        return self._kernel[1]

    def active_into(self, s: np.ndarray, idx: np.ndarray, val: np.ndarray) -> int:
        """Ids and values of the live tiles nonzero at ``s`` (see :class:`Basis`), every owner's."""
        return self.active_owned(s, AtomQuery(), idx, val, np.empty(idx.shape[0], dtype=np.int64))

    def tiles(self) -> dict[str, np.ndarray]:
        """What each live function covers, in the order of :meth:`function_ids` (see :meth:`Basis.tiles`): ``lo``,
        ``hi`` ``(n_basis, D)`` (support inside the cube; the whole interval along dimensions it does not depend
        on), ``scale`` (its finest scale), ``n_factors`` (the number of dimensions it depends on) and ``owner``."""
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
        return {"lo": lo, "hi": hi, "scale": scale, "n_factors": n_factors, "owner": self.store.owner[ids].copy()}

    def spent(self, n_new: int) -> bool:
        """Whether growth of ``n_new`` functions was refused at the cap and still cannot fit: a rule that only grows
        by ``n_new`` can skip its measures from then on (nothing it measures can be used; the cap is fixed)."""
        return self.full_warned and self.max_basis_size is not None and self.n_basis + n_new > self.max_basis_size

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

    def _issue(self, owner: int, atoms: tuple[int, ...], parent: int = -1, slot: int = -1, t: int = -1) -> int:
        """Store a new tile, grow the capacity (doubling) past its id, and tell :meth:`on_new_tile`."""
        tile = self.store.add(owner, atoms)
        self.version += 1
        if self.store.n > self._capacity:
            while self._capacity < self.store.n:
                self._capacity *= 2
            self._shrink = np.ones(self._capacity)
        self.on_new_tile(tile, parent, slot, t)
        return tile

    def on_new_tile(self, tile: int, parent: int, slot: int, t: int) -> None:
        """Hook: ``tile`` was added, as child ``t`` of ``parent`` in ``slot`` (``parent = -1`` for a conjunction)."""

    def add_tile(self, owner: int, atoms: tuple[int, ...]) -> int:
        """Add the tile of ``owner`` with atoms ``atoms`` (a conjunction, chapter 6); return its id."""
        tile = self._issue(owner, atoms)
        self.n_conjunctions += 1
        return tile

    def children(self, tile: int, slot: int) -> list[tuple[int, tuple[int, ...], float]]:
        """The children of ``tile`` split in the dimension of atom ``slot`` (eq. 5.1): ``(t, atoms, factor)`` with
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

    def split(self, tile: int, slot: int) -> Growth:
        """Replace ``tile`` by its children in the dimension of its atom ``slot`` (eq. 5.1, algorithm 2).

        Each child gets ``w_parent h_t`` (``w_parent h_t c_j / c_{j+1}`` with normalised values), so Q is unchanged
        on the cube; a child already in the basis (same owner) receives that increment instead of being added
        again; new children start with zero traces. The parent leaves the basis.
        """
        owner = int(self.store.owner[tile])
        growth = Growth()
        for t, atoms, factor in self.children(tile, slot):
            child = self.store.find(owner, atoms)
            if child < 0:
                child = self._issue(owner, atoms, tile, slot, t)
                growth.added.append(child)
            growth.transfers.append((child, tile, factor))
        growth.removed.append(tile)
        self.store.remove(tile)
        self.version += 1
        self.n_splits += 1
        return growth

    def cross_split(self, tile: int, dim: int, scale: int) -> Growth:
        """Replace ``tile`` by its products with every atom of dimension ``dim`` at ``scale``: a refinement across
        dimensions, in the spirit of the split of eq. 5.1, where the children are ``phi l_k`` for the partner atoms
        ``l_k`` instead of the finer atoms of one of ``phi``'s own dimensions.

        The integer translates of the family sum to one on the cube (a partition of unity: B-splines, section 3.2),
        so ``sum_k l_k = 1`` along ``dim`` and each product starts with the parent's weight (divided by ``l_k``'s
        normaliser when values are normalised): Q is unchanged on the cube, and the parent, whose weight could not
        depend on ``dim``, leaves the basis. A product already in the basis (same owner) receives that increment
        instead of being added again; new products start with zero traces and statistics, as conjunctions do.

        :param tile: a live tile with no atom on ``dim``.
        :param dim: the dimension the products resolve.
        :param scale: the partners' scale.
        :return: the change (added products, a transfer from the parent to each product, the parent removed).
        """
        key = self.store.atoms_of(tile)
        if self.atoms.binary or any(int(self.atoms.dim[a]) == dim for a in key) or not 0 <= dim < self.n_dims:
            raise ValueError(
                f"cross_split needs a tile without an atom on dimension {dim} (of 0..{self.n_dims - 1}) on a basis "
                f"of non-binary functions; tile {tile} has atoms on dimensions "
                f"{[int(self.atoms.dim[a]) for a in key]} (binary={self.atoms.binary}). Pass another dimension."
            )
        resolution = self.atoms.resolution(0, scale)
        translations = self.family.translations(resolution)
        grid = np.linspace(0.0, 1.0, 33)
        values = sum(self.family.atom(grid, resolution, int(k)) for k in translations)
        total = values / self.family.normaliser(resolution)
        if not np.allclose(total, 1.0, atol=1e-12):
            raise ValueError(
                f"cross_split needs a family whose translates sum to one on the cube; {self.family.name!r} sums to "
                f"{float(np.min(total)):.3g}..{float(np.max(total)):.3g} at scale {scale}. Use B-splines."
            )
        owner = int(self.store.owner[tile])
        growth = Growth()
        for k in translations:
            partner = self.atoms.atom(dim, 0, scale, int(k))
            product = self.store.canonical(key + (partner,))
            child = self.store.find(owner, product)
            if child < 0:
                child = self._issue(owner, product)
                growth.added.append(child)
            growth.transfers.append((child, tile, 1.0 / float(self.atoms.vc[partner])))
        growth.removed.append(tile)
        self.store.remove(tile)
        self.version += 1
        return growth

    def get_state(self) -> dict[str, Any]:
        """Atoms, tiles, counters (and subclasses' statistics) as arrays and numbers."""
        state: dict[str, Any] = with_prefix(self.atoms.get_state(), "atoms")
        state.update(with_prefix(self.store.get_state(), "store"))
        state.update(
            n_splits=self.n_splits, n_conjunctions=self.n_conjunctions, capacity=self._capacity,
            adapting=int(self.adapting), full_warned=int(self.full_warned), per_action=int(self.per_action),
            n_actions=self.n_actions, initial_atoms=np.asarray(self.initial_atoms, dtype=np.int64),
            error_mean=self.error_mean,
        )  # fmt: skip
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned (the basis must be built from the same keywords)."""
        for name, mine in (("per_action", int(self.per_action)), ("n_actions", self.n_actions)):
            if name not in state:
                raise ValueError(
                    "This saved adaptive basis predates per-action bases (sb3_mawb 0.1); it cannot be loaded by "
                    f"sb3_mawb {__version__}. Retrain, or load it with sb3_mawb 0.1."
                )
            if int(state[name]) != mine:
                raise ValueError(
                    f"The saved basis has {name}={int(state[name])}, this model has {name}={mine}; build the model "
                    f"with features_extractor_kwargs {name}={int(state[name])} (or load without custom_objects)."
                )
        self.atoms.set_state(without_prefix(state, "atoms"))
        self.store.set_state(without_prefix(state, "store"))
        self.n_splits = int(state["n_splits"])
        self.n_conjunctions = int(state["n_conjunctions"])
        self._capacity = int(state["capacity"])
        self._shrink = np.ones(self._capacity)
        self.adapting = bool(int(state["adapting"]))
        self.full_warned = bool(int(state["full_warned"]))
        self.initial_atoms = [int(a) for a in np.asarray(state["initial_atoms"])]
        self.error_mean = float(state["error_mean"])
        self.version += 1
