"""``step_size="auto"``: a step size per (function, action) that needs no tuning (docs/ALGORITHMS.md section 5)."""

from __future__ import annotations

import math

from numba import njit

#: AutoTIDBD's meta step size theta and normaliser time constant tau (Kearney et al. 2019, Mahmood et al. 2012).
#: theta = 0 keeps the start values, shrunk only by the normaliser. From AUTO_START on MountainCar-v0 (fixed
#: B-spline o2 s2 / o4 s2 / Fourier o3, epsilon 0, mean of the last 10 of 400 episodes, 10 seeds), theta = 0.001
#: changed the return by -9 / +5 / -1 and theta = 0.01 by -65 / -40 / -30
DEFAULT_META_STEP = 0.0
DEFAULT_TAU = 1e4
#: a new (function, action) starts at ``AUTO_START / ||phi(s)||^2``, a tenth of the normalised-LMS step that would
#: move Q(s, a) by the whole TD error (the ``auto_step_start`` keyword). 1 lost 10-20 to the best constant step size
#: on MountainCar-v0 at gamma 1, epsilon 0, where a function's accumulating trace builds up to 1 / (1 - gamma lambda)
#: = 10 times its value; there 0.005-0.02 reached the best constant. With the default exploration and gamma 0.99,
#: 0.01 learns too slowly where values are large: on CartPole-v1 (fixed B-spline o2 s2, 25,000 steps, 2 seeds) 0.1
#: reached 435 and 500 where 0.01 reached 172, and on MountainCar-v0 -153 and -145 against -134
#: (docs/benchmarks/defaults.md); 1 fell back to 356 and 168 on CartPole-v1
AUTO_START = 0.1


@njit(cache=True)
def auto_step(
    weights, shrink, tr_ids, tr_actions, tr_values, pos, count, idx0, val0, own0, n0, a0, idx1, val1, n1, a1, bootstrap,
    gamma, delta, log_alpha, h, eta, xhat, theta, tau, start,
):  # pragma: no cover - compiled  # fmt: skip
    """AutoTIDBD (Kearney, Veeriah, Travnik, Pilarski & Sutton 2019; Autostep's normaliser from Mahmood, Sutton,
    Degris & Pilarski 2012): per-(function, action) step sizes ``alpha = exp(log_alpha)``, then the weight update.

    Call it where ``sarsa_step`` applies alpha bounds: after ``e <- gamma lambda e + phi(s)`` on ``a0`` and
    before the traces decay; it replaces ``w <- w + alpha delta e``. For every trace entry p = (i, a), with
    ``x_p = gamma phi(s', a1)_p - phi(s, a0)_p`` (nonzero only for the active pairs):

    - ``eta <- max(|delta e h|, eta - alpha e x (|delta e h| - eta) / tau)``;
    - ``log_alpha += theta delta e h / eta`` (where ``eta > 0``);
    - ``M = max(-sum_p alpha_p e_p x_p, 1)``, ``log_alpha -= log M`` (the step never overshoots the TD error);
    - ``w += alpha delta e``; ``h <- h max(1 + alpha e x, 0) + alpha delta e``.

    Scaling every feature by ``c`` scales ``e, x`` by ``c``, ``h, w`` by ``1 / c`` and ``alpha`` by ``1 / c^2``
    (through its start value), which leaves every other quantity, hence Q, unchanged.

    A (function i, action) whose ``log_alpha`` is NaN is new: at the first step it is active in it starts with
    ``alpha_i = start / (shrink_i sum_j phi_j(s)^2 / shrink_j)``, ``h = 0``, ``eta = 0``: normalised LMS with the
    basis' per-function step scaling (``shrink`` is ``||c||`` for a Fourier term, 1 otherwise, as alpha bounds and
    a constant step size divide by it). The caller marks every row of a new, split or conjoined function NaN
    (split children too: their weights are new, the parent's history is not theirs).

    :param weights, log_alpha, h, eta: ``(capacity, n_actions)`` float64 arrays, updated in place.
    :param shrink: the basis' per-function step divisors (``Basis.shrink``), fixed: not scaled with the features.
    :param own0: the owners of the functions active at s (-1: shared), as the learner's other kernels take them.
    :param xhat: scratch float64 array of at least ``2 count[0]`` entries (each entry's ``x``, then its step size).
    :param theta: the meta step size (:data:`DEFAULT_META_STEP`); ``tau``: the normaliser's time constant.
    :param start: the start fraction :data:`AUTO_START`.
    :return: ``M``, the normaliser of this step.
    """
    m = count[0]
    for p in range(m):
        xhat[p] = 0.0
    phi_sq = 0.0
    for j in range(n0):
        if own0[j] < 0 or own0[j] == a0:  # the functions of action a0 (a per-action basis owns each function)
            phi_sq += val0[j] * val0[j] / shrink[idx0[j]]
    for j in range(n0):
        i = idx0[j]
        if (own0[j] < 0 or own0[j] == a0) and math.isnan(log_alpha[i, a0]) and phi_sq > 0.0:
            log_alpha[i, a0] = math.log(start) - math.log(phi_sq) - math.log(shrink[i])
            h[i, a0] = 0.0
            eta[i, a0] = 0.0
    if bootstrap:
        for j in range(n1):
            p = pos[idx1[j], a1]
            if p >= 0:
                xhat[p] += gamma * val1[j]
    for j in range(n0):
        p = pos[idx0[j], a0]
        if p >= 0:
            xhat[p] -= val0[j]
    c = 0.0
    for p in range(m):
        i = tr_ids[p]
        a = tr_actions[p]
        e = tr_values[p]
        alpha = math.exp(log_alpha[i, a])
        g = delta * e * h[i, a]
        ag = abs(g)
        eta[i, a] = max(ag, eta[i, a] - alpha * e * xhat[p] * (ag - eta[i, a]) / tau)
        if eta[i, a] > 0.0:
            meta = theta * g / eta[i, a]
            log_alpha[i, a] += meta
            if meta != 0.0:  # theta 0 (the default) moves no log_alpha: its exp is the alpha above, bit for bit
                alpha = math.exp(log_alpha[i, a])
        xhat[m + p] = alpha
        c -= alpha * e * xhat[p]
    norm = c if c > 1.0 else 1.0
    shift = math.log(norm)
    for p in range(m):
        i = tr_ids[p]
        a = tr_actions[p]
        e = tr_values[p]
        log_alpha[i, a] -= shift
        alpha = xhat[m + p] if shift == 0.0 else math.exp(log_alpha[i, a])  # no overshoot (M = 1): alpha stays
        weights[i, a] += alpha * delta * e
        decay_h = 1.0 + alpha * e * xhat[p]
        h[i, a] = h[i, a] * (decay_h if decay_h > 0.0 else 0.0) + alpha * delta * e
    return norm
