"""The interfaces every basis over the unit cube offers to the learner: ``Basis``, ``AdaptiveBasis``, ``Growth``."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

#: which compiled search finds a basis' active functions (:class:`ActiveKernel`); NONE: only :meth:`Basis.active_into`
KERNEL_NONE, KERNEL_TENSOR, KERNEL_FOURIER, KERNEL_RBF, KERNEL_POLYNOMIAL, KERNEL_GROWING = range(6)


def with_prefix(state: dict[str, Any], prefix: str) -> dict[str, Any]:
    """``state`` with every key written ``prefix + "." + key`` (to nest one part's saved state in another's)."""
    return {f"{prefix}.{key}": value for key, value in state.items()}


def without_prefix(state: dict[str, Any], prefix: str) -> dict[str, Any]:
    """The entries of ``state`` saved by :func:`with_prefix` under ``prefix``, with their own keys."""
    head = prefix + "."
    return {key[len(head) :]: value for key, value in state.items() if key.startswith(head)}


class ActiveKernel(NamedTuple):
    """A basis' compiled search for the functions active at a state: the search ``kind`` (``KERNEL_*``) and the
    basis' arrays it reads, packed into one int and one float arena (:func:`~sb3_mawb.bases.growable.packed`), so
    that the learner's step enters compiled code with two arrays for the basis, whatever its kind."""

    kind: int
    ints: np.ndarray
    floats: np.ndarray


#: the kernel of a basis with no compiled search
NO_KERNEL = ActiveKernel(KERNEL_NONE, np.zeros(1, dtype=np.int64), np.zeros(0))


class Basis(ABC):
    """A set of functions ``phi_i`` over ``[0, 1]^D`` with sparse evaluation (section 2.4, chapter 3).

    Functions are identified by integer ids in ``[0, capacity)``; ``Q(s, a) = sum_i w[i, a] phi_i(s)`` keeps one
    weight row per id. ``shrink[i]`` divides the step size of function ``i`` (``||c||`` for Fourier terms, 1
    otherwise; docs/ALGORITHMS.md section 5).
    """

    #: number of state dimensions D
    n_dims: int
    #: how many times the functions changed (0 for a fixed basis): an active set refreshes its buffers and kernel
    #: when it differs from the one it was sized for
    version: int = 0
    #: the step size ``AdaptiveLinearSarsa`` takes on this basis when none is named (``step_size=None``)
    default_step_size: str = "alpha_bounds"

    @property
    @abstractmethod
    def n_basis(self) -> int:
        """The current number of basis functions."""

    @property
    @abstractmethod
    def max_active(self) -> int:
        """The largest number of functions that can be nonzero at one state (the size of the kernel's buffers)."""

    @property
    def capacity(self) -> int:
        """The number of ids weights must be kept for (``>= n_basis``)."""
        return self.n_basis

    @property
    @abstractmethod
    def shrink(self) -> np.ndarray:
        """Per-function step-size divisors, shape ``(capacity,)``."""

    @abstractmethod
    def active_into(self, s: np.ndarray, idx: np.ndarray, val: np.ndarray) -> int:
        """Write the ids and values of the functions nonzero at the scaled state ``s`` ``(D,)``; return their count.

        ``idx`` and ``val`` have at least ``max_active`` entries. Cost follows the number of active functions.
        """

    def kernel(self, query: Any = None) -> ActiveKernel:
        """The compiled form of :meth:`active_into` for the learner's step (:class:`ActiveKernel`; ``KERNEL_NONE``
        where there is none). The arenas are copies: ask again after :attr:`version` changed. An adaptive basis
        makes its atom buffer ``query`` (:meth:`AdaptiveBasis.new_query`) large enough for it as it is."""
        return NO_KERNEL

    def sizes(self) -> dict[str, int]:
        """What the learner and :class:`~sb3_mawb.callbacks.BasisLogger` log under ``train/``: ``n_basis``."""
        return {"n_basis": self.n_basis}

    def active(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ids and values of the functions nonzero at the scaled state ``s`` (a convenience wrapper)."""
        idx = np.empty(self.max_active, dtype=np.int64)
        val = np.empty(self.max_active, dtype=np.float64)
        n = self.active_into(np.ascontiguousarray(s, dtype=np.float64), idx, val)
        return idx[:n].copy(), val[:n].copy()

    def dense(self, states: np.ndarray) -> np.ndarray:
        """Evaluate every function at each scaled state: shape ``(n_states, capacity)`` (zeros for unused ids)."""
        states = np.atleast_2d(np.asarray(states, dtype=np.float64))
        out = np.zeros((states.shape[0], self.capacity))
        for row, s in enumerate(states):
            idx, val = self.active(s)
            out[row, idx] = val
        return out

    def function_ids(self) -> np.ndarray:
        """The ids in use (all of ``range(n_basis)`` for a fixed basis)."""
        return np.arange(self.n_basis)

    def tiles(self) -> dict[str, np.ndarray]:
        """What each function covers, for plots: ``lo``, ``hi`` ``(n_basis, D)`` (its support inside the unit cube;
        the whole interval along dimensions it does not depend on), ``scale`` ``(n_basis,)`` (its finest scale) and
        ``n_factors`` ``(n_basis,)`` (the number of dimensions it depends on). Globally supported functions cover the
        cube at scale 0."""
        n = self.n_basis
        return {
            "lo": np.zeros((n, self.n_dims)),
            "hi": np.ones((n, self.n_dims)),
            "scale": np.zeros(n, dtype=np.int64),
            "n_factors": np.full(n, self.n_dims, dtype=np.int64),
        }

    def get_state(self) -> dict[str, Any]:
        """What changes while learning, as numpy arrays and plain numbers (empty for a fixed basis)."""
        return {}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        if state:
            raise ValueError(f"{type(self).__name__} is fixed and takes no saved state, got keys {sorted(state)}.")


class FixedBasis(Basis):
    """A basis whose functions never change: ids ``0 .. n_basis - 1``, all in use.

    :param n_dims: D.
    :param n_basis: the number of functions.
    :param max_active: the most functions nonzero at one state.
    :param shrink: per-function step-size divisors (default ones).
    """

    def __init__(self, n_dims: int, n_basis: int, max_active: int, shrink: np.ndarray | None = None) -> None:
        self.n_dims = int(n_dims)
        self._n_basis = int(n_basis)
        self._max_active = int(max_active)
        self._shrink = np.ones(self._n_basis) if shrink is None else np.asarray(shrink, dtype=np.float64)

    @property
    def n_basis(self) -> int:
        """The number of functions."""
        return self._n_basis

    @property
    def max_active(self) -> int:
        """The most functions nonzero at one state."""
        return self._max_active

    @property
    def shrink(self) -> np.ndarray:
        """Per-function step-size divisors."""
        return self._shrink


@dataclass
class Growth:
    """What one adaptation step changed, for the owner of the weights to apply (chapters 5-7).

    Applied in this order: make room for every id below the basis' capacity; for each ``(target, source, coef)`` in
    :attr:`transfers`, ``w[target] += coef * w[source]`` (a split hands the parent's weight to its children with the
    two-scale coefficients that keep Q unchanged, eq. 5.1; an IFDD conjunction starts at ``w_g + w_h``); then the
    weights of :attr:`removed` are zeroed and their traces dropped. :attr:`added` functions start with weight 0
    (plus any transfer) and no trace.
    """

    added: list[int] = field(default_factory=list)
    transfers: list[tuple[int, int, float]] = field(default_factory=list)
    removed: list[int] = field(default_factory=list)

    def __bool__(self) -> bool:
        return bool(self.added or self.transfers or self.removed)

    def extend(self, other: Growth | None) -> None:
        """Append ``other``'s changes after this one's."""
        if other:
            self.added += other.added
            self.transfers += other.transfers
            self.removed += other.removed


class AdaptiveBasis(Basis):
    """A basis that grows while learning (chapters 5-7): what the learner, the callbacks and save/load rely on.

    Functions carry an *owner*: ``-1`` for a function shared by every action (``Q(s, a) = sum_i w[i, a] phi_i(s)``)
    or the action ``a`` whose own basis it belongs to (``Q(s, a) = sum_i w_a[i] phi_{a,i}(s)``, the per-action form
    of section 5.3 and the thesis author's code; docs/ALGORITHMS.md section 5). :meth:`adapt` reads the TD error of
    the step at the state it was taken in and returns what changed as a :class:`Growth`; it never sees weights or
    traces.
    """

    #: whether :meth:`adapt` may update measures and grow (False once frozen, section 5.4's protocol)
    adapting: bool = True
    #: one growing basis per action (True) or one shared by all actions (False)
    per_action: bool = False
    #: the number of actions the functions are for
    n_actions: int = 1
    #: splits and conjunctions made so far
    n_splits: int = 0
    n_conjunctions: int = 0

    @property
    def n_candidates(self) -> int:
        """The number of candidate functions being measured (0 for rules that only split)."""
        return 0

    def sizes(self) -> dict[str, int]:
        """``n_basis``, ``n_basis_action_<a>`` per action, ``n_candidates``, ``splits`` and ``conjunctions``."""
        sizes = super().sizes()
        for a, count in enumerate(self.n_basis_per_action()):
            sizes[f"n_basis_action_{a}"] = int(count)
        sizes.update(n_candidates=self.n_candidates, splits=self.n_splits, conjunctions=self.n_conjunctions)
        return sizes

    def freeze(self) -> None:
        """Stop adapting: no measures, splits or conjunctions; the learner keeps learning the weights."""
        self.adapting = False

    def unfreeze(self) -> None:
        """Adapt again from the current basis and statistics."""
        self.adapting = True

    @abstractmethod
    def n_basis_per_action(self) -> np.ndarray:
        """Live functions available to each action, shape ``(n_actions,)`` (shared functions count for every
        action)."""

    @abstractmethod
    def active_owned(self, s: np.ndarray, query: Any, idx: np.ndarray, val: np.ndarray, own: np.ndarray) -> int:
        """Like :meth:`Basis.active_into`, also writing each active function's owner into ``own``; ``query`` is a
        caller-owned buffer for the atoms active at ``s`` (:meth:`new_query`), so two states can be held at once and
        the order of calls never changes a result."""

    @abstractmethod
    def new_query(self) -> Any:
        """A fresh buffer for :meth:`active_owned`."""

    @abstractmethod
    def adapt(
        self, s: np.ndarray, query: Any, idx: np.ndarray, val: np.ndarray, own: np.ndarray, n: int, action: int,
        delta: float,
    ) -> Growth | None:  # fmt: skip
        """One adaptation step at the scaled state ``s`` where ``action`` was taken with TD error ``delta``.

        ``query``, ``idx[:n]``, ``val[:n]``, ``own[:n]`` are what :meth:`active_owned` gave for ``s``. Per action, only
        the measures of functions and candidates owned by ``action`` (or shared) change. Returns what changed, or
        None.
        """
