"""Look up one-dimensional function families by name, PyWavelets style, with cached instances."""

from __future__ import annotations

import numpy as np

from sb3_mawb.wavelets.base import Family
from sb3_mawb.wavelets.bspline import MAX_BSPLINE_ORDER, BSplineFamily, BSplineMotherFamily
from sb3_mawb.wavelets.daubechies import (
    DAUBECHIES_ORDERS,
    DEFAULT_TAIL_ENERGY,
    DaubechiesFamily,
    DaubechiesMotherFamily,
)

_BSPLINE, _BSPLINE_MOTHER, _DB, _DB_MOTHER = "bspline", "bspline_mother", "db", "db_mother"

# accepted name -> (constructor group, order fixed by the name or None when the order keyword is needed)
_NAMES: dict[str, tuple[str, int | None]] = {
    "bspline": (_BSPLINE, None),
    "bspline_mother": (_BSPLINE_MOTHER, None),
    "haar": (_BSPLINE, 0),
    "haar_mother": (_BSPLINE_MOTHER, 0),
    "db1": (_BSPLINE, 0),
    "d2": (_BSPLINE, 0),
    "daubechies": (_DB, None),
    "daubechies_mother": (_DB_MOTHER, None),
}
for _n in DAUBECHIES_ORDERS:
    for _alias in (f"db{_n}", f"d{2 * _n}"):
        _NAMES[_alias] = (_DB, _n)
        _NAMES[f"{_alias}_mother"] = (_DB_MOTHER, _n)

FAMILY_NAMES: tuple[str, ...] = tuple(_NAMES)
"""Every name :func:`get_family` accepts (canonical names and aliases)."""

_ORDER_RANGES = {
    _BSPLINE: tuple(range(MAX_BSPLINE_ORDER + 1)),
    _BSPLINE_MOTHER: tuple(range(MAX_BSPLINE_ORDER + 1)),
    _DB: DAUBECHIES_ORDERS,
    _DB_MOTHER: DAUBECHIES_ORDERS,
}

_CACHE: dict[tuple, Family] = {}


def get_family(
    name: str,
    order: int | None = None,
    *,
    variant: str = "full",
    tail_energy: float = DEFAULT_TAIL_ENERGY,
) -> Family:
    """The cached family called ``name`` (case-insensitive), built on first use (thesis section 3.2.4).

    Names (all in ``FAMILY_NAMES``):

    - ``"bspline"`` (order n = 0..4) and ``"bspline_mother"`` (the Chui-Wang wavelet of the order-n
      B-spline); ``"haar"``, ``"db1"``, ``"d2"`` are the order-0 B-spline, ``"haar_mother"`` its mother.
    - ``"db2"``, ``"db3"``, ``"db4"`` (PyWavelets' names; N vanishing moments, 2N taps) and the thesis' names
      ``"d4"``, ``"d6"``, ``"d8"`` for the same functions; note ``"db4"`` is the thesis' 8-tap D8. Each has a
      ``"_mother"`` form (the Daubechies wavelet). ``"daubechies"`` / ``"daubechies_mother"`` take N as
      ``order``.

    :param name: family name.
    :param order: the order; required for ``"bspline"``, ``"bspline_mother"``, ``"daubechies"``,
        ``"daubechies_mother"``, optional (and checked) for names that fix it.
    :param variant: ``"full"`` (default), or for Daubechies families ``"tailless"`` / ``"toroidal"``
        (see :class:`~sb3_mawb.wavelets.daubechies.DaubechiesFamily`).
    :param tail_energy: energy fraction kept inside [0, 1] by the tailless variant (default 0.9).
    :return: the family; the same object for the same arguments (aliases included).

    >>> from sb3_mawb.wavelets import get_family
    >>> spline = get_family("bspline", order=2)
    >>> [len(spline.translations(2**j)) for j in (1, 2)]
    [4, 6]
    >>> float(spline(1.5)), spline.mask.tolist()
    (0.75, [0.25, 0.75, 0.75, 0.25])
    >>> get_family("d8") is get_family("db4") is get_family("daubechies", order=4)
    True
    >>> [len(get_family("d8", variant="tailless").translations(2**j)) for j in (1, 2)]
    [1, 3]
    >>> get_family("d6", variant="toroidal").translations(6).tolist()
    [0, 1, 2, 3, 4, 5]
    """
    if not isinstance(name, str) or name.lower() not in _NAMES:
        raise ValueError(f"unknown wavelet family {name!r}; valid names are: {', '.join(FAMILY_NAMES)}")
    group, fixed_order = _NAMES[name.lower()]
    allowed = _ORDER_RANGES[group]
    if fixed_order is None:
        if order is None:
            raise ValueError(
                f"family {name!r} needs an order: pass order= one of {allowed} "
                f"({'B-spline order n' if group in (_BSPLINE, _BSPLINE_MOTHER) else 'Daubechies N, 2N taps'})"
            )
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or int(order) not in allowed:
            raise ValueError(f"family {name!r} has orders {allowed}, got order={order!r}")
        order = int(order)
    else:
        if order is not None and (isinstance(order, bool) or order != fixed_order):
            raise ValueError(
                f"family {name!r} has order {fixed_order} by its name, got order={order!r}; "
                f"omit order or pass order={fixed_order}"
            )
        order = fixed_order
    if group in (_BSPLINE, _BSPLINE_MOTHER) and variant != "full":
        raise ValueError(
            f"variant {variant!r} exists for Daubechies families only; {name!r} has variant 'full'. "
            f"Use e.g. get_family('db4', variant={variant!r})"
        )
    if not 0.0 < float(tail_energy) < 1.0:
        raise ValueError(f"tail_energy must be strictly between 0 and 1, got {tail_energy!r}")
    key = (group, order, variant, float(tail_energy) if variant == "tailless" else None)
    family = _CACHE.get(key)
    if family is None:
        if group == _BSPLINE:
            family = BSplineFamily(order)
        elif group == _BSPLINE_MOTHER:
            family = BSplineMotherFamily(order)
        elif group == _DB:
            family = DaubechiesFamily(order, variant=variant, tail_energy=tail_energy)
        else:
            family = DaubechiesMotherFamily(order, variant=variant, tail_energy=tail_energy)
        _CACHE[key] = family
    return family


def family_from_key(key: tuple) -> Family:
    """The cached family with ``Family.key`` equal to ``key`` (used when unpickling a family).

    :param key: ``(name, order, variant)`` or ``(name, order, "tailless", tail_energy)``.
    """
    name, order, variant, *extra = key
    if extra:
        return get_family(name, order, variant=variant, tail_energy=extra[0])
    return get_family(name, order, variant=variant)
