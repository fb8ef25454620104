"""One state's active functions (``ActiveSet``) and the compiled search that fills it, for every kind of basis."""

from __future__ import annotations

import numpy as np
from numba import njit

from sb3_mawb.bases.atoms import AtomQuery
from sb3_mawb.bases.base import (
    KERNEL_FOURIER,
    KERNEL_GROWING,
    KERNEL_NONE,
    KERNEL_POLYNOMIAL,
    KERNEL_RBF,
    KERNEL_TENSOR,
    AdaptiveBasis,
    Basis,
)
from sb3_mawb.bases.dense import fourier_kernel, polynomial_kernel, rbf_kernel
from sb3_mawb.bases.growing import growing_kernel
from sb3_mawb.bases.tensor import tensor_kernel

#: the atom query of a basis without atoms (the compiled search takes one all the same)
NO_QUERY = (np.zeros(2, dtype=np.int64), np.zeros(0))


class ActiveSet:
    """The functions active at one state ``s``: ids, values, owners and their count, with the atom query behind
    them, for one basis.

    The fields live in two arenas that the learner's compiled step takes whole: :attr:`ints` (the count ``n``,
    then ``idx``, then ``own``, each ``max_active`` long) and :attr:`floats` (``s``, then ``val``). Owners are -1
    (shared by every action) unless an adaptive basis writes them. The set follows the basis' growth by itself:
    :meth:`refresh` (called by :meth:`fill` and by the learner before a step) resizes the buffers and takes the
    basis' new kernel when :attr:`Basis.version` moved. A learner that steps the set keeps its arenas and its
    query's in its own (:meth:`place`), so that one transition enters compiled code with the learner's arenas
    alone; a refresh that needs room gives the set arrays of its own again, until the learner places it anew.

    :param basis: the basis whose functions the set lists.
    """

    def __init__(self, basis: Basis) -> None:
        self.basis = basis
        self._adaptive = basis if isinstance(basis, AdaptiveBasis) else None
        self.query: AtomQuery | None = None if self._adaptive is None else self._adaptive.new_query()
        self.ints = np.zeros(1, dtype=np.int64)
        self.floats = np.zeros(basis.n_dims)
        self.version = -1
        #: the set's number among the sets of the learner whose arenas hold it (-1: none)
        self.part = -1
        self.refresh()

    def _bind(self) -> None:
        """Point the fields at their parts of the arenas (again after they were reallocated)."""
        m = (self.ints.shape[0] - 1) // 2
        self.idx, self.own = self.ints[1 : 1 + m], self.ints[1 + m :]
        self.s, self.val = self.floats[: self.basis.n_dims], self.floats[self.basis.n_dims :]

    @property
    def n(self) -> int:
        """The number of functions active at :attr:`s` (0: none, e.g. no next state at a termination)."""
        return int(self.ints[0])

    @n.setter
    def n(self, value: int) -> None:
        self.ints[0] = value

    def refresh(self) -> None:
        """Follow the basis' growth: room for ``max_active`` functions (the contents stay) and its current kernel."""
        basis = self.basis
        if basis.version == self.version:
            return
        m = basis.max_active
        if 1 + 2 * m > self.ints.shape[0]:
            old = (self.ints.shape[0] - 1) // 2
            ints = np.full(1 + 2 * m, -1, dtype=np.int64)
            ints[0] = self.ints[0]
            ints[1 : 1 + old], ints[1 + m : 1 + m + old] = self.ints[1 : 1 + old], self.ints[1 + old :]
            floats = np.zeros(basis.n_dims + m)
            floats[: self.floats.shape[0]] = self.floats
            self.ints, self.floats = ints, floats
            self._bind()
        kernel = basis.kernel(self.query)
        query = NO_QUERY if self.query is None else (self.query.ints, self.query.floats)
        #: what the compiled search takes besides the state, in its order: the basis' kernel (kind, ints, floats),
        #: then the atom query's arenas (:data:`NO_QUERY` without atoms); one tuple, read once a step
        self.search = (kernel.kind, kernel.ints, kernel.floats, *query)
        self.version = basis.version

    def place(self, part: int, search: tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
              ints: np.ndarray, floats: np.ndarray) -> None:  # fmt: skip
        """Keep the fields in ``ints`` and ``floats`` and search with ``search`` (views into a learner's arenas that
        hold copies of :attr:`ints`, :attr:`floats`, :attr:`search`'s arrays and the query's).

        :param part: the set's number among the learner's sets.
        :param search: ``(kind, basis ints, basis floats, query ints, query floats)``, as :attr:`search`.
        :param ints: the copy of :attr:`ints`.
        :param floats: the copy of :attr:`floats`.
        """
        self.part, self.search = part, search
        self.ints, self.floats = ints, floats
        self._bind()
        if self.query is not None:
            self.query.place(search[3], search[4])

    def fill(self) -> int:
        """Find the functions active at :attr:`s` (already scaled); return their count."""
        self.refresh()
        kind, b_ints, b_floats, q_ints, q_floats = self.search
        if kind != KERNEL_NONE:
            n = active_functions(kind, self.s, b_ints, b_floats, q_ints, q_floats, self.idx, self.val, self.own)
        elif self._adaptive is not None:
            n = self._adaptive.active_owned(self.s, self.query, self.idx, self.val, self.own)
        else:
            n = self.basis.active_into(self.s, self.idx, self.val)
        self.ints[0] = n
        return n


@njit(cache=True)
def active_functions(kind, s, ints, floats, q_ints, q_floats, idx, val, own):  # pragma: no cover - compiled
    """The functions active at the scaled state ``s`` into ``idx``, ``val`` (and ``own`` for a growing basis);
    return their count. ``kind``, ``ints`` and ``floats`` are a basis' :class:`~sb3_mawb.bases.base.ActiveKernel`;
    ``q_ints``, ``q_floats`` its atom query's arenas (:data:`NO_QUERY` without atoms)."""
    if kind == KERNEL_TENSOR:
        return tensor_kernel(s, ints, floats, idx, val)
    if kind == KERNEL_GROWING:
        return growing_kernel(s, ints, floats, q_ints, q_floats, idx, val, own)
    if kind == KERNEL_FOURIER:
        return fourier_kernel(s, ints, floats, idx, val)
    if kind == KERNEL_RBF:
        return rbf_kernel(s, ints, floats, idx, val)
    if kind == KERNEL_POLYNOMIAL:
        return polynomial_kernel(s, ints, floats, idx, val)
    return -1
