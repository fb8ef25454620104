"""Relevance, absolute error and observed error as running sums readable in every variant (chapter 4)."""

from __future__ import annotations

import numpy as np
from numba import njit

#: the relevance variants (SPEC section 6): plain mean (eq. 4.1), sample-attenuated (eq. 4.3), decayed (EWMA
#: started at 0, eq. 4.4 without the attenuation), both (eq. 4.4)
VARIANTS = {"plain": 0, "attenuated": 1, "decayed": 2, "both": 3}
#: columns of one measure's running sums: sample count T, plain sum S, decayed sum N = sum eps^(T-t) x_t
COL_T, COL_S, COL_N = 0, 1, 2
#: columns per measure
WIDTH = 3


def variant_code(name: str) -> int:
    """The integer code of a relevance variant name; a ValueError naming the valid ones otherwise."""
    if name not in VARIANTS:
        raise ValueError(f"relevance must be one of {list(VARIANTS)}, got {name!r}.")
    return VARIANTS[name]


def check_decay(decay: float) -> float:
    """The EWMA weight ``eps`` of eq. 4.4 as a float; a ValueError unless ``0 <= eps < 1``."""
    if not 0.0 <= decay < 1.0:
        raise ValueError(f"decay must be in [0, 1), got {decay}.")
    return float(decay)


@njit(cache=True)
def update_measure(stats: np.ndarray, row: int, col: int, x: float, eps: float) -> None:
    """Add the sample ``x`` to the measure at ``stats[row, col:col+3]``: ``T += 1``, ``S += x``, ``N = eps N + x``."""
    stats[row, col + COL_T] += 1.0
    stats[row, col + COL_S] += x
    stats[row, col + COL_N] = eps * stats[row, col + COL_N] + x


@njit(cache=True)
def read_measure(t: float, s: float, n: float, omega: float, variant: int, eps: float) -> float:
    """A measure from its sums (SPEC section 6): ``omega * S / T`` (plain, eq. 4.1), times ``(T-1)/T`` when
    attenuated (eq. 4.3); decayed reads ``omega (1 - eps) N`` (eq. 4.4, EWMA started at 0); 0 before any sample."""
    if t <= 0.0:
        return 0.0
    if variant >= 2:
        value = omega * (1.0 - eps) * n
    else:
        value = omega * s / t
    if variant == 1 or variant == 3:
        value *= (t - 1.0) / t
    return value


def measure(stats: np.ndarray, row: int, col: int, omega: float, variant: str, eps: float) -> float:
    """:func:`read_measure` of ``stats[row, col:col+3]`` with the variant given by name."""
    t, s, n = stats[row, col : col + WIDTH]
    return float(read_measure(t, s, n, omega, variant_code(variant), eps))


class MeasureTable:
    """Running sums of several measures per function id, growing with the ids (SPEC section 6).

    ``stats[i, WIDTH * m : WIDTH * (m + 1)]`` holds ``(T, S, N)`` of measure ``m`` of function ``i``; the samples
    are ``delta * phi`` (relevance), ``|delta|`` (absolute error, eq. 4.5) or ``|delta| * phi`` (observed error,
    eq. 4.6), taken only at states inside the function's support.

    :param n_measures: the number of measures per id.
    :param capacity: the initial number of ids.
    """

    def __init__(self, n_measures: int, capacity: int) -> None:
        self.n_measures = int(n_measures)
        self.stats = np.zeros((capacity, WIDTH * self.n_measures))

    def ensure(self, capacity: int) -> None:
        """Hold at least ``capacity`` ids (new rows zero)."""
        if capacity > self.stats.shape[0]:
            new = np.zeros((max(capacity, 2 * self.stats.shape[0]), self.stats.shape[1]))
            new[: self.stats.shape[0]] = self.stats
            self.stats = new

    def read(self, row: int, m: int, omega: float, variant: str, eps: float) -> float:
        """Measure ``m`` of id ``row`` in ``variant``."""
        return measure(self.stats, row, WIDTH * m, omega, variant, eps)
