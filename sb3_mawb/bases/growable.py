"""Growable flat arrays: the one capacity-doubling routine of the package (amortised O(1) growth off the hot path)."""

from __future__ import annotations

import numpy as np


def grown(array: np.ndarray, size: int, fill: float | int = 0) -> np.ndarray:
    """``array`` itself if it has at least ``size`` rows, else a copy enlarged by capacity doubling (at least 16
    rows); the new rows hold ``fill``.

    :param array: an array of any shape; rows are its first axis.
    :param size: the number of rows needed.
    :param fill: the value of the added rows.
    """
    if size <= array.shape[0]:
        return array
    new_len = max(int(size), 2 * array.shape[0], 16)
    out = np.full((new_len, *array.shape[1:]), fill, dtype=array.dtype)
    out[: array.shape[0]] = array
    return out


def restored(saved: np.ndarray, dtype: type, min_rows: int, fill: float | int = 0) -> np.ndarray:
    """A saved array as a fresh, writable array of ``dtype`` with at least ``min_rows`` rows (for ``set_state``)."""
    arr = np.array(saved, dtype=dtype, copy=True)
    return grown(arr, max(int(min_rows), 1), fill)
