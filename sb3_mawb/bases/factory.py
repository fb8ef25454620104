"""Build a basis from the keywords users pass as ``features_extractor_kwargs`` (chapter 3 bases)."""

from __future__ import annotations

from typing import Any

from sb3_mawb.bases.base import Basis
from sb3_mawb.bases.dense import FourierBasis, PolynomialBasis, RBFBasis
from sb3_mawb.bases.tensor import multiresolution_basis, tile_coding_basis, wavelet_tensor_basis
from sb3_mawb.wavelets import FAMILY_NAMES, Family, get_family

#: the comparison families that are not wavelets, with the keyword that sets their size
OTHER_FAMILIES = {"fourier": "order", "rbf": "n_centres", "tiles": "n_tiles", "polynomial": "order"}
#: accepted spellings of the comparison families
FAMILY_ALIASES = {"tile_coding": "tiles", "tilecoding": "tiles", "poly": "polynomial", "gaussian": "rbf"}
#: wavelet names whose order is not fixed by the name
ORDER_NEEDED = ("bspline", "bspline_mother", "daubechies", "daubechies_mother")
#: the values ``basis=`` takes
BASIS_KINDS = ("fixed", "awr", "ifdd", "ifdd+", "ibfdd", "mawb")


def make_fixed_basis(
    n_dims: int,
    family: str = "bspline",
    order: int | None = None,
    scale: int = 2,
    variant: str = "full",
    tail_energy: float = 0.9,
    multiresolution: bool = False,
    max_scale: int | None = None,
    n_centres: int = 6,
    rbf_width: float = 1.0,
    n_tiles: int = 6,
    n_tilings: int = 1,
) -> Basis:
    """A fixed basis over ``[0, 1]^n_dims`` (SPEC sections 2-4).

    :param n_dims: the number of state dimensions D.
    :param family: a wavelet family name (``"bspline"``, ``"haar"``, ``"db4"``, ``"d8"``, ...; see
        ``sb3_mawb.wavelets.FAMILY_NAMES``) or one of ``"fourier"``, ``"rbf"``, ``"tiles"``, ``"polynomial"``.
    :param order: B-spline order (default 2), Daubechies N (default 2), Fourier order (default 3) or
        polynomial degree per dimension (default 2).
    :param scale: wavelet scale j: ``2^j + n`` B-splines per dimension (table 3.4).
    :param variant: Daubechies ``"full"``, ``"tailless"`` or ``"toroidal"`` (section 3.4).
    :param tail_energy: the share of energy inside [0, 1] a tailless Daubechies translate must exceed.
    :param multiresolution: add the mother-wavelet cross tiles at scales ``scale..max_scale`` (section 3.3.1).
    :param max_scale: the finest cross-tile scale (default ``scale``).
    :param n_centres: RBF centres per dimension.
    :param rbf_width: RBF standard deviation in units of the centre spacing.
    :param n_tiles: tiles per dimension (tile coding).
    :param n_tilings: offset tilings (tile coding; 1 = the thesis' single disjoint tiling).
    """
    name = FAMILY_ALIASES.get(family.lower(), family.lower())
    if name == "fourier":
        return FourierBasis(n_dims, 3 if order is None else order)
    if name == "polynomial":
        return PolynomialBasis(n_dims, 2 if order is None else order)
    if name == "rbf":
        return RBFBasis(n_dims, n_centres, rbf_width)
    if name == "tiles":
        if n_tiles < 1 or n_tilings < 1:
            raise ValueError(f"Tile coding needs n_tiles >= 1 and n_tilings >= 1, got {n_tiles} and {n_tilings}.")
        return tile_coding_basis(n_dims, get_family("bspline", 0), n_tiles, n_tilings)
    if name not in FAMILY_NAMES:
        raise ValueError(
            f"Unknown basis family {family!r}. Valid families: {sorted(OTHER_FAMILIES)} and the wavelet "
            f"families {list(FAMILY_NAMES)}."
        )
    if scale < 0:
        raise ValueError(f"scale must be >= 0, got {scale}.")
    fam = _wavelet(name, order, variant, tail_energy)
    if multiresolution:
        mother = _wavelet(f"{fam.name}_mother", fam.order, "full", tail_energy)
        return multiresolution_basis(n_dims, fam, mother, scale, scale if max_scale is None else max_scale)
    return wavelet_tensor_basis(n_dims, fam, scale)


def _wavelet(name: str, order: int | None, variant: str, tail_energy: float) -> Family:
    """Look up a wavelet family; names that need an order and get none take order 2."""
    kwargs: dict[str, Any] = {"variant": variant}
    if variant == "tailless":
        kwargs["tail_energy"] = tail_energy
    if order is None and name in ORDER_NEEDED:
        order = 2
    return get_family(name, order, **kwargs)
