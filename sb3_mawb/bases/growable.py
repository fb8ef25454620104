"""Flat arrays: the one capacity-doubling routine (amortised O(1) growth off the hot path) and packed arenas."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit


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
    arr: np.ndarray = np.array(saved, dtype=dtype, copy=True)
    return grown(arr, max(int(min_rows), 1), fill)


def bind_rows(owner: object, block: np.ndarray, names: tuple[str, ...], axis: int = 0) -> None:
    """Set ``owner.<name>`` to row ``i`` of ``block`` (column ``i`` with ``axis=1``) for the ``i``-th name: fields
    kept in one array."""
    for i, name in enumerate(names):
        setattr(owner, name, block[i] if axis == 0 else block[:, i])


def restored_rows(state: dict[str, Any], names: tuple[str, ...], dtype: type, n: int, axis: int = 0) -> np.ndarray:
    """The block whose rows (columns with ``axis=1``) are the saved fields ``state[name]`` (``n`` entries each), with
    room for at least one more entry (see :func:`restored`)."""
    return np.stack([restored(np.asarray(state[name]), dtype, n) for name in names], axis=axis)


#: header entries per packed array: its offset in its arena and its shape padded to three axes
PART = 4


def packed(
    ints: list[np.ndarray], floats: list[np.ndarray], room: tuple[int, int] = (0, 0)
) -> tuple[np.ndarray, np.ndarray]:
    """The arrays ``ints`` (int64) and ``floats`` (float64) copied into one int64 and one float64 arena.

    Entering compiled code costs about 120 ns an array argument, so a kernel that reads a dozen arrays takes two
    arenas instead and views its parts with :func:`part1`, :func:`part2` and :func:`part3`. The int arena starts
    with a header: the number of parts, then per part (``ints`` first, then ``floats``, numbered from 0) its offset
    in its arena and its shape padded with ones to three axes. Arrays of up to three axes.

    :param ints: integer arrays, in the order the kernel numbers them.
    :param floats: float arrays, numbered after ``ints``.
    :param room: spare entries at the end of the int and the float arena, for :func:`repacked` to grow the last
        parts into.
    """
    parts = [np.ascontiguousarray(a, dtype=np.int64) for a in ints] + [
        np.ascontiguousarray(a, dtype=np.float64) for a in floats
    ]
    header = np.zeros(1 + PART * len(parts), dtype=np.int64)
    header[0] = len(parts)
    offsets = [header.shape[0], 0]
    for i, a in enumerate(parts):
        if a.ndim > 3:
            raise ValueError(f"packed takes arrays of up to 3 axes, part {i} has shape {a.shape}.")
        arena = 0 if i < len(ints) else 1
        shape = a.shape + (1,) * (3 - a.ndim)
        header[1 + PART * i : 1 + PART * (i + 1)] = (offsets[arena], *shape)
        offsets[arena] += a.size
    int_arena = np.concatenate([header] + [a.ravel() for a in parts[: len(ints)]] + [np.zeros(room[0], np.int64)])
    float_arena = np.concatenate([np.zeros(0)] + [a.ravel() for a in parts[len(ints) :]] + [np.zeros(room[1])])
    return int_arena, float_arena


def repacked(
    int_arena: np.ndarray, float_arena: np.ndarray, n_ints: int, first_int: int, ints: list[np.ndarray],
    first_float: int, floats: list[np.ndarray],
) -> bool:  # fmt: skip
    """Write ``ints`` as the int parts from ``first_int`` on and ``floats`` as the float parts from ``first_float``
    on (the last parts of each :func:`packed` arena, so the same number of them), in place, when they fit in the
    arenas; return whether they did (else nothing changed and the caller packs afresh). The parts before them stay
    where they are, so their views stay valid: a learner rewrites what changes when a basis grows without copying
    its weights. The arrays may be views into these arenas (they are copied out before anything is written).

    :param int_arena: the int arena (with its header).
    :param float_arena: the float arena.
    :param n_ints: how many parts are integer (they come first).
    :param first_int: the number of the first int part to rewrite.
    :param ints: its new contents and those of the int parts after it.
    :param first_float: the number of the first float part to rewrite (float parts are numbered after the ints).
    :param floats: its new contents and those of the float parts after it.
    """
    n_parts = int(int_arena[0])
    if first_int + len(ints) != n_ints or first_float + len(floats) != n_parts or first_float < n_ints:
        raise ValueError(
            f"repacked rewrites the last parts of each arena: int parts {first_int}.. of {n_ints} and float parts "
            f"{first_float}.. of {n_ints}..{n_parts - 1}, so {n_ints - first_int} int and {n_parts - first_float} "
            f"float arrays; got {len(ints)} and {len(floats)}. Pass the arrays of every part from the first one on."
        )
    todo = []
    for arena, first, parts, dtype in (
        (int_arena, first_int, ints, np.int64), (float_arena, first_float, floats, np.float64),
    ):  # fmt: skip
        start = int(int_arena[1 + PART * first])
        data = np.concatenate([np.zeros(0, dtype)] + [np.asarray(a, dtype=dtype).ravel() for a in parts])
        if start + data.shape[0] > arena.shape[0]:
            return False
        todo.append((arena, first, start, parts, data))
    for arena, first, start, parts, data in todo:
        arena[start : start + data.shape[0]] = data
        rows = []
        for a in parts:
            rows.append((start, *(a.shape + (1,) * (3 - a.ndim))))
            start += a.size
        if rows:  # the parts' header entries are consecutive: one write
            int_arena[1 + PART * first : 1 + PART * (first + len(rows))] = np.array(rows, dtype=np.int64).ravel()
    return True


@njit(cache=True)
def part1(arena, header, i):  # pragma: no cover - compiled
    """Part ``i`` of a :func:`packed` arena as a one-dimensional view (``header`` is the int arena)."""
    h = 1 + PART * i
    return arena[header[h] : header[h] + header[h + 1] * header[h + 2] * header[h + 3]]


@njit(cache=True)
def part2(arena, header, i):  # pragma: no cover - compiled
    """Part ``i`` of a :func:`packed` arena as a two-dimensional view (C-ordered strides set directly: numba's
    ``reshape`` costs about 150 ns a call, and one MountainCar step takes thirteen views)."""
    h = 1 + PART * i
    rows, cols, size = header[h + 1], header[h + 2] * header[h + 3], arena.itemsize
    return np.lib.stride_tricks.as_strided(part1(arena, header, i), (rows, cols), (cols * size, size))


@njit(cache=True)
def part3(arena, header, i):  # pragma: no cover - compiled
    """Part ``i`` of a :func:`packed` arena as a three-dimensional view (strides set directly, as :func:`part2`)."""
    h = 1 + PART * i
    d0, d1, d2, size = header[h + 1], header[h + 2], header[h + 3], arena.itemsize
    return np.lib.stride_tricks.as_strided(part1(arena, header, i), (d0, d1, d2), (d1 * d2 * size, d2 * size, size))


def unpacked(ints: np.ndarray, floats: np.ndarray, n_ints: int, ndims: list[int], first: int = 0) -> list[np.ndarray]:
    """The parts of :func:`packed` arenas as numpy views, for the owner of the arenas to read and write.

    :param ints: the int arena (with its header).
    :param floats: the float arena.
    :param n_ints: how many parts are integer (they come first).
    :param ndims: the number of axes of each part, from part ``first`` on.
    :param first: the number of the first part to view.
    """
    views = []
    rows = ints[1 + PART * first : 1 + PART * (first + len(ndims))].reshape(-1, PART).tolist()
    for i, (ndim, (offset, d0, d1, d2)) in enumerate(zip(ndims, rows, strict=True), start=first):
        part = (ints if i < n_ints else floats)[offset : offset + d0 * d1 * d2]
        views.append(part if ndim == 1 else part.reshape((d0, d1, d2)[:ndim]))
    return views
