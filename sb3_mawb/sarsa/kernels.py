"""Compiled per-step kernels of linear Sarsa(lambda): Q, action selection, sparse traces, alpha bounds (sec. 2.3.1)."""

from __future__ import annotations

import numpy as np
from numba import njit

from sb3_mawb.bases.growable import grown
from sb3_mawb.sarsa.step_size import auto_step

#: a TD step size times error above this makes the update check, before writing, that no weight overflows
LARGE_STEP = 1e10
#: ``(log_alpha, h, eta, xhat)`` placeholders for :func:`sarsa_step` when the step size is not ``"auto"``
NO_AUTO = (np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1))


class TraceStore:
    """The nonzero eligibility traces, kept as a list of ``(function id, action, value)`` entries.

    ``pos[i, a]`` is the entry of ``(i, a)`` or -1. Entries below ``trace_threshold`` in magnitude are dropped,
    so a step costs the number of live traces, not the number of weights.

    :param capacity: the number of function ids.
    :param n_actions: the number of actions.
    """

    def __init__(self, capacity: int, n_actions: int) -> None:
        self.n_actions = int(n_actions)
        self.ids = np.zeros(capacity * n_actions, dtype=np.int64)
        self.actions = np.zeros(capacity * n_actions, dtype=np.int64)
        self.values = np.zeros(capacity * n_actions, dtype=np.float64)
        self.pos = -np.ones((capacity, n_actions), dtype=np.int64)
        self.count = np.zeros(1, dtype=np.int64)

    @property
    def capacity(self) -> int:
        """The number of function ids traces can be held for."""
        return self.pos.shape[0]

    def ensure_capacity(self, capacity: int) -> None:
        """Grow (keeping live entries) so that ids up to ``capacity - 1`` fit."""
        if capacity <= self.capacity:
            return
        size = capacity * self.n_actions
        self.ids = grown(self.ids, size, 0)
        self.actions = grown(self.actions, size, 0)
        self.values = grown(self.values, size, 0.0)
        self.pos = grown(self.pos, capacity, -1)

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


@njit(cache=True)
def clear_traces(tr_ids, tr_actions, pos, count):  # pragma: no cover - compiled
    """Drop every trace entry."""
    for p in range(count[0]):
        pos[tr_ids[p], tr_actions[p]] = -1
    count[0] = 0


@njit(cache=True)
def remove_entry(tr_ids, tr_actions, tr_values, pos, count, p):  # pragma: no cover - compiled
    """Remove trace entry ``p``, moving the last entry into its place so the list stays compact."""
    last = count[0] - 1
    pos[tr_ids[p], tr_actions[p]] = -1
    if p != last:
        tr_ids[p] = tr_ids[last]
        tr_actions[p] = tr_actions[last]
        tr_values[p] = tr_values[last]
        pos[tr_ids[p], tr_actions[p]] = p
    count[0] = last


@njit(cache=True)
def drop_traces_of(tr_ids, tr_actions, tr_values, pos, count, function_id):  # pragma: no cover - compiled
    """Remove the entries of ``function_id`` (every action)."""
    for a in range(pos.shape[1]):
        if pos[function_id, a] >= 0:
            remove_entry(tr_ids, tr_actions, tr_values, pos, count, pos[function_id, a])


@njit(cache=True)
def q_values(weights, idx, val, own, n, q):  # pragma: no cover - compiled
    """``q[a] = sum_j weights[idx[j], a] * val[j]``: the linear Q of every action (section 2.4).

    A function owned by one action (``own[j] >= 0``, a per-action basis) has weight 0 for every other action, so it
    adds to that action's value only; ``own[j] = -1`` (shared, every fixed basis) adds to all.
    """
    q[:] = 0.0
    for j in range(n):
        o = own[j]
        if o >= 0:
            q[o] += weights[idx[j], o] * val[j]
        else:
            for a in range(weights.shape[1]):
                q[a] += weights[idx[j], a] * val[j]


@njit(cache=True)
def greedy_random_ties(q, u) -> int:  # pragma: no cover - compiled
    """The ``floor(u * n_ties)``-th maximiser of ``q``: greedy with ties broken by the uniform ``u``."""
    best = q[0]
    n_ties = 0
    for a in range(q.shape[0]):
        if q[a] > best:
            best = q[a]
            n_ties = 1
        elif q[a] == best:
            n_ties += 1
    pick = min(int(u * n_ties), n_ties - 1)
    for a in range(q.shape[0]):
        if q[a] == best:
            if pick == 0:
                return a
            pick -= 1
    return 0


@njit(cache=True)
def epsilon_greedy(q, epsilon, u_explore, u_pick) -> int:  # pragma: no cover - compiled
    """Epsilon-greedy over ``q`` with random tie-breaking, from two uniforms of a seeded RNG (section 3.5.1)."""
    n_actions = q.shape[0]
    if u_explore < epsilon:
        return min(int(u_pick * n_actions), n_actions - 1)
    return greedy_random_ties(q, u_pick)


@njit(cache=True)
def select_action(weights, idx, val, own, n, epsilon, u_explore, u_pick, q) -> int:  # pragma: no cover - compiled
    """Q of every action into ``q``, then the epsilon-greedy action."""
    q_values(weights, idx, val, own, n, q)
    return epsilon_greedy(q, epsilon, u_explore, u_pick)


@njit(cache=True)
def sarsa_step(
    weights, shrink, tr_ids, tr_actions, tr_values, pos, count, idx0, val0, own0, n0, a0, reward, idx1, val1, n1,
    a1, bootstrap, end_episode, gamma, lam, threshold, replacing, alpha_bounds, alpha, auto, log_alpha, h, eta, xhat,
    theta, tau, start,
):  # pragma: no cover - compiled  # fmt: skip
    """One Sarsa(lambda) update for the transition ``(s, a0, reward, s', a1)``; return ``(delta, alpha, ok)``.

    ``delta = r + gamma Q(s', a1) - Q(s, a0)`` (``r - Q(s, a0)`` when not ``bootstrap``, i.e. on termination);
    traces ``e <- gamma lambda e + phi(s)`` on ``a0`` (accumulating) or ``e = phi(s)`` (replacing), for the functions
    of ``a0`` (shared or owned by it); with alpha bounds (Dabney & Barto 2012) ``c = (gamma phi(s', a1) - phi(s,
    a0)) . (e / shrink)`` and ``alpha <- min(alpha, 1 / |c|)`` when ``c < 0``; then ``w <- w + (alpha / shrink)
    delta e``. Traces decay by ``gamma lambda`` after the update and are cleared when ``end_episode``.

    With ``auto`` the step sizes are per (function, action), AutoTIDBD with Autostep's normaliser
    (:func:`sb3_mawb.sarsa.step_size.auto_step`, arrays ``log_alpha``, ``h``, ``eta`` shaped like the weights, the
    scratch ``xhat``, meta step ``theta``, time constant ``tau`` and start fraction ``start``); otherwise pass
    :data:`NO_AUTO`'s arrays.

    ``ok`` is False, with no weight written, when delta is not finite or the update would overflow a weight
    (divergence): the weights stay the last finite ones.
    """
    q_sa = 0.0
    for j in range(n0):
        q_sa += weights[idx0[j], a0] * val0[j]
    q_next = 0.0
    if bootstrap:
        for j in range(n1):
            q_next += weights[idx1[j], a1] * val1[j]
    delta = reward + gamma * q_next - q_sa
    if not np.isfinite(delta):
        return delta, alpha, False
    # e <- gamma lambda e (done at the end of the previous step) + phi(s) on a0
    for j in range(n0):
        if own0[j] >= 0 and own0[j] != a0:
            continue
        i = idx0[j]
        p = pos[i, a0]
        if p < 0:
            p = count[0]
            count[0] += 1
            pos[i, a0] = p
            tr_ids[p] = i
            tr_actions[p] = a0
            tr_values[p] = val0[j]
        elif replacing:
            tr_values[p] = val0[j]
        else:
            tr_values[p] += val0[j]
    if auto:
        auto_step(
            weights, shrink, tr_ids, tr_actions, tr_values, pos, count, idx0, val0, own0, n0, a0, idx1, val1, n1, a1,
            bootstrap, gamma, delta, log_alpha, h, eta, xhat, theta, tau, start,
        )  # fmt: skip
        step = 0.0  # auto_step has moved the weights
    else:
        if alpha_bounds:
            c = 0.0
            if bootstrap:
                for j in range(n1):
                    p = pos[idx1[j], a1]
                    if p >= 0:
                        c += gamma * val1[j] * tr_values[p] / shrink[idx1[j]]
            for j in range(n0):
                p = pos[idx0[j], a0]
                if p >= 0:
                    c -= val0[j] * tr_values[p] / shrink[idx0[j]]
            if c < 0.0 and -1.0 / c < alpha:
                alpha = -1.0 / c
        step = alpha * delta
        if abs(step) > LARGE_STEP:
            for p in range(count[0]):
                if not np.isfinite(weights[tr_ids[p], tr_actions[p]] + step / shrink[tr_ids[p]] * tr_values[p]):
                    return delta, alpha, False
    decay = gamma * lam
    p = 0
    while p < count[0]:
        if not auto:
            i = tr_ids[p]
            weights[i, tr_actions[p]] += step / shrink[i] * tr_values[p]
        tr_values[p] *= decay
        if abs(tr_values[p]) < threshold:
            remove_entry(tr_ids, tr_actions, tr_values, pos, count, p)
        else:
            p += 1
    if end_episode:
        clear_traces(tr_ids, tr_actions, pos, count)
    return delta, alpha, True


@njit(cache=True)
def learn_step(
    weights, shrink, tr_ids, tr_actions, tr_values, pos, count, log_alpha, h, eta, xhat, idx0, val0, own0, n0, a0,
    reward, idx1, val1, own1, n1, bootstrap, end_episode, gamma, lam, threshold, replacing, alpha_bounds, auto, theta,
    tau, start, alpha, epsilon, u_explore, u_pick, q,
):  # pragma: no cover - compiled  # fmt: skip
    """The learner's step after the features of s': the epsilon-greedy ``a'`` at s' (when ``bootstrap``), then
    :func:`sarsa_step`; return ``(a', delta, alpha, ok)``. One compiled call instead of two: the step's cost is
    mostly the per-argument price of entering compiled code."""
    a1 = 0
    if bootstrap:
        a1 = select_action(weights, idx1, val1, own1, n1, epsilon, u_explore, u_pick, q)
    delta, alpha, ok = sarsa_step(
        weights, shrink, tr_ids, tr_actions, tr_values, pos, count, idx0, val0, own0, n0, a0, reward, idx1, val1, n1,
        a1, bootstrap, end_episode, gamma, lam, threshold, replacing, alpha_bounds, alpha, auto, log_alpha, h, eta,
        xhat, theta, tau, start,
    )  # fmt: skip
    return a1, delta, alpha, ok
