"""The rule host: a growing wavelet basis adapted by AWR, IBFDD or both (MAWB) each step (chapters 5-7)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_mawb.adaptation.auto import track_error_mean
from sb3_mawb.adaptation.awr import AWR
from sb3_mawb.adaptation.ibfdd import IBFDD
from sb3_mawb.bases.atoms import AtomQuery
from sb3_mawb.bases.base import Growth, with_prefix, without_prefix
from sb3_mawb.bases.growing import GrowingBasis
from sb3_mawb.wavelets import Family


class RuleBasis(GrowingBasis):
    """A :class:`GrowingBasis` adapted by a sequence of rules, each step in order.

    AWR alone is algorithm 2 (chapter 5), IBFDD alone algorithm 5 (chapter 6), IBFDD then AWR is MAWB (algorithm 6,
    docs/ALGORITHMS.md section 10: conjunction candidates from initial atoms only, splits of any function). The
    learner calls :meth:`adapt` after its Sarsa update while :attr:`adapting` is True and applies the returned
    :class:`~sb3_mawb.bases.base.Growth` to its weights.

    :param n_dims: the number of state dimensions D.
    :param family: the one-dimensional family.
    :param scale: the initial scale j.
    :param split_tolerance: ``tau_s``, ``"auto"`` (a confidence test, no tolerance), or None: no AWR.
    :param conjunction_tolerance: ``tau_c``, ``"auto"``, or None: no IBFDD.
    :param n_actions: the number of actions.
    :param per_action: one basis per action (True, the thesis' form) or one shared basis (False, the default).
    :param relevance: the relevance variant of both rules (eqs. 4.1, 4.3, 4.4).
    :param decay: the EWMA weight ``eps``.
    :param initial_partners_only: IBFDD builds new candidates from initial atoms only (MAWB).
    :param max_basis_size: the growth cap over every action (one warning when reached).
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
        split_tolerance: float | str | None,
        conjunction_tolerance: float | str | None,
        n_actions: int = 1,
        per_action: bool = False,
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
            n_dims, family, scale, n_actions, per_action, base_resolution=base_resolution,
            max_basis_size=max_basis_size, max_scale=max_scale, initial=initial, normalise_values=normalise_values,
        )  # fmt: skip
        self.ibfdd = None if conjunction_tolerance is None else IBFDD(
            self, conjunction_tolerance, relevance, decay, initial_partners_only
        )  # fmt: skip
        self.awr = None if split_tolerance is None else AWR(self, split_tolerance, relevance, decay)
        self.rules: list[IBFDD | AWR] = [rule for rule in (self.ibfdd, self.awr) if rule is not None]

    @property
    def default_step_size(self) -> str:  # type: ignore[override]
        """``"auto"`` when AWR splits (AWR, MAWB), else alpha bounds (IBFDD alone).

        Alpha bounds' one step size is the least any transition so far needed (Dabney & Barto 2012), and a split
        raises what the transitions need: the children replace their parent at full height, so where they lie the
        functions active at a state sum to more than 1 (on MountainCar3D-v0 the mean sum grows from 1.00 to 1.51
        in 30,000 steps of default MAWB). The step then falls for every function, those that never split too: from
        1 to 0.21 in 50,000 steps there, where the same start frozen keeps 1 (docs/benchmarks/defaults.md, "The
        step size of a basis that splits"). Per-function step sizes start each child afresh and leave the others'.
        """
        return "auto" if self.awr is not None else "alpha_bounds"

    @property
    def n_candidates(self) -> int:
        """Live conjunction candidates (IBFDD), or 0."""
        return 0 if self.ibfdd is None else self.ibfdd.n_candidates

    def on_new_tile(self, tile: int, parent: int, slot: int, t: int) -> None:
        """Give a new function its AWR statistics."""
        if self.awr is not None:
            self.awr.on_new_tile(tile, parent, slot, t)

    def adapt(
        self, s: np.ndarray, query: AtomQuery, idx: np.ndarray, val: np.ndarray, own: np.ndarray, n: int,
        action: int, delta: float,
    ) -> Growth | None:  # fmt: skip
        """One adaptation step at the scaled state ``s`` where ``action`` was taken (algorithms 2, 5, 6): each rule
        in turn measures, then decides (IBFDD first in MAWB).

        IBFDD's added conjunction has weight 0 and is not among ``idx[:n]``, so AWR then works on the step's active
        functions as given. Once growth was refused at the cap, a rule that cannot grow any more skips its measures
        (:meth:`~sb3_mawb.bases.growing.GrowingBasis.spent`).
        """
        self.error_mean = track_error_mean(self.error_mean, delta)
        growth: Growth | None = None
        for rule in self.rules:
            change = rule.step(s, query, idx, val, own, n, action, delta)
            if growth is None:
                growth = change
            else:
                growth.extend(change)
        return growth

    def get_state(self) -> dict[str, Any]:
        """The store plus each rule's statistics."""
        state = super().get_state()
        if self.awr is not None:
            state.update(with_prefix(self.awr.get_state(), "awr"))
        if self.ibfdd is not None:
            state.update(with_prefix(self.ibfdd.get_state(), "ibfdd"))
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        super().set_state(state)
        if self.awr is not None:
            self.awr.set_state(without_prefix(state, "awr"))
        if self.ibfdd is not None:
            self.ibfdd.set_state(without_prefix(state, "ibfdd"))
