"""MAWB: IBFDD conjunctions and AWR splits on one wavelet basis (chapter 7, algorithm 6), and the rule host."""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_mawb.adaptation.awr import AWR
from sb3_mawb.adaptation.ibfdd import IBFDD
from sb3_mawb.bases.adaptive import GrowingBasis, TraceLike
from sb3_mawb.wavelets import Family


class AdaptiveBasis(GrowingBasis):
    """A :class:`GrowingBasis` adapted by a sequence of rules (AWR, IBFDD or both), each step in order.

    AWR alone is algorithm 2 (chapter 5), IBFDD alone algorithm 5 (chapter 6), IBFDD then AWR is MAWB
    (algorithm 6, SPEC section 10: conjunction candidates from initial atoms only, splits of any function).
    The learner calls :meth:`adapt` after its Sarsa update while :attr:`adapting` is True.

    :param n_dims: the number of state dimensions D.
    :param family: the one-dimensional family.
    :param scale: the initial scale j.
    :param split_tolerance: ``tau_s`` (None: no AWR).
    :param conjunction_tolerance: ``tau_c`` (None: no IBFDD).
    :param relevance: the relevance variant of both rules (SPEC section 6).
    :param decay: the EWMA weight ``eps``.
    :param initial_partners_only: IBFDD builds new candidates from initial atoms only (MAWB).
    :param max_basis_size: the growth cap (one warning when reached).
    :param max_scale: the finest scale a split reaches.
    :param initial: ``"atoms"`` (the D one-dimensional sets) or ``"tensor"`` (the full tensor product).
    :param normalise_values: the learner sees normal functions (see :class:`GrowingBasis`).
    :param base_resolution: the resolution at scale 0 (default the family's; ``n_tiles`` for tiles).
    """

    def __init__(
        self,
        n_dims: int,
        family: Family,
        scale: int,
        split_tolerance: float | None,
        conjunction_tolerance: float | None,
        relevance: str = "both",
        decay: float = 0.99,
        initial_partners_only: bool = False,
        max_basis_size: int | None = None,
        max_scale: int = 7,
        initial: str = "atoms",
        normalise_values: bool = False,
        base_resolution: int | None = None,
    ) -> None:
        super().__init__(
            n_dims, family, scale, base_resolution=base_resolution, max_basis_size=max_basis_size,
            max_scale=max_scale, initial=initial, normalise_values=normalise_values,
        )  # fmt: skip
        self.rules: list[IBFDD | AWR] = []
        self.ibfdd: IBFDD | None = None
        self.awr: AWR | None = None
        if conjunction_tolerance is not None:
            self.ibfdd = IBFDD(self, conjunction_tolerance, relevance, decay, initial_partners_only)
            self.rules.append(self.ibfdd)
        if split_tolerance is not None:
            self.awr = AWR(self, split_tolerance, relevance, decay)
            self.rules.append(self.awr)

    @property
    def n_candidates(self) -> int:
        """Live conjunction candidates (IBFDD), or 0."""
        return 0 if self.ibfdd is None else self.ibfdd.n_candidates

    def on_capacity(self, capacity: int) -> None:
        """Grow AWR's per-id statistics."""
        if self.awr is not None:
            self.awr.on_capacity(capacity)

    def on_new_tile(self, tile: int, parent: int, slot: int, t: int) -> None:
        """Give a new function its AWR statistics."""
        if self.awr is not None:
            self.awr.on_new_tile(tile, parent, slot, t)

    def adapt(
        self, s: np.ndarray, idx: np.ndarray, val: np.ndarray, n: int, delta: float, weights: np.ndarray,
        traces: TraceLike,
    ) -> np.ndarray:  # fmt: skip
        """One adaptation step at the scaled state ``s`` with TD error ``delta`` (algorithms 2, 5, 6).

        ``idx[:n]``/``val[:n]`` are the functions active at ``s``. IBFDD's added conjunction has weight 0 and is
        not among them, so AWR then works on the step's active functions as given. Returns the weights,
        reallocated if the capacity grew.
        """
        for rule in self.rules:
            weights = rule.step(s, idx, val, n, delta, weights, traces)
        return weights

    def get_state(self) -> dict[str, Any]:
        """The store plus each rule's statistics."""
        state = super().get_state()
        if self.awr is not None:
            state.update({f"awr.{k}": v for k, v in self.awr.get_state().items()})
        if self.ibfdd is not None:
            state.update({f"ibfdd.{k}": v for k, v in self.ibfdd.get_state().items()})
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        super().set_state(state)
        if self.awr is not None:
            self.awr.set_state({k[4:]: v for k, v in state.items() if k.startswith("awr.")})
        if self.ibfdd is not None:
            self.ibfdd.set_state({k[6:]: v for k, v in state.items() if k.startswith("ibfdd.")})
