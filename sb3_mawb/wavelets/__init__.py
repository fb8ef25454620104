"""One-dimensional function families (B-spline, Haar, Daubechies and variants) for wavelet bases (3.2)."""

from sb3_mawb.wavelets.base import (
    KIND_BSPLINE,
    KIND_PERIODIC,
    KIND_TABLE,
    STATE_UPPER,
    Family,
    periodic_value,
    table_value,
)
from sb3_mawb.wavelets.bspline import (
    MAX_BSPLINE_ORDER,
    BSplineFamily,
    BSplineMotherFamily,
    bspline_mother_value,
    bspline_value,
)
from sb3_mawb.wavelets.daubechies import (
    DAUBECHIES_ORDERS,
    DAUBECHIES_VARIANTS,
    DEFAULT_TAIL_ENERGY,
    DaubechiesFamily,
    DaubechiesMotherFamily,
)
from sb3_mawb.wavelets.registry import FAMILY_NAMES, get_family

__all__ = [
    "BSplineFamily",
    "BSplineMotherFamily",
    "DAUBECHIES_ORDERS",
    "DAUBECHIES_VARIANTS",
    "DEFAULT_TAIL_ENERGY",
    "DaubechiesFamily",
    "DaubechiesMotherFamily",
    "FAMILY_NAMES",
    "Family",
    "KIND_BSPLINE",
    "KIND_PERIODIC",
    "KIND_TABLE",
    "MAX_BSPLINE_ORDER",
    "STATE_UPPER",
    "bspline_mother_value",
    "bspline_value",
    "get_family",
    "periodic_value",
    "table_value",
]
