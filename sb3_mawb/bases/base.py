"""The interface every basis over the unit cube offers to the learner."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np


class Basis(ABC):
    """A set of functions ``phi_i`` over ``[0, 1]^D`` with sparse evaluation (section 2.4, chapter 3).

    Functions are identified by integer ids in ``[0, capacity)``; ``Q(s, a) = sum_i w[i, a] phi_i(s)`` keeps one
    weight row per id. ``shrink[i]`` divides the step size of function ``i`` (``||c||`` for Fourier terms, 1
    otherwise; SPEC section 5).
    """

    #: number of state dimensions D
    n_dims: int
    #: largest number of functions that can be nonzero at one state (size of the kernel's output buffers)
    max_active: int
    #: True for bases that grow while learning (chapters 5-7)
    adaptive: bool = False

    @property
    @abstractmethod
    def n_basis(self) -> int:
        """The current number of basis functions."""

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
        self.max_active = int(max_active)
        self._shrink = np.ones(self._n_basis) if shrink is None else np.asarray(shrink, dtype=np.float64)

    @property
    def n_basis(self) -> int:
        """The number of functions."""
        return self._n_basis

    @property
    def shrink(self) -> np.ndarray:
        """Per-function step-size divisors."""
        return self._shrink
