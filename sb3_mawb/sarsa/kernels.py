"""Compiled per-step kernels of linear Sarsa(lambda): Q, action selection, sparse traces, alpha bounds (sec. 2.3.1)."""

from __future__ import annotations

import numpy as np
from numba import njit

from sb3_mawb.bases.active import active_functions
from sb3_mawb.bases.base import KERNEL_NONE
from sb3_mawb.bases.growable import part1, part2
from sb3_mawb.bases.scaling import scale_into
from sb3_mawb.sarsa.step_size import auto_step

#: a TD step size times error above this makes the update check, before writing, that no weight passes
#: :data:`MAX_WEIGHT`
LARGE_STEP = 1e10
#: a weight beyond this in magnitude is divergence: the update is refused before writing it, so that Q, a sum of
#: thousands of weights times values, stays finite too (a finite weight near 1e307 would not keep Q finite)
MAX_WEIGHT = 1e100
#: ``(log_alpha, h, eta, xhat)`` placeholders for :func:`sarsa_step` when the step size is not ``"auto"``
NO_AUTO = (np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1))


@njit(cache=True)
def clear_traces(tr_ids, tr_actions, pos, count):  # pragma: no cover - compiled
    """Drop every trace entry."""
    for p in range(count[0]):
        pos[tr_ids[p], tr_actions[p]] = -1
    count[0] = 0


@njit(cache=True)
def remove_entry(tr_ids, tr_actions, tr_values, pos, n, p):  # pragma: no cover - compiled
    """Remove trace entry ``p`` of the ``n`` entries, moving the last entry into its place so the list stays
    compact; return the new number of entries (the caller keeps it: a count in the arena would be read again after
    every write to the traces, which share its arena)."""
    last = n - 1
    pos[tr_ids[p], tr_actions[p]] = -1
    if p != last:
        tr_ids[p] = tr_ids[last]
        tr_actions[p] = tr_actions[last]
        tr_values[p] = tr_values[last]
        pos[tr_ids[p], tr_actions[p]] = p
    return last


@njit(cache=True)
def drop_traces_of(tr_ids, tr_actions, tr_values, pos, count, function_id):  # pragma: no cover - compiled
    """Remove the entries of ``function_id`` (every action)."""
    for a in range(pos.shape[1]):
        if pos[function_id, a] >= 0:
            count[0] = remove_entry(tr_ids, tr_actions, tr_values, pos, count[0], pos[function_id, a])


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
    theta, tau, start, unit_shrink,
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

    ``unit_shrink`` says every ``shrink`` is 1 (every basis but Fourier's): the divisions are skipped, which leaves
    every number as it was (``x / 1.0 == x``) and spares the trace sweep a random read and a division per entry.
    The sweep updates every entry first and then drops those below ``threshold`` in a second pass that visits them
    in the same order as one fused pass would (a moved-in last entry is checked at the place it moved to), so the
    entries stay in the same order too: with 9,600 live traces (Acrobot-v1, B-spline o2 s2) the two plain loops
    took a replayed step from 143 to 114-122 us (docs/benchmarks/throughput.md).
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
                        term = gamma * val1[j] * tr_values[p]
                        c += term if unit_shrink else term / shrink[idx1[j]]
            for j in range(n0):
                p = pos[idx0[j], a0]
                if p >= 0:
                    term = val0[j] * tr_values[p]
                    c -= term if unit_shrink else term / shrink[idx0[j]]
            if c < 0.0 and -1.0 / c < alpha:
                alpha = -1.0 / c
        step = alpha * delta
        if abs(step) > LARGE_STEP:
            for p in range(count[0]):
                if not abs(weights[tr_ids[p], tr_actions[p]] + step / shrink[tr_ids[p]] * tr_values[p]) <= MAX_WEIGHT:
                    return delta, alpha, False
    decay = gamma * lam
    m = count[0]
    if auto:
        for p in range(m):
            tr_values[p] *= decay
    elif unit_shrink:
        for p in range(m):
            e = tr_values[p]  # read once: the weights share the arena, so a read after their write would be redone
            weights[tr_ids[p], tr_actions[p]] += step * e
            tr_values[p] = e * decay
    else:
        for p in range(m):
            i = tr_ids[p]
            e = tr_values[p]
            weights[i, tr_actions[p]] += step / shrink[i] * e
            tr_values[p] = e * decay
    p = 0
    while p < m:
        if abs(tr_values[p]) < threshold:
            m = remove_entry(tr_ids, tr_actions, tr_values, pos, m, p)
        else:
            p += 1
    count[0] = m
    if end_episode:
        clear_traces(tr_ids, tr_actions, pos, count)
    return delta, alpha, True


#: entries of the learner's parameter block (:class:`~sb3_mawb.sarsa.sarsa_lambda.SarsaLambda`): the
#: hyperparameters, then what :func:`transition` leaves there: the last step's TD error and step size, the sum of
#: ``|delta|`` and the number of steps since the logs last read them
GAMMA, LAMBDA, THRESHOLD, REPLACING, ALPHA_BOUNDS, AUTO, META_STEP, TAU, START, ALPHA, EPSILON = range(11)
#: 1 when every step divisor (the basis' ``shrink``) is 1, set with them
UNIT_SHRINK = 11
DELTA, STEP_ALPHA, TD_ABS_SUM, TD_COUNT, N_PARAMS = range(12, 17)
#: bits of a transition's ``mode``: bootstrap from s' (not a termination), the episode ends, s' is already found
BOOTSTRAP, END, FOUND = 1, 2, 4
#: a transition's result ``a' * ACTION + flags`` with the flags: s' was clipped to the unit cube, the step size
#: moved; a negative result: s' was not finite (:data:`NOT_FINITE`, nothing changed) or the update diverged
#: (:data:`DIVERGED`, no weight written). One integer: a tuple costs more to return than the step's arithmetic
CLIPPED, ALPHA_MOVED, ACTION = 1, 2, 4
NOT_FINITE, DIVERGED = -1, -2
#: the learner's int parts: the layout (its entries ``M_*``: the number of environments, of active sets and the
#: kind of the basis' search), per environment four trace parts (ids, actions, ``pos``, count), per active set its
#: ints and its atom query's ints, then the basis' search ints (last: they change with every growth)
META, M_ENVS, M_SETS, M_KIND = 0, 0, 1, 2
#: the learner's float parts, numbered from the first after the int parts: these, one trace value part per
#: environment, per active set its floats and its atom query's floats, then the basis' search floats
P_PARAMS, P_WEIGHTS, P_LOG_ALPHA, P_H, P_ETA, P_XHAT, P_SHRINK, P_LOW, P_INV_RANGE, P_Q, P_VALUES = range(11)


@njit(cache=True)
def _float_base(l_ints):  # pragma: no cover - compiled
    """The number of the learner's first float part (after ``2 + 4 n_envs + 2 n_sets`` int parts)."""
    meta = part1(l_ints, l_ints, META)
    return 2 + 4 * meta[M_ENVS] + 2 * meta[M_SETS]


@njit(cache=True)
def _active_set(l_ints, l_floats, j):  # pragma: no cover - compiled
    """Active set ``j``'s ``(count and ids and owners, s and values)`` parts and its query's ``(ints, floats)``."""
    n_envs = part1(l_ints, l_ints, META)[M_ENVS]
    i = 1 + 4 * n_envs + 2 * j
    f = _float_base(l_ints) + P_VALUES + n_envs + 2 * j
    return (
        part1(l_ints, l_ints, i), part1(l_floats, l_ints, f), part1(l_ints, l_ints, i + 1),
        part1(l_floats, l_ints, f + 1),
    )  # fmt: skip


@njit(cache=True)
def _scale_and_find(obs, l_ints, l_floats, set_ints, set_floats, q_ints, q_floats):  # pragma: no cover - compiled
    """Scale the raw observation ``obs`` into the active set's ``s`` and find its active functions with the basis'
    search in the learner's arenas; return :func:`~sb3_mawb.bases.scaling.scale_into`'s clip flag (-1: not finite,
    nothing found)."""
    meta = part1(l_ints, l_ints, META)
    search = 2 * meta[M_SETS]  # the search's parts follow the sets'
    base = _float_base(l_ints)
    low = part1(l_floats, l_ints, base + P_LOW)
    d = low.shape[0]
    m = (set_ints.shape[0] - 1) // 2
    s = set_floats[:d]
    clipped = scale_into(obs, low, part1(l_floats, l_ints, base + P_INV_RANGE), s)
    if clipped >= 0:
        set_ints[0] = active_functions(
            meta[M_KIND], s, part1(l_ints, l_ints, 1 + 4 * meta[M_ENVS] + search),
            part1(l_floats, l_ints, base + P_VALUES + meta[M_ENVS] + search), q_ints, q_floats, set_ints[1 : 1 + m],
            set_floats[d:], set_ints[1 + m :],
        )  # fmt: skip
    return clipped


@njit(cache=True)
def first_action(obs, l_ints, l_floats, uniforms, j, u):  # pragma: no cover - compiled
    """The first state of an episode: scale ``obs`` into the learner's active set ``j``, find its functions, and
    the epsilon-greedy action from ``uniforms[u], uniforms[u + 1]``; return ``(action, clip flag)`` (flag -1: not
    finite, no action). With a basis' search of kind ``KERNEL_NONE`` the set was filled before the call."""
    set_ints, set_floats, q_ints, q_floats = _active_set(l_ints, l_floats, j)
    clipped = 0
    if part1(l_ints, l_ints, META)[M_KIND] != KERNEL_NONE:
        clipped = _scale_and_find(obs, l_ints, l_floats, set_ints, set_floats, q_ints, q_floats)
        if clipped < 0:
            return 0, clipped
    base = _float_base(l_ints)
    m = (set_ints.shape[0] - 1) // 2
    d = part1(l_floats, l_ints, base + P_LOW).shape[0]
    params = part1(l_floats, l_ints, base + P_PARAMS)
    a = select_action(
        part2(l_floats, l_ints, base + P_WEIGHTS), set_ints[1 : 1 + m], set_floats[d:], set_ints[1 + m :],
        set_ints[0], params[EPSILON], uniforms[u], uniforms[u + 1], part1(l_floats, l_ints, base + P_Q),
    )  # fmt: skip
    return a, clipped


@njit(cache=True)
def transition(obs, l_ints, l_floats, uniforms, cur, a0, reward, mode, u):  # pragma: no cover - compiled
    """One transition ``(s, a0, reward, s')`` in one compiled call (section 2.3.1): s is the learner's active set
    ``cur``, s' goes into the other set of its pair (``cur ^ 1``; the pair ``cur // 2`` is the environment's, whose
    traces learn). Scale ``obs`` (s') and find its active functions (unless ``mode`` says s' was found, or there
    is no s' to bootstrap from), the epsilon-greedy ``a'`` at s' from ``uniforms[u], uniforms[u + 1]``, then
    :func:`sarsa_step`. Return ``a' * ACTION`` plus the flags :data:`CLIPPED` and :data:`ALPHA_MOVED`, or
    :data:`NOT_FINITE` (``obs`` is not finite, nothing changed) or :data:`DIVERGED` (no weight written); the TD
    error and step size go to the parameter block (``DELTA``, ``STEP_ALPHA``; ``ALPHA`` too when the update was
    written, and the sums ``TD_ABS_SUM``, ``TD_COUNT``).

    Everything the step reads but ``obs`` and the uniforms lives in the learner's two arenas
    (:class:`~sb3_mawb.sarsa.sarsa_lambda.SarsaLambda`: its state, the basis' search, the active sets and their
    atom queries): entering compiled code costs per argument, about 120 ns an array.
    """
    env = cur >> 1
    base = _float_base(l_ints)
    params = part1(l_floats, l_ints, base + P_PARAMS)
    alpha = params[ALPHA]
    bootstrap = (mode & BOOTSTRAP) != 0
    cur_ints, cur_floats, _, _ = _active_set(l_ints, l_floats, cur)
    nxt_ints, nxt_floats, q_ints, q_floats = _active_set(l_ints, l_floats, cur ^ 1)
    clipped = 0
    if not bootstrap:
        nxt_ints[0] = 0
    elif (mode & FOUND) == 0:
        clipped = _scale_and_find(obs, l_ints, l_floats, nxt_ints, nxt_floats, q_ints, q_floats)
        if clipped < 0:
            return NOT_FINITE
    d = part1(l_floats, l_ints, base + P_LOW).shape[0]
    m0 = (cur_ints.shape[0] - 1) // 2
    m1 = (nxt_ints.shape[0] - 1) // 2
    idx0, own0, val0 = cur_ints[1 : 1 + m0], cur_ints[1 + m0 :], cur_floats[d:]
    idx1, own1, val1 = nxt_ints[1 : 1 + m1], nxt_ints[1 + m1 :], nxt_floats[d:]
    n1 = nxt_ints[0]
    weights = part2(l_floats, l_ints, base + P_WEIGHTS)
    a1 = 0
    if bootstrap:
        a1 = select_action(
            weights, idx1, val1, own1, n1, params[EPSILON], uniforms[u], uniforms[u + 1],
            part1(l_floats, l_ints, base + P_Q),
        )  # fmt: skip
    t = 1 + 4 * env
    delta, step_alpha, ok = sarsa_step(
        weights, part1(l_floats, l_ints, base + P_SHRINK), part1(l_ints, l_ints, t), part1(l_ints, l_ints, t + 1),
        part1(l_floats, l_ints, base + P_VALUES + env), part2(l_ints, l_ints, t + 2), part1(l_ints, l_ints, t + 3),
        idx0, val0, own0, cur_ints[0], a0, reward, idx1, val1, n1, a1, bootstrap, (mode & END) != 0,
        params[GAMMA], params[LAMBDA], params[THRESHOLD], params[REPLACING] != 0.0, params[ALPHA_BOUNDS] != 0.0,
        alpha, params[AUTO] != 0.0, part2(l_floats, l_ints, base + P_LOG_ALPHA), part2(l_floats, l_ints, base + P_H),
        part2(l_floats, l_ints, base + P_ETA), part1(l_floats, l_ints, base + P_XHAT), params[META_STEP],
        params[TAU], params[START], params[UNIT_SHRINK] != 0.0,
    )  # fmt: skip
    params[DELTA] = delta
    params[STEP_ALPHA] = step_alpha
    if not ok:
        return DIVERGED
    params[TD_ABS_SUM] += abs(delta)
    params[TD_COUNT] += 1.0
    result = a1 * ACTION + clipped
    if step_alpha != alpha:
        params[ALPHA] = step_alpha
        result += ALPHA_MOVED
    return result
