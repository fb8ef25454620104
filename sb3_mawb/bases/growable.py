"""Growable flat arrays: the one capacity-doubling routine of the package (amortised O(1) growth off the hot path)."""

from __future__ import annotations

import numpy as np


def grown(array: np.ndarray, size: int, fill: float | int = 0, axis: int = 0) -> np.ndarray:
    """``array`` itself if it has at least ``size`` rows, else a copy enlarged by capacity doubling (at least 16
    rows); the new rows hold ``fill``.

    :param array: an array of any shape; rows are its axis ``axis`` (the first by default; the last for a block of
        fields, one field a row, whose rows stay contiguous).
    :param size: the number of rows needed.
    :param fill: the value of the added rows.
    :param axis: the axis that grows.
    """
    length = array.shape[axis]
    if size <= length:
        return array
    shape = list(array.shape)
    shape[axis] = max(int(size), 2 * length, 16)
    out = np.full(shape, fill, dtype=array.dtype)
    out[(slice(None),) * (axis % array.ndim) + (slice(0, length),)] = array
    return out


def restored(saved: np.ndarray, dtype: type, min_rows: int, fill: float | int = 0) -> np.ndarray:
    """A saved array as a fresh, writable array of ``dtype`` with at least ``min_rows`` rows (for ``set_state``)."""
    arr = np.array(saved, dtype=dtype, copy=True)
    return grown(arr, max(int(min_rows), 1), fill)
