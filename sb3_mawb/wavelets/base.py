"""The one-dimensional function family interface and the compiled table evaluators (thesis section 3.2)."""

from __future__ import annotations

import abc
import math

import numpy as np
from numba import njit

KIND_BSPLINE = 0
"""Closed-form B-spline father wavelet of ``order``, evaluated exactly by :func:`bspline_value`."""
KIND_TABLE = 1
"""Tabulated on ``[support[0], support[1]]`` and linearly interpolated by :func:`table_value`."""
KIND_PERIODIC = 2
"""Tabulated over one period ``[0, support[1]]``, evaluated at ``u mod period`` by :func:`periodic_value`."""

STATE_UPPER = 1.0 - 1e-12
"""Largest scaled state a basis should pass to the families.

Order-0 B-splines are half-open indicators of ``[0, 1)`` so that the order-0 tiles partition ``[0, 1)``
exactly; the state ``s = 1.0`` would therefore fall outside the last tile. Clipping scaled states to
``[0, STATE_UPPER]`` keeps 1.0 inside the last tile at every resolution up to about ``2**40``.
"""


@njit(cache=True)
def table_value(table: np.ndarray, a: float, b: float, x: float) -> float:
    """Linear interpolation of evenly spaced samples of f on ``[a, b]`` (endpoints included); 0 outside.

    :param table: samples ``f(a + i * (b - a) / (len(table) - 1))``, at least two of them.
    :param a: left end of the support.
    :param b: right end of the support.
    :param x: point of evaluation.
    :return: the interpolated value, or 0 when ``x`` is outside ``[a, b]``.
    """
    if x < a or x > b:
        return 0.0
    n_cells = table.shape[0] - 1
    pos = (x - a) / (b - a) * n_cells
    i = int(math.floor(pos))
    if i >= n_cells:
        return table[n_cells]
    t = pos - i
    return table[i] * (1.0 - t) + table[i + 1] * t


@njit(cache=True)
def periodic_value(table: np.ndarray, period: float, x: float) -> float:
    """Linear interpolation at ``x mod period`` of a function tabulated over one period ``[0, period]``.

    Used by the toroidal Daubechies families (thesis section 3.4): the table holds one period, the
    scaling function followed by its gap, with ``table[0] == table[-1]``.

    :param table: samples over ``[0, period]``, endpoints included.
    :param period: the period P.
    :param x: point of evaluation (any real number).
    :return: the interpolated value of the periodic function at ``x``.
    """
    u = x - period * math.floor(x / period)
    return table_value(table, 0.0, period, u)


@njit(cache=True)
def table_array(table: np.ndarray, a: float, b: float, x: np.ndarray) -> np.ndarray:
    """:func:`table_value` over a flat float64 array ``x``."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = table_value(table, a, b, x[i])
    return out


@njit(cache=True)
def periodic_array(table: np.ndarray, period: float, x: np.ndarray) -> np.ndarray:
    """:func:`periodic_value` over a flat float64 array ``x``."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = periodic_value(table, period, x[i])
    return out


class Family(abc.ABC):
    """A one-dimensional function f on the real line from which a basis builds its atoms (thesis section 3.2).

    An atom at resolution r and translation k is ``c * f(r * x - k)`` with ``c = sqrt(r) / norm``, so that
    it has unit L2 norm on the real line (chapter 4 assumes normal functions). The resolution is
    ``base_resolution * 2**scale``, possibly multiplied further by a basis (tile coding with 6 tiles per
    dimension is the order-0 B-spline at resolution 6).

    Instances are immutable and cached by :func:`sb3_mawb.wavelets.get_family`; they compare equal, hash
    and pickle by their ``key`` (unpickling returns the cached instance).

    Attributes (all set by subclasses):

    - ``name``: canonical registry name (``"bspline"``, ``"bspline_mother"``, ``"db2"``, ``"db3_mother"``).
    - ``order``: B-spline order n, or Daubechies N (vanishing moments; 2N taps).
    - ``variant``: ``"full"``, ``"tailless"`` or ``"toroidal"`` (the last two for Daubechies only).
    - ``kind``: one of ``KIND_BSPLINE``, ``KIND_TABLE``, ``KIND_PERIODIC``.
    - ``support``: ``(a, b)``, f is zero outside it (periodic: one period ``(0, P)``).
    - ``norm``: L2 norm of f on the real line (periodic: over one period).
    - ``base_resolution``: 1 for ordinary families, P for toroidal ones.
    - ``table``: read-only float64 samples of f on the support, evenly spaced, endpoints included (empty for
      ``KIND_BSPLINE``).
    - ``mask``: two-scale coefficients ``h_t`` with ``f(x) = sum_t h_t f(2x - t)`` (eq. 5.1), or None.
    - ``refinable``: ``mask is not None``.
    """

    name: str
    order: int
    variant: str
    kind: int
    support: tuple[float, float]
    norm: float
    base_resolution: int
    table: np.ndarray
    mask: np.ndarray | None

    @property
    def refinable(self) -> bool:
        """Whether f obeys a finite two-scale relation (eq. 5.1), so that a tile can be split."""
        return self.mask is not None

    @property
    def key(self) -> tuple:
        """Identity of the family: ``(name, order, variant, *extra parameters)``."""
        return (self.name, self.order, self.variant)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Family) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)

    def __reduce__(self) -> tuple:
        from sb3_mawb.wavelets.registry import family_from_key

        return (family_from_key, (self.key,))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, order={self.order}, variant={self.variant!r}, "
            f"support={self.support}, norm={self.norm:.6g}, base_resolution={self.base_resolution})"
        )

    @abc.abstractmethod
    def __call__(self, x: np.ndarray | float) -> np.ndarray:
        """Unnormalised f(x), vectorised over ``x``; returns a float64 array of the shape of ``x``."""

    def _check_resolution(self, resolution: int) -> int:
        """Validate a resolution (a positive integer) and return it as an int."""
        if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 1:
            raise ValueError(f"resolution must be a positive integer (base_resolution * 2**scale), got {resolution!r}")
        return int(resolution)

    def normaliser(self, resolution: int) -> float:
        """The constant ``c = sqrt(resolution) / norm`` that gives ``c f(r x - k)`` unit L2 norm."""
        resolution = self._check_resolution(resolution)
        return math.sqrt(resolution) / self.norm

    def atom(self, x: np.ndarray | float, resolution: int, translation: int) -> np.ndarray:
        """The normalised atom ``c * f(resolution * x - translation)`` at ``x`` (vectorised)."""
        c = self.normaliser(resolution)
        return c * self(resolution * np.asarray(x, dtype=np.float64) - translation)

    def translations(self, resolution: int) -> np.ndarray:
        """All integers k with ``f(r x - k)`` not identically zero on (0, 1): ``a + k < r`` and ``b + k > 0``.

        For the B-spline of order n this is ``k = -n, ..., r - 1`` (``2**j + n`` functions at scale j,
        table 3.4); for Daubechies with 2N taps ``k = -(2N - 2), ..., r - 1``.
        """
        resolution = self._check_resolution(resolution)
        a, b = self.support
        k_min = math.floor(-b) + 1
        k_max = math.ceil(resolution - a) - 1
        return np.arange(k_min, k_max + 1, dtype=np.int64)


def readonly(array: np.ndarray) -> np.ndarray:
    """A C-contiguous float64 copy of ``array`` that cannot be written (cached families share tables)."""
    out = np.ascontiguousarray(array, dtype=np.float64).copy()
    out.flags.writeable = False
    return out


def piecewise_linear_energy(table: np.ndarray, a: float, b: float) -> np.ndarray:
    """Cumulative integral of the square of the linear interpolant of ``table`` on ``[a, b]``.

    Exact for the function :func:`table_value` evaluates: on a cell with end values p, q and width h,
    ``integral (p + (q - p) t)^2 = h (p^2 + p q + q^2) / 3``.

    :return: array of ``len(table)`` values; entry i is the energy on ``[a, a + i h]``.
    """
    h = (b - a) / (len(table) - 1)
    p, q = table[:-1], table[1:]
    cells = h * (p * p + p * q + q * q) / 3.0
    return np.concatenate(([0.0], np.cumsum(cells)))
