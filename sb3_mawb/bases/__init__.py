"""Multi-dimensional bases over the unit cube: tensor tilings, Fourier, RBF, tile coding, polynomial."""

from sb3_mawb.bases.base import Basis
from sb3_mawb.bases.dense import FourierBasis, PolynomialBasis, RBFBasis
from sb3_mawb.bases.factory import make_fixed_basis
from sb3_mawb.bases.scaling import ObservationScaler
from sb3_mawb.bases.tensor import (
    Factor,
    TensorBasis,
    multiresolution_basis,
    tile_coding_basis,
    wavelet_tensor_basis,
)

__all__ = [
    "Basis",
    "Factor",
    "FourierBasis",
    "ObservationScaler",
    "PolynomialBasis",
    "RBFBasis",
    "TensorBasis",
    "make_fixed_basis",
    "multiresolution_basis",
    "tile_coding_basis",
    "wavelet_tensor_basis",
]
