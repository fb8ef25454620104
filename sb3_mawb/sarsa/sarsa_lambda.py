"""The Sarsa(lambda) object: the weights, every environment's traces, the step-size state and the step itself."""

from __future__ import annotations

import numpy as np

from sb3_mawb.bases.active import ActiveSet
from sb3_mawb.bases.base import NO_KERNEL, Growth
from sb3_mawb.bases.growable import grown, packed, repacked, unpacked
from sb3_mawb.sarsa.kernels import (
    ALPHA,
    ALPHA_BOUNDS,
    AUTO,
    DELTA,
    EPSILON,
    GAMMA,
    LAMBDA,
    M_KIND,
    META_STEP,
    N_PARAMS,
    P_VALUES,
    REPLACING,
    START,
    STEP_ALPHA,
    TAU,
    TD_ABS_SUM,
    TD_COUNT,
    THRESHOLD,
    UNIT_SHRINK,
    clear_traces,
    drop_traces_of,
    first_action,
    q_values,
    transition,
)


def empty_traces(capacity: int, n_actions: int) -> tuple[np.ndarray, ...]:
    """``(ids, actions, pos, count, values)`` of a :class:`TraceStore` with no trace."""
    size = capacity * n_actions
    return (
        np.zeros(size, dtype=np.int64), np.zeros(size, dtype=np.int64), -np.ones((capacity, n_actions), dtype=np.int64),
        np.zeros(1, dtype=np.int64), np.zeros(size),
    )  # fmt: skip


class TraceStore:
    """One environment's nonzero eligibility traces, kept as a list of ``(function id, action, value)`` entries.

    ``pos[i, a]`` is the entry of ``(i, a)`` or -1. Entries below the trace threshold in magnitude are dropped, so
    a step costs the number of live traces, not the number of weights. A :class:`SarsaLambda`'s stores are views
    into its arenas (``arrays``), made anew when it grows.

    :param capacity: the number of function ids.
    :param n_actions: the number of actions.
    :param arrays: ``(ids, actions, pos, count, values)`` to use (:func:`empty_traces` by default): the entries'
        function ids, actions ``(capacity * n_actions,)``, ``pos`` ``(capacity, n_actions)``, the number of entries
        ``(1,)`` and the entries' values.
    """

    def __init__(self, capacity: int, n_actions: int, arrays: tuple[np.ndarray, ...] | None = None) -> None:
        self.n_actions = int(n_actions)
        self.ids, self.actions, self.pos, self.count, self.values = arrays or empty_traces(capacity, self.n_actions)

    @property
    def capacity(self) -> int:
        """The number of function ids traces can be held for."""
        return self.pos.shape[0]

    def clear(self) -> None:
        """Zero every trace (episode start)."""
        clear_traces(self.ids, self.actions, self.pos, self.count)

    def drop_function(self, function_id: int) -> None:
        """Remove every trace of one function (a split removed it from the basis, section 5.3)."""
        drop_traces_of(self.ids, self.actions, self.values, self.pos, self.count, function_id)

    def get_state(self) -> dict[str, np.ndarray]:
        """The live entries (an episode in progress continues exactly after a save and load)."""
        n = int(self.count[0])
        return {"ids": self.ids[:n].copy(), "actions": self.actions[:n].copy(), "values": self.values[:n].copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`get_state` returned (into a store of the right capacity)."""
        ids, actions = np.asarray(state["ids"], dtype=np.int64), np.asarray(state["actions"], dtype=np.int64)
        n = ids.shape[0]
        if n and (ids.max() >= self.capacity or actions.max() >= self.n_actions or min(ids.min(), actions.min()) < 0):
            raise ValueError(f"Saved traces name ids/actions outside this model's {self.capacity} x {self.n_actions}.")
        self.clear()
        self.ids[:n], self.actions[:n] = ids, actions
        self.values[:n] = np.asarray(state["values"], dtype=np.float64)
        self.pos[ids, actions] = np.arange(n)
        self.count[0] = n

    def as_dense(self) -> np.ndarray:
        """The traces as a dense ``(capacity, n_actions)`` array (for tests and inspection)."""
        out = np.zeros((self.capacity, self.n_actions))
        n = int(self.count[0])
        out[self.ids[:n], self.actions[:n]] = self.values[:n]
        return out


class SarsaLambda:
    """Linear Sarsa(lambda) (section 2.3.1): ``Q(s, a) = sum_i w[i, a] phi_i(s)`` and the update that learns it.

    It owns the weights ``(capacity, n_actions)``, the traces of every environment (:attr:`trace_sets`, one
    :class:`TraceStore` each; :attr:`traces` is the first), the step-size state (alpha bounds' single ``alpha``,
    Dabney & Barto 2012; with ``step_sizes=True`` also the per-(function, action) ``log_alpha``, NaN until the pair
    is first active, and AutoTIDBD's ``h`` and ``eta``, docs/ALGORITHMS.md section 5), and the step: :meth:`step`
    learns one transition and :meth:`apply` applies a basis' growth. Nobody else reads its arrays.

    Everything lives in two arenas (:func:`~sb3_mawb.bases.growable.packed`): ints (the layout, per environment
    the trace entries' ids, actions, ``pos`` and count, the basis' search, and the active sets it steps with their
    atom queries, :meth:`attach`) and floats (the parameters, weights, step sizes, the basis' step divisors, the
    scaler's bounds, a Q scratch, per environment the trace values, then the search's and the sets' floats), so
    that one transition is one compiled call (:func:`~sb3_mawb.sarsa.kernels.transition`) with four arrays,
    whatever the basis. When the basis grows, the search and the sets are written again at the arenas' end, in
    place while they fit (the weights and traces do not move). Before it steps, :meth:`configure` sets the
    hyperparameters, :meth:`set_inputs` the basis' step divisors and the scaler's bounds and :meth:`attach` the
    active sets.

    A function owned by one action (a per-action adaptive basis, section 5.3) keeps weight 0 for every other action;
    Sarsa never puts a trace there, and :meth:`apply` moves whole rows, so the invariant holds through growth. Bases
    never see the weights: an adaptive basis reports a :class:`~sb3_mawb.bases.base.Growth` and this object applies
    it.

    :param capacity: the number of function ids.
    :param n_actions: the number of actions.
    :param step_sizes: keep per-(function, action) step sizes (``step_size="auto"``).
    """

    def __init__(self, capacity: int, n_actions: int, step_sizes: bool = False) -> None:
        self.n_actions = int(n_actions)
        self.step_sizes = bool(step_sizes)
        capacity = int(capacity)
        auto = (capacity, self.n_actions) if self.step_sizes else (1, 1)
        self._sets: list[ActiveSet] = []
        self._version = -1
        #: the views of the search's parts the sets were placed with (ints, floats)
        self._views: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
        self._pack(
            traces=[empty_traces(capacity, self.n_actions)],
            params=np.zeros(N_PARAMS),
            weights=np.zeros((capacity, self.n_actions)),
            log_alpha=np.full(auto, np.nan),
            h=np.zeros(auto),
            eta=np.zeros(auto),
            xhat=np.zeros(2 * capacity * self.n_actions if self.step_sizes else 1),
            shrink=np.ones(capacity),
            low=np.zeros(1),
            inv_range=np.ones(1),
        )

    def _pack(
        self, traces: list[tuple[np.ndarray, ...]], params: np.ndarray, weights: np.ndarray, log_alpha: np.ndarray,
        h: np.ndarray, eta: np.ndarray, xhat: np.ndarray, shrink: np.ndarray, low: np.ndarray, inv_range: np.ndarray,
    ) -> None:  # fmt: skip
        """Copy the state, the basis' search and the held active sets into fresh arenas, with room at their ends
        for the search and sets to double, and point every field at its part (the layout of
        :func:`~sb3_mawb.sarsa.kernels.transition`: ``META``, per env four int parts, the search's and sets' int
        parts; then the float parts in ``P_*`` order, one value part per env, the search's and sets' floats)."""
        n_envs = len(traces)
        search_ints, search_floats, kind = self._search_parts()
        meta = np.array([n_envs, len(self._sets), kind])
        int_parts = [meta] + [a for ids, actions, pos, count, _ in traces for a in (ids, actions, pos, count)]
        float_parts = [params, weights, log_alpha, h, eta, xhat, shrink, low, inv_range, np.zeros(self.n_actions)]
        float_parts += [values for *_, values in traces]
        room = (sum(a.size for a in search_ints), sum(a.size for a in search_floats))
        self.ints, self.floats = packed(int_parts + search_ints, float_parts + search_floats, room)
        self._n_int_parts = len(int_parts) + len(search_ints)
        ndims = [1] + [1, 1, 2, 1] * n_envs + [1, 2, 2, 2, 2, 1, 1, 1, 1, 1] + [1] * n_envs
        views = unpacked(self.ints, self.floats, self._n_int_parts, ndims[: len(int_parts)])
        views += unpacked(self.ints, self.floats, self._n_int_parts, ndims[len(int_parts) :], self._n_int_parts)
        self._meta = views[0]
        base = 1 + 4 * n_envs
        self.params, self.weights, self.log_alpha, self.h, self.eta, self.xhat = views[base : base + 6]
        self._shrink, self._low, self._inv_range, self._q = views[base + 6 : base + P_VALUES]
        self.params[UNIT_SHRINK] = float(np.all(shrink == 1.0))
        self.trace_sets = [
            TraceStore(0, self.n_actions, (*views[1 + 4 * k : 5 + 4 * k], views[base + P_VALUES + k]))
            for k in range(n_envs)
        ]
        self._place_sets(kind)

    def _search_parts(self) -> tuple[list[np.ndarray], list[np.ndarray], int]:
        """Every held set's arrays and its query's, then the basis' search (its kernel's ints and floats), each set
        refreshed first: ``(int parts, float parts, kind)`` as the arenas' last parts hold them."""
        for active in self._sets:
            active.refresh()
        kind, b_ints, b_floats = self._sets[0].search[:3] if self._sets else NO_KERNEL
        ints: list[np.ndarray] = []
        floats: list[np.ndarray] = []
        for active in self._sets:
            ints += [active.ints, active.search[3]]
            floats += [active.floats, active.search[4]]
        self._version = self._sets[0].basis.version if self._sets else -1
        return ints + [b_ints], floats + [b_floats], kind

    def _place_sets(self, kind: int, first: int = 0) -> None:
        """Point every held set at its parts of the arenas, viewing the search's parts from the ``first``-th on
        anew (those before it stand)."""
        n_envs, n = len(self.trace_sets), 2 * len(self._sets) + 1
        first_int, first_float = 1 + 4 * n_envs + first, self._n_int_parts + P_VALUES + n_envs + first
        int_views = unpacked(self.ints, self.floats, self._n_int_parts, [1] * (n - first), first_int)
        float_views = unpacked(self.ints, self.floats, self._n_int_parts, [1] * (n - first), first_float)
        if first:
            int_views, float_views = self._views[0][:first] + int_views, self._views[1][:first] + float_views
        self._views = int_views, float_views
        for j, active in enumerate(self._sets):
            search = (kind, int_views[-1], float_views[-1], int_views[2 * j + 1], float_views[2 * j + 1])
            active.place(j, search, int_views[2 * j], float_views[2 * j])

    def _place(self) -> None:
        """Follow the basis' growth: write the search (and the sets, if one of them took arrays of its own) again
        at the arenas' end, in place when they fit (else everything into fresh arenas)."""
        ints, floats, kind = self._search_parts()
        views = self._views
        moved = any(a is not b for a, b in zip(ints[:-1], views[0][:-1], strict=True)) or any(
            a is not b for a, b in zip(floats[:-1], views[1][:-1], strict=True)
        )
        first = 0 if moved else len(ints) - 1  # the sets' arrays are their placed views: only the search moves
        n_envs = len(self.trace_sets)
        first_int, first_float = 1 + 4 * n_envs + first, self._n_int_parts + P_VALUES + n_envs + first
        if repacked(self.ints, self.floats, self._n_int_parts, first_int, ints[first:], first_float, floats[first:]):
            self._meta[M_KIND] = kind
            self._place_sets(kind, first)
        else:
            self._repack()

    def attach(self, sets: list[ActiveSet]) -> None:
        """Step with these active sets: s and s' of environment ``k`` are sets ``2k`` and ``2k + 1`` (which is
        which swaps as the learner goes; :meth:`step` names the set of s). From now on they keep their arrays in
        this object's arenas (written where the sets before them were when there are as many, so another
        ``learn`` does not copy the weights).

        :param sets: two sets per environment, of the basis this object learns the weights of.
        """
        if len(sets) != 2 * len(self.trace_sets):
            raise ValueError(
                f"attach takes two active sets per environment ({2 * len(self.trace_sets)} for "
                f"{len(self.trace_sets)}), got {len(sets)}; call set_n_envs first."
            )
        same = len(sets) == len(self._sets)
        self._release_sets()
        self._sets = list(sets)
        if same:  # the arenas' layout stands (another learn): write the new sets in place if they fit
            self._place()
        else:
            self._repack()

    def _repack(self, n_envs: int | None = None, capacity: int | None = None, shrink: np.ndarray | None = None,
                low: np.ndarray | None = None, inv_range: np.ndarray | None = None) -> None:  # fmt: skip
        """:meth:`_pack` the current state with ``n_envs`` trace stores (the first stay, new ones are empty), room
        for ``capacity`` ids (new rows hold weight 0 and no trace) and the given shrink and bounds."""
        old = self.capacity
        new = old if capacity is None or capacity <= old else max(int(capacity), 2 * old, 16)
        traces: list[tuple[np.ndarray, ...]] = [
            (grown(t.ids, new * self.n_actions, 0), grown(t.actions, new * self.n_actions, 0), grown(t.pos, new, -1),
             t.count.copy(), grown(t.values, new * self.n_actions, 0.0))
            for t in self.trace_sets[: max(1, n_envs or len(self.trace_sets))]
        ]  # fmt: skip
        while n_envs is not None and len(traces) < n_envs:
            traces.append(empty_traces(new, self.n_actions))
        auto = self.step_sizes and new > old
        self._pack(
            traces=traces,
            params=self.params.copy(),
            weights=grown(self.weights, new, 0.0),
            log_alpha=grown(self.log_alpha, new, np.nan) if auto else self.log_alpha.copy(),
            h=grown(self.h, new, 0.0) if auto else self.h.copy(),
            eta=grown(self.eta, new, 0.0) if auto else self.eta.copy(),
            xhat=np.zeros(2 * new * self.n_actions) if auto else self.xhat.copy(),
            shrink=grown(self._shrink, new, 1.0) if shrink is None else grown(np.asarray(shrink, float), new, 1.0),
            low=self._low.copy() if low is None else low,
            inv_range=self._inv_range.copy() if inv_range is None else inv_range,
        )

    @property
    def capacity(self) -> int:
        """The number of function ids with a weight row."""
        return self.weights.shape[0]

    @property
    def traces(self) -> TraceStore:
        """The traces of the first environment (the only one with ``n_envs = 1``)."""
        return self.trace_sets[0]

    @property
    def alpha(self) -> float:
        """The step size of ``"alpha_bounds"`` (only ever lowered by :meth:`step`) or ``"constant"``."""
        return float(self.params[ALPHA])

    @alpha.setter
    def alpha(self, value: float) -> None:
        self.params[ALPHA] = value

    @property
    def epsilon(self) -> float:
        """The exploration rate of the epsilon-greedy choice of a' (section 3.5.1)."""
        return float(self.params[EPSILON])

    @epsilon.setter
    def epsilon(self, value: float) -> None:
        self.params[EPSILON] = value

    @property
    def delta(self) -> float:
        """The TD error of the last :meth:`step`."""
        return float(self.params[DELTA])

    @property
    def step_alpha(self) -> float:
        """The step size of the last :meth:`step` (also when it diverged and :attr:`alpha` stayed)."""
        return float(self.params[STEP_ALPHA])

    @property
    def td_abs_sum(self) -> float:
        """The sum of ``|delta|`` over the steps since :meth:`reset_td_sums` (``train/td_error``)."""
        return float(self.params[TD_ABS_SUM])

    @property
    def td_count(self) -> int:
        """The number of steps since :meth:`reset_td_sums`."""
        return int(self.params[TD_COUNT])

    def reset_td_sums(self) -> None:
        """Start :attr:`td_abs_sum` and :attr:`td_count` afresh (the logs read them)."""
        self.params[TD_ABS_SUM] = self.params[TD_COUNT] = 0.0

    def configure(
        self, gamma: float, trace_decay: float, trace_threshold: float, replacing: bool, step_size: str, alpha: float,
        epsilon: float, meta_step: float, tau: float, start: float,
    ) -> None:  # fmt: skip
        """Set the algorithm's hyperparameters (section 2.3.1, 3.5.1; the step sizes of docs/ALGORITHMS.md section 5).

        :param gamma: the discount factor.
        :param trace_decay: lambda.
        :param trace_threshold: traces below this in magnitude are dropped.
        :param replacing: replacing (True) or accumulating traces.
        :param step_size: ``"alpha_bounds"``, ``"constant"`` or ``"auto"``.
        :param alpha: the step size (alpha0 for alpha bounds).
        :param epsilon: the exploration rate.
        :param meta_step: AutoTIDBD's meta step size theta.
        :param tau: Autostep's time constant.
        :param start: the start fraction of ``"auto"``.
        """
        p = self.params
        p[GAMMA], p[LAMBDA], p[THRESHOLD], p[REPLACING] = gamma, trace_decay, trace_threshold, float(replacing)
        p[ALPHA_BOUNDS], p[AUTO] = float(step_size == "alpha_bounds"), float(step_size == "auto")
        p[ALPHA], p[EPSILON], p[META_STEP], p[TAU], p[START] = alpha, epsilon, meta_step, tau, start

    def set_inputs(self, shrink: np.ndarray, low: np.ndarray, inv_range: np.ndarray) -> None:
        """The basis' per-function step divisors and the scaler's ``low`` and ``1 / (high - low)``
        (:class:`~sb3_mawb.bases.scaling.ObservationScaler`) that the step scales observations with."""
        self._repack(shrink=shrink, low=np.asarray(low, float), inv_range=np.asarray(inv_range, float))

    def set_n_envs(self, n: int) -> None:
        """Keep ``n`` trace stores, one per environment: the first ``n`` stay, new ones start with no trace."""
        if n != len(self.trace_sets):
            self._release_sets()
            self._repack(n_envs=int(n))

    def _release_sets(self) -> None:
        """Detach every attached active set (its ``part`` becomes -1: held by no learner's arenas)."""
        for active in self._sets:
            active.part = -1
        self._sets = []

    def apply(self, growth: Growth, capacity: int, shrink: np.ndarray | None = None) -> None:
        """Apply one adaptation step's changes (see :class:`~sb3_mawb.bases.base.Growth`) to the weights and every
        environment's traces, Q unchanged by splits.

        :param growth: what changed.
        :param capacity: the basis' capacity after the change.
        :param shrink: the basis' step divisors after the change (None: they stay, new ids get 1).
        """
        if capacity > self.capacity or (shrink is not None and shrink.shape[0] != self._shrink.shape[0]):
            self._repack(capacity=capacity, shrink=shrink)
        w = self.weights
        for target, source, coef in growth.transfers:
            w[target] += coef * w[source]
        for removed in growth.removed:
            w[removed] = 0.0
            for traces in self.trace_sets:
                traces.drop_function(removed)
        if self.step_sizes:
            for added in growth.added:
                self.log_alpha[added] = np.nan
                self.h[added] = 0.0
                self.eta[added] = 0.0

    def first_action(self, obs: np.ndarray, active: ActiveSet, uniforms: np.ndarray, u: int) -> tuple[int, int]:
        """Scale ``obs`` into ``active`` (one of the :meth:`attach`-ed sets), find its functions (unless its basis
        has no compiled search: then it was filled) and choose the epsilon-greedy action with ``uniforms[u],
        uniforms[u + 1]``; return ``(action, clip flag)`` (see :func:`~sb3_mawb.sarsa.kernels.first_action`)."""
        if active.part < 0 or self._sets[active.part] is not active:
            raise ValueError("first_action takes one of the active sets given to attach; attach the sets first.")
        if self._version != active.basis.version:
            self._place()
        return first_action(obs, self.ints, self.floats, uniforms, active.part, u)

    def step(
        self, obs: np.ndarray, cur: ActiveSet, a0: int, reward: float, mode: int, uniforms: np.ndarray, u: int
    ) -> int:
        """Learn the transition ``(s, a0, reward, s')`` of the environment whose pair of :meth:`attach`-ed sets
        holds ``cur`` (the set of s) with the raw ``obs`` of s' (found into the pair's other set); return ``a' *
        ACTION`` plus flags, or a negative code (:func:`~sb3_mawb.sarsa.kernels.transition`, whose ``mode`` bits
        say whether to bootstrap, whether the episode ends and whether s' is already found); :attr:`delta` and
        :attr:`step_alpha` are the step's TD error and step size. After the basis grew, the sets are placed anew
        first."""
        if self._version != cur.basis.version:
            self._place()
        return transition(obs, self.ints, self.floats, uniforms, cur.part, a0, reward, mode, u)

    def q_values(self, idx: np.ndarray, val: np.ndarray, own: np.ndarray, n: int, out: np.ndarray) -> np.ndarray:
        """``Q(s, .)`` into ``out`` from the active functions of s (ids, values, owners)."""
        q_values(self.weights, idx, val, own, n, out)
        return out

    def get_state(self) -> dict[str, np.ndarray]:
        """The per-(function, action) step sizes (empty without them); weights and traces travel on their own."""
        if not self.step_sizes:
            return {}
        return {"log_alpha": self.log_alpha.copy(), "h": self.h.copy(), "eta": self.eta.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`get_state` returned (the same capacity)."""
        for name in ("log_alpha", "h", "eta"):
            if name in state:
                value = np.asarray(state[name], dtype=np.float64)
                if value.shape != self.weights.shape:
                    raise ValueError(f"Saved {name} has shape {value.shape}, the weights {self.weights.shape}.")
                getattr(self, name)[:] = value
