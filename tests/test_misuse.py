"""Misuse, row by row: every hyperparameter checked at every door (constructor, attribute, ``load`` keywords and
``custom_objects``), ``learn``'s arguments, keywords a basis does not use or given one level too high, sizes refused
before anything is built, bounds from every source, files of other algorithms; each refusal names the mistake and
leaves the model as it was (weights equal, still savable, still learning)."""

from __future__ import annotations

import math
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3
from gymnasium.wrappers import FlattenObservation
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.adaptation.factory import DEFAULT_MAX_CANDIDATES, make_adaptive_basis
from sb3_mawb.bases.factory import (
    BASIS_KINDS,
    DEFAULT_MAX_WEIGHTS,
    MAX_RESOLUTION,
    family_name,
    make_fixed_basis,
)
from sb3_mawb.bases.scaling import ObservationScaler
from sb3_mawb.bases.tensor import multiresolution_size, tile_coding_size
from sb3_mawb.bases.tiles import TileSet
from sb3_mawb.sarsa.validation import HYPERPARAMETERS
from sb3_mawb.wavelets import STATE_UPPER, get_family

#: the most a refused call may allocate (Python and numpy allocations, as tracemalloc counts them)
REFUSED_PEAK_BYTES = 10 * 2**20


def refused(error: type[Exception], match: str, build: Callable[[], Any]) -> str:
    """Assert ``build()`` raises ``error`` matching ``match`` with a peak allocation under 10 MB; its message."""
    with pytest.raises(error):  # the first call imports and fills the family caches
        build()
    tracemalloc.start()
    try:
        with pytest.raises(error, match=match) as info:
            build()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < REFUSED_PEAK_BYTES, f"the refused call allocated {peak / 2**20:.1f} MB"
    return str(info.value)


def sarsa(env: Any, **extractor: Any) -> AdaptiveLinearSarsa:
    return AdaptiveLinearSarsa(
        "WaveletPolicy", env, seed=0, policy_kwargs=dict(features_extractor_kwargs=dict(extractor))
    )


# ---------------------------------------------------------------- size guard


@pytest.mark.parametrize(
    ("n_dims", "kwargs", "size"),
    [
        (20, dict(family="bspline", order=2, scale=2, n_actions=3), "6^20 = 3.65e+15 functions x 3 action(s)"),
        (20, dict(family="fourier", order=3), "4^20 = 1,099,511,627,776 functions"),
        (2, dict(family="bspline", order=2, scale=14), "16386^2 = 268,500,996 functions"),
        (2, dict(family="bspline", order=2, scale=30), "1073741826^2 = 1.15e+18 functions"),
        (8, dict(family="rbf", n_centres=10), "10^8 = 100,000,000 functions"),
        (12, dict(family="polynomial", order=3), "4^12 = 16,777,216 functions"),
        (2, dict(family="tiles", n_tiles=6, n_tilings=10**9), "36,000,000,000 functions"),
        (4, dict(family="d8", scale=6), "70^4 = 24,010,000 functions"),  # 2^6 + 2N - 2 = 70 translates
        (12, dict(family="bspline", order=1, scale=1, multiresolution=True, max_scale=2), "functions x 1 action"),
    ],
)
def test_a_fixed_basis_too_large_is_refused_before_allocating(n_dims: int, kwargs: dict, size: str) -> None:
    message = refused(ValueError, "mawb", lambda: make_fixed_basis(n_dims, **kwargs))
    assert size in message
    assert "above max_weights=10,000,000" in message and "raise max_weights" in message


def test_multiresolution_on_many_dimensions_counts_its_blocks() -> None:
    """2^20 - 1 cross blocks of 20 factors would be built before any weight: refused from the count."""
    message = refused(
        ValueError,
        r"2\^D - 1 = 1,048,575 cross blocks",
        lambda: make_fixed_basis(20, "haar", scale=0, multiresolution=True),
    )
    assert "basis='mawb'" in message and "multiresolution=False" in message


def test_awr_starting_from_the_full_tensor_product_on_20_dims_is_refused() -> None:
    """AWR at scale 1 on 20 dimensions would start from 4^20 tiles (it once ran 120 s to 3.2 GB before failing)."""
    message = refused(
        ValueError, "4\\^20 = 1,099,511,627,776 functions", lambda: make_adaptive_basis(20, "awr", scale=1)
    )
    assert "basis='mawb'" in message and "initial_basis='atoms'" in message
    assert make_adaptive_basis(20, "mawb", scale=1).n_basis == 20 * 4  # the way out named in the message


def test_the_limit_is_exact_and_counts_actions() -> None:
    """4^3 = 64 functions x 3 actions = 192 weights: accepted at max_weights=192, refused at 191."""
    assert make_fixed_basis(3, "bspline", order=2, scale=1, n_actions=3, max_weights=192).n_basis == 64
    with pytest.raises(ValueError, match="= 192 weights, above max_weights=191"):
        make_fixed_basis(3, "bspline", order=2, scale=1, n_actions=3, max_weights=191)
    assert make_adaptive_basis(3, "awr", per_action=False, scale=1, n_actions=3, max_weights=192).n_basis == 64
    with pytest.raises(ValueError, match="above max_weights=191"):
        make_adaptive_basis(3, "awr", per_action=False, scale=1, n_actions=3, max_weights=191)
    # per action, each of the 3 actions has its own 64 functions: 192 functions x 3 actions = 576 weights
    assert make_adaptive_basis(3, "awr", per_action=True, scale=1, n_actions=3, max_weights=576).n_basis == 192
    with pytest.raises(ValueError, match=r"3 x 4\^3 = 192 functions x 3 action\(s\) = 576 weights"):
        make_adaptive_basis(3, "awr", per_action=True, scale=1, n_actions=3, max_weights=575)
    with pytest.raises(ValueError, match="D x n_tiles = 3 x 6 = 18 functions x 2"):
        make_adaptive_basis(3, "ifdd", per_action=False, n_actions=2, max_weights=35)
    assert DEFAULT_MAX_WEIGHTS == 10**7


@pytest.mark.parametrize(
    ("n_dims", "kwargs"),
    [
        (1, dict(family="bspline", order=2, scale=1, multiresolution=True, max_scale=3)),
        (2, dict(family="bspline", order=1, scale=0, multiresolution=True, max_scale=2)),
        (3, dict(family="haar", scale=1, multiresolution=True, max_scale=2)),
        (2, dict(family="daubechies", order=3, scale=1, multiresolution=True, max_scale=2)),
        (2, dict(family="tiles", n_tiles=4, n_tilings=3)),
        (3, dict(family="tiles", n_tiles=5, n_tilings=2)),
        (2, dict(family="d8", variant="tailless", scale=2)),
    ],
)
def test_the_arithmetic_size_is_the_built_size(n_dims: int, kwargs: dict) -> None:
    """The sizes the guard computes without building equal the built bases' ``n_basis``."""
    basis = make_fixed_basis(n_dims, **kwargs)
    if kwargs["family"] == "tiles":
        expected = tile_coding_size(n_dims, get_family("bspline", 0), kwargs["n_tiles"], kwargs["n_tilings"])
    elif kwargs.get("multiresolution"):
        father = get_family(kwargs["family"], kwargs.get("order"))
        mother = get_family(f"{father.name}_mother", father.order)
        expected = multiresolution_size(n_dims, father, mother, kwargs["scale"], kwargs["max_scale"])
    else:
        expected = 3**n_dims  # tailless D8 keeps 3 translates at scale 2
    assert basis.n_basis == expected


def test_flattened_frozen_lake_with_the_default_basis_is_refused() -> None:
    """FlattenObservation(FrozenLake) is a 16-D Box: the default B-spline o2 s2 basis would have 6^16 functions."""
    with pytest.raises(ValueError, match=r"6\^16 = 2,821,109,907,456 functions.*basis='mawb'"):
        sarsa(FlattenObservation(gym.make("FrozenLake-v1")))
    model = sarsa(FlattenObservation(gym.make("FrozenLake-v1")), basis="mawb")
    assert model.policy.features_extractor.basis.n_basis == 16 * 4  # shared (the default): 16 dims x 4


def test_fixed_basis_on_the_20_dim_car_is_refused_through_the_learner() -> None:
    env = gym.make("NLaneCar-v0", n_lanes=19)
    assert env.observation_space.shape == (20,)
    refused(ValueError, r"6\^20 = 3.65e\+15 functions.*basis='mawb'", lambda: sarsa(env, order=2, scale=2))
    refused(ValueError, r"4\^20.*initial_basis='atoms'", lambda: sarsa(env, basis="awr", scale=1))


def test_max_weights_is_a_features_extractor_keyword() -> None:
    """The learner passes its number of actions: 16 functions x 3 actions = 48 weights on MountainCar-v0."""
    with pytest.raises(ValueError, match="4\\^2 = 16 functions x 3 action\\(s\\) = 48 weights, above max_weights=47"):
        sarsa("MountainCar-v0", order=2, scale=1, max_weights=47)
    assert sarsa("MountainCar-v0", order=2, scale=1, max_weights=48).policy.features_extractor.n_basis == 16


# ---------------------------------------------------------------- resolution limit


def test_max_resolution_is_the_last_power_of_two_that_keeps_1_in_the_last_tile() -> None:
    """Scaled states are clipped to STATE_UPPER = 1 - 1e-12; at r = 2^39 it still lies in tile r - 1, at 2^40 not."""
    assert MAX_RESOLUTION == 2**39
    assert math.floor(2**39 * STATE_UPPER) == 2**39 - 1
    assert math.floor(2**40 * STATE_UPPER) == 2**40 - 2


@pytest.mark.parametrize(
    ("kwargs", "largest"),
    [(dict(family="bspline"), 39), (dict(family="tiles", n_tiles=6), 36), (dict(family="tiles", n_tiles=1), 39)],
)
def test_max_scale_is_bounded_by_the_resolution(kwargs: dict, largest: int) -> None:
    """``max_scale=100`` was accepted; the finest scale is where ``base_resolution * 2^j`` passes 2^39."""
    assert make_adaptive_basis(1, "awr", max_scale=largest, **kwargs).max_scale == largest
    with pytest.raises(ValueError, match=rf"max_scale={largest + 1} gives resolution .*max_scale <= {largest}"):
        make_adaptive_basis(1, "awr", max_scale=largest + 1, **kwargs)
    refused(ValueError, rf"max_scale <= {largest}\.", lambda: make_adaptive_basis(2, "mawb", max_scale=100, **kwargs))


def test_fixed_scale_is_bounded_by_the_resolution() -> None:
    with pytest.raises(ValueError, match=r"scale=40 gives resolution 1099511627776.*0 <= scale <= 39"):
        make_fixed_basis(1, "haar", scale=40, max_weights=10**15)
    with pytest.raises(ValueError, match=r"max_scale=40 gives resolution .*1 <= max_scale <= 39"):
        make_fixed_basis(1, "haar", scale=1, multiresolution=True, max_scale=40, max_weights=10**15)


# ---------------------------------------------------------------- keyword types and ranges


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (dict(scale="2"), TypeError, r"scale must be an integer, got str '2'"),
        (dict(scale=2.0), TypeError, r"scale must be an integer, got float 2.0"),
        (dict(order=True), TypeError, r"order must be an integer, got bool"),
        (dict(family=3), TypeError, r"family must be a string such as 'bspline'"),
        (dict(family=None), TypeError, r"family must be a string"),
        (dict(variant=None), TypeError, r"variant must be a string, one of \['full', 'tailless', 'toroidal'\]"),
        (dict(family="d8", variant="tailles"), ValueError, r"variant must be one of"),
        (dict(multiresolution="yes"), TypeError, r"multiresolution must be True or False, got str"),
        (dict(multiresolution=True, max_scale=1.5), TypeError, r"max_scale must be an integer"),
        (dict(multiresolution=True, scale=2, max_scale=1), ValueError, r"max_scale must be >= 2 \(scale=2\), got 1"),
        (dict(family="d8", variant="tailless", tail_energy=1.5), ValueError, r"tail_energy must be .* \(0, 1\)"),
        (dict(family="d8", variant="tailless", tail_energy="high"), TypeError, r"tail_energy must be a real number"),
        (dict(scale=-1), ValueError, r"scale must be >= 0, got -1"),
        (dict(family="fourier", scale="2"), TypeError, r"family='fourier' .*does not use the keyword\(s\) \['scale'\]"),
        (dict(family="tiles", rbf_width="wide"), TypeError, r"family='tiles' \(tile coding\) .*rbf_width"),
        (dict(family="rbf", variant=3), TypeError, r"\['variant'\]; it takes \['n_centres'"),
        (dict(scale=1, max_scale=3), ValueError, r"max_scale=3 is the finest cross-tile scale of multiresolution=True"),
        (dict(order=7), ValueError, r"orders \(0, 1, 2, 3, 4\), got order=7"),
        (dict(family="fourier", order=-1), ValueError, r"order must be >= 0"),
        (dict(family="fourier", order="3"), TypeError, r"order must be an integer, got str"),
        (dict(family="rbf", n_centres=0), ValueError, r"at least one centre"),
        (dict(family="rbf", n_centres=None), TypeError, r"n_centres must be an integer, got NoneType"),
        (dict(family="rbf", rbf_width=float("nan")), ValueError, r"rbf_width must be a finite number in \(0, inf\)"),
        (dict(family="tiles", n_tiles=0), ValueError, r"n_tiles >= 1"),
        (dict(family="tiles", n_tilings=2.5), TypeError, r"n_tilings must be an integer"),
        (
            dict(family="tiles", n_tiles=2**40),
            ValueError,
            r"n_tiles must be <= 549755813888 \(tiles per dimension; at most 2\^39\)",
        ),
        (dict(n_actions=0), ValueError, r"n_actions must be >= 1, got 0"),
        (dict(max_weights="1e9"), TypeError, r"max_weights must be an integer, got str"),
        (dict(family="wavelet9"), ValueError, r"Unknown basis family 'wavelet9'"),
    ],
)
def test_fixed_basis_keywords(kwargs: dict, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        make_fixed_basis(2, **kwargs)


@pytest.mark.parametrize(
    ("basis", "kwargs", "error", "match"),
    [
        ("awr", dict(split_tolerance=-1), ValueError, r"split_tolerance must be a finite number in \[0, inf\)"),
        ("mawb", dict(conjunction_tolerance=float("nan")), ValueError, r"conjunction_tolerance must be a finite"),
        ("mawb", dict(split_tolerance=float("inf")), ValueError, r"split_tolerance must be a finite"),
        ("mawb", dict(split_tolerance="automatic"), ValueError, r"split_tolerance must be 'auto' or a number >= 0"),
        ("ibfdd", dict(conjunction_tolerance=None), TypeError, r"conjunction_tolerance must be a real number"),
        ("awr", dict(decay=1.0), ValueError, r"decay must be in \[0, 1\), got 1.0"),
        ("awr", dict(decay="0.9"), TypeError, r"decay must be a real number"),
        ("mawb", dict(relevance="fancy"), ValueError, r"relevance must be one of \['plain', 'attenuated'"),
        ("mawb", dict(relevance=None), TypeError, r"relevance must be a string"),
        ("awr", dict(initial_basis="grid"), ValueError, r"initial_basis must be one of \['tensor', 'atoms'\]"),
        ("awr", dict(normalise_values=1), TypeError, r"normalise_values must be True or False"),
        ("awr", dict(scale="1"), TypeError, r"scale must be an integer, got str"),
        ("awr", dict(scale=-1), ValueError, r"scale must be >= 0"),
        ("awr", dict(scale=3, max_scale=2), ValueError, r"max_scale must be >= 3 \(scale=3\), got 2"),
        ("awr", dict(max_basis_size=0), ValueError, r"max_basis_size must be >= 1 \(or None for no cap, or 'auto'\)"),
        (
            "awr",
            dict(family="tiles", n_tiles=0),
            ValueError,
            r"n_tiles must be >= 1 \(tiles per dimension; at most 2\^39\), got 0",
        ),
        ("awr", dict(family="fourier"), ValueError, r"family 'fourier' is for basis='fixed' only"),
        ("awr", dict(family="wavelet9"), ValueError, r"Unknown basis family 'wavelet9'"),
        ("ifdd", dict(ifdd_threshold=-0.5), ValueError, r"ifdd_threshold must be a finite number in \[0, inf\)"),
        ("ifdd", dict(n_tiles="6"), TypeError, r"n_tiles must be an integer .*, got str"),
        ("ifdd+", dict(family="haar"), ValueError, r"IFDD works on binary tiles"),
        ("mawb", dict(n_actions=-1), ValueError, r"n_actions must be >= 1"),
        ("grown", dict(), ValueError, r"Unknown adaptive basis 'grown'"),
        (
            "awr",
            dict(conjunction_tolerance=0.1),
            TypeError,
            r"does not take the keyword\(s\) \['conj",
        ),
    ],
)
def test_adaptive_basis_keywords(basis: str, kwargs: dict, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        make_adaptive_basis(2, basis, **kwargs)


def test_zero_tolerances_are_accepted() -> None:
    basis = make_adaptive_basis(2, "mawb", split_tolerance=0, conjunction_tolerance=0.0)
    assert basis.awr is not None and basis.ibfdd is not None


def test_one_family_lookup_for_fixed_and_adaptive_bases() -> None:
    """Both factories resolve names through ``family_name``: same aliases, same case rule, same unknown error."""
    assert [family_name(n) for n in ("Tiles", "tile_coding", "TileCoding", "poly", "gaussian", "D8", "haar")] == [
        "tiles", "tiles", "tiles", "polynomial", "rbf", "d8", "haar",
    ]  # fmt: skip
    for name in ("Tiles", "tile_coding", "tilecoding"):
        assert make_fixed_basis(2, name, n_tiles=4).n_basis == 16
        assert make_adaptive_basis(2, "awr", family=name, n_tiles=4).n_basis == 16
        assert make_adaptive_basis(2, "ifdd", family=name, n_tiles=4).n_basis == 8
    assert make_adaptive_basis(2, "awr", family="BSpline", scale=1).n_basis == make_fixed_basis(2, scale=1).n_basis
    messages = []
    for build in (lambda: make_fixed_basis(2, "wavelet9"), lambda: make_adaptive_basis(2, "mawb", family="wavelet9")):
        with pytest.raises(ValueError) as info:
            build()
        messages.append(str(info.value))
    assert messages[0] == messages[1]


# ---------------------------------------------------------------- observation bounds

MOUNTAIN_CAR = gym.spaces.Box(np.array([-1.2, -0.07], dtype=np.float32), np.array([0.6, 0.07], dtype=np.float32))


@pytest.mark.parametrize(
    ("bounds", "error", "match"),
    [
        (([-1.2], [0.6]), ValueError, r"low has shape \(1,\), but the observation has 2 dimension\(s\)"),
        (([-1.2, -0.07, 0.0], [0.6, 0.07, 1.0]), ValueError, r"low has shape \(3,\).*pass 2 values"),
        (([-1.2, -0.07], [[0.6, 0.07]]), ValueError, r"high has shape \(1, 2\)"),
        (([-1.2, "a"], [0.6, 0.07]), TypeError, r"low must be a number or a sequence of 2 numbers"),
        ((["-1.2", "-0.07"], [0.6, 0.07]), TypeError, r"low must be a number or a sequence of 2 numbers"),
        (([-1.2, -0.07], None), TypeError, r"high must be a number or a sequence of 2 numbers, got NoneType"),
        ("(-1, 1)", TypeError, r"observation_bounds must be a \(low, high\) pair, got str"),
        (1.0, TypeError, r"observation_bounds must be a \(low, high\) pair, got float"),
        (([0.0, 0.0],), ValueError, r"must be a \(low, high\) pair"),
        (([-1.2, np.nan], [0.6, 0.07]), ValueError, r"must be finite"),
        (([-1.2, 0.07], [0.6, 0.07]), ValueError, r"dimension 1 has high \(0.07\) <= low \(0.07\)"),
    ],
)
def test_bad_observation_bounds(bounds: Any, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        ObservationScaler(MOUNTAIN_CAR, bounds)


def test_a_length_1_bound_is_refused_through_the_learner() -> None:
    """``([-1.2], [0.6])`` on MountainCar was once broadcast to the velocity too, and nothing was learned."""
    with pytest.raises(ValueError, match=r"low has shape \(1,\).*pass 2 values \(shape \(2,\)\)"):
        sarsa("MountainCar-v0", observation_bounds=([-1.2], [0.6]))


def test_scalar_bounds_are_one_number_for_every_dimension() -> None:
    """A single number is the documented shorthand for the same bound in every dimension."""
    scaler = ObservationScaler(MOUNTAIN_CAR, (-2, 2.0))
    np.testing.assert_array_equal(scaler.low, [-2.0, -2.0])
    np.testing.assert_array_equal(scaler.high, [2.0, 2.0])
    scaler = ObservationScaler(MOUNTAIN_CAR, np.array([[-1.2, -0.07], [0.6, 0.07]]))
    np.testing.assert_array_equal(scaler.low, [-1.2, -0.07])


# ---------------------------------------------------------------- random keywords

#: wrong types, NaN/inf, and integers far out of every range (10**12 as a scale must not form 2**(10**12))
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.sampled_from(["2", "auto", "", "bspline", "fixed"]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([-(10**12), 10**12, 2**70]),
    st.just([1, 2]),
)
#: junk for max_weights, without the huge integers that would lift the limit and let a huge draw be allocated
JUNK_LIMIT = st.one_of(st.none(), st.booleans(), st.sampled_from(["2", 1e9, -5, 0]), st.floats(allow_nan=True))
#: values that are often valid for each keyword, so that random draws also build and learn
PLAUSIBLE: dict[str, st.SearchStrategy] = {
    "family": st.sampled_from(["bspline", "haar", "d4", "db3", "tiles", "fourier", "rbf", "poly", "Tiles", "d8"]),
    "order": st.integers(-1, 5),
    "scale": st.integers(-1, 2),
    "variant": st.sampled_from(["full", "tailless", "toroidal", "other"]),
    "tail_energy": st.floats(-0.5, 1.5),
    "multiresolution": st.booleans(),
    "max_scale": st.integers(-1, 9),
    "n_centres": st.integers(-1, 6),
    "rbf_width": st.floats(-1.0, 3.0),
    "n_tiles": st.integers(-1, 6),
    "n_tilings": st.integers(-1, 4),
    "binary": st.booleans(),
    "tile_offsets": st.sampled_from(["asymmetric", "uniform", "other"]),
    "tile_width": st.sampled_from(["cover", "exact", "other"]),
    "split_tolerance": st.floats(-1.0, 10.0),
    "conjunction_tolerance": st.floats(-1.0, 1.0),
    "relevance": st.sampled_from(["plain", "attenuated", "decayed", "both", "other"]),
    "decay": st.floats(-0.5, 1.5),
    "initial_basis": st.sampled_from(["tensor", "atoms", "grid"]),
    "normalise_values": st.booleans(),
    "max_basis_size": st.integers(-1, 200),
    "ifdd_threshold": st.floats(-1.0, 3.0),
    "n_actions": st.integers(-1, 4),
    "max_weights": st.integers(-1, 10**5),
    "observation_bounds": st.sampled_from(
        [([-1.2, -0.07], [0.6, 0.07]), ([-1.2], [0.6]), (-2, 2), ([-1.2, -0.07],), ([0.6, 0.07], [-1.2, -0.07])]
    ),
}
FIXED_KEYS = [
    "family", "order", "scale", "variant", "tail_energy", "multiresolution", "max_scale", "n_centres", "rbf_width",
    "n_tiles", "n_tilings", "binary", "tile_offsets", "tile_width", "n_actions", "max_weights",
]  # fmt: skip
ADAPTIVE_KEYS = [
    "family", "order", "scale", "variant", "tail_energy", "max_scale", "n_tiles", "split_tolerance",
    "conjunction_tolerance", "relevance", "decay", "initial_basis", "normalise_values", "max_basis_size",
    "ifdd_threshold", "n_actions", "max_weights",
]  # fmt: skip


def value(key: str) -> st.SearchStrategy[Any]:
    """A plausible value for ``key`` two draws in three, junk otherwise."""
    junk = JUNK_LIMIT if key == "max_weights" else JUNK
    return st.sampled_from([True, True, False]).flatmap(lambda plausible: PLAUSIBLE[key] if plausible else junk)


def keywords(keys: list[str], max_size: int = 4) -> st.SearchStrategy[dict[str, Any]]:
    """Up to ``max_size`` of ``keys``, each with a plausible value (two draws in three) or junk."""
    return st.lists(st.sampled_from(keys), max_size=max_size, unique=True).flatmap(
        lambda chosen: st.fixed_dictionaries({k: value(k) for k in chosen})
    )


def built_or_refused(build: Callable[[], Any]) -> Any:
    """``build()``, or None when it raises ValueError/TypeError (any other exception fails the test)."""
    try:
        built = build()
    except (ValueError, TypeError) as error:
        event(f"refused with {type(error).__name__}")
        return None
    event("accepted")
    return built


def q_is_finite(basis: Any, n_dims: int) -> None:
    """An accepted basis evaluates to finite values at random states."""
    assert basis.n_basis >= 1
    for s in np.random.default_rng(0).random((5, n_dims)):
        _, val = basis.active(s)
        assert np.all(np.isfinite(val))


@settings(derandomize=True, max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_dims=st.integers(1, 3), kwargs=keywords(FIXED_KEYS))
def test_random_fixed_keywords_build_or_are_refused(n_dims: int, kwargs: dict[str, Any]) -> None:
    basis = built_or_refused(lambda: make_fixed_basis(n_dims, **kwargs))
    if basis is not None:
        q_is_finite(basis, n_dims)


@settings(derandomize=True, max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_dims=st.integers(1, 3), basis=st.sampled_from(["awr", "ibfdd", "mawb", "ifdd", "ifdd+"]),
       kwargs=keywords(ADAPTIVE_KEYS))  # fmt: skip
def test_random_adaptive_keywords_build_or_are_refused(n_dims: int, basis: str, kwargs: dict[str, Any]) -> None:
    built = built_or_refused(lambda: make_adaptive_basis(n_dims, basis, **kwargs))
    if built is not None:
        q_is_finite(built, n_dims)


@settings(derandomize=True, max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    basis=st.one_of(st.sampled_from(BASIS_KINDS), st.sampled_from(BASIS_KINDS), JUNK),
    kwargs=keywords(sorted(set(FIXED_KEYS) | set(ADAPTIVE_KEYS) - {"n_actions"} | {"observation_bounds"}), max_size=3),
)
def test_random_keywords_through_the_learner_learn_or_are_refused(basis: Any, kwargs: dict[str, Any]) -> None:
    """Accepted keywords learn 100 steps of MountainCar-v0 with finite Q; all others are ValueError/TypeError."""
    model = built_or_refused(lambda: sarsa("MountainCar-v0", basis=basis, **kwargs))
    if model is None:
        return
    model.learn(100)
    states = np.random.default_rng(0).uniform([-1.2, -0.07], [0.6, 0.07], (50, 2))
    assert np.all(np.isfinite(model.policy.q_values(states)))


# ================================================================ the learner's doors
# Each row below is a mistake a careful user made on the landed package; each test asserts the exception, the words
# of its message, and that whatever existed before is unchanged.

MC_STATES = np.random.default_rng(1).uniform([-1.2, -0.07], [0.6, 0.07], (200, 2))


def learned(steps: int = 300, **kwargs: Any) -> AdaptiveLinearSarsa:
    """A MountainCar-v0 model (B-spline o2 s1) after ``steps`` steps."""
    extractor = kwargs.pop("extractor", dict(family="bspline", order=2, scale=1))
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=0, policy_kwargs=dict(features_extractor_kwargs=extractor), **kwargs
    )
    return model.learn(steps)


def snapshot(model: AdaptiveLinearSarsa) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Weights, Q at fixed states and the hyperparameters, to compare after a refusal."""
    settings_now = {name: getattr(model, name) for name in HYPERPARAMETERS if name in model.__dict__}
    return model.extractor.weights.copy(), model.q_values(MC_STATES), settings_now


def assert_unchanged(model: AdaptiveLinearSarsa, before: tuple, tmp_path: Path) -> None:
    """The refused call changed nothing: equal weights, Q and hyperparameters; the model saves, loads to the same
    Q, and learns on with finite weights."""
    weights, q, settings_then = before
    np.testing.assert_array_equal(model.extractor.weights, weights)
    np.testing.assert_array_equal(model.q_values(MC_STATES), q)
    assert {name: getattr(model, name) for name in settings_then} == settings_then
    model.save(tmp_path / "after")
    np.testing.assert_array_equal(AdaptiveLinearSarsa.load(tmp_path / "after").q_values(MC_STATES), q)
    steps = model.num_timesteps
    model.learn(100, reset_num_timesteps=False)
    assert model.num_timesteps == steps + 100 and np.all(np.isfinite(model.extractor.weights))


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    """A saved model and its Q at :data:`MC_STATES`."""
    model = learned()
    path = tmp_path_factory.mktemp("saved") / "model.zip"
    model.save(path)
    return path, model.q_values(MC_STATES)


#: (keyword, value, exception, words of the message): each a value the landed package took silently or with an
#: unclear error (|Q| 2e274 from learning_rate=-0.1; no learning from 0; Sarsa(0) from trace_threshold=5)
BAD_HYPERPARAMETERS = [
    ("learning_rate", -0.1, ValueError, r"learning_rate must be a finite number in \(0, inf\) .*got -0.1"),
    ("learning_rate", 0, ValueError, r"learning_rate must be a finite number in \(0, inf\) .*got 0"),
    ("learning_rate", -1, ValueError, r"learning_rate must be .*learning_rate=1.0 with step_size='alpha_bounds'"),
    ("learning_rate", math.nan, ValueError, r"learning_rate must be a finite number .*got nan"),
    ("learning_rate", math.inf, ValueError, r"learning_rate must be a finite number .*got inf"),
    ("learning_rate", True, TypeError, r"learning_rate must be a real number .*got bool True"),
    ("learning_rate", "0.1", TypeError, r"learning_rate must be a real number .*got str '0.1'"),
    ("learning_rate", lambda progress: -1.0, ValueError, r"schedule whose value at progress_remaining=1.0 is -1.0"),
    ("learning_rate", lambda progress: progress - 0.5, ValueError, r"progress_remaining=0.0 is -0.5.*>= 0"),
    ("gamma", 1.5, ValueError, r"gamma must be a finite number in \[0, 1\] \(the discount factor.*got 1.5"),
    ("gamma", -0.01, ValueError, r"gamma must be a finite number in \[0, 1\].*gamma=0.99"),
    ("gamma", math.nan, ValueError, r"gamma must be a finite number in \[0, 1\].*got nan"),
    ("gamma", True, TypeError, r"gamma must be a real number .*got bool True"),
    ("gamma", "0.9", TypeError, r"gamma must be a real number .*got str '0.9'"),
    ("gamma", None, TypeError, r"gamma must be a real number .*got NoneType None"),
    ("trace_decay", -3, ValueError, r"trace_decay must be a finite number in \[0, 1\] \(lambda of Sarsa.*got -3"),
    ("trace_decay", 1.01, ValueError, r"trace_decay must be a finite number in \[0, 1\].*got 1.01"),
    ("trace_decay", math.inf, ValueError, r"trace_decay must be a finite number .*got inf"),
    ("trace_decay", False, TypeError, r"trace_decay must be a real number .*got bool False"),
    ("exploration_rate", 2, ValueError, r"exploration_rate must be a finite number in \[0, 1\] \(epsilon.*got 2"),
    ("exploration_rate", -0.1, ValueError, r"exploration_rate must be .*exploration_rate=0.05\), got -0.1"),
    ("exploration_rate", math.nan, ValueError, r"exploration_rate must be a finite number .*got nan"),
    ("trace_threshold", 5, ValueError, r"trace_threshold must be a finite number in \[0, 1\) .*drop every trace"),
    ("trace_threshold", 1, ValueError, r"trace_threshold must be a finite number in \[0, 1\).*got 1"),
    ("trace_threshold", -1, ValueError, r"trace_threshold must be a finite number in \[0, 1\).*got -1"),
    ("trace_threshold", math.nan, ValueError, r"trace_threshold must be a finite number .*got nan"),
    ("step_size", "bogus", ValueError, r"step_size must be one of \['alpha_bounds', 'constant', 'auto'\], got 'bog"),
    ("step_size", 1, TypeError, r"step_size must be a string, one of \['alpha_bounds'"),
    ("traces", "dutch", ValueError, r"traces must be one of \['accumulating', 'replacing'\], got 'dutch'"),
    ("traces", 1, TypeError, r"traces must be a string, one of"),
]
HYPERPARAMETER_IDS = [f"{name}={value!r}"[:40] for name, value, _, _ in BAD_HYPERPARAMETERS]


@pytest.mark.parametrize(("name", "value", "error", "words"), BAD_HYPERPARAMETERS, ids=HYPERPARAMETER_IDS)
def test_a_bad_hyperparameter_is_refused_by_the_constructor(name: str, value: Any, error: type, words: str) -> None:
    with pytest.raises(error, match=words):
        AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", **{name: value})


@pytest.mark.parametrize(("name", "value", "error", "words"), BAD_HYPERPARAMETERS, ids=HYPERPARAMETER_IDS)
def test_a_bad_hyperparameter_is_refused_when_assigned(
    tmp_path: Path, name: str, value: Any, error: type, words: str
) -> None:
    model = learned()
    before = snapshot(model)
    with pytest.raises(error, match=words):
        setattr(model, name, value)
    assert_unchanged(model, before, tmp_path)


@pytest.mark.parametrize(("name", "value", "error", "words"), BAD_HYPERPARAMETERS, ids=HYPERPARAMETER_IDS)
def test_a_bad_hyperparameter_is_refused_as_a_load_keyword(
    saved: tuple[Path, np.ndarray], name: str, value: Any, error: type, words: str
) -> None:
    path, q = saved
    with pytest.raises(error, match=words):
        AdaptiveLinearSarsa.load(path, **{name: value})
    np.testing.assert_array_equal(AdaptiveLinearSarsa.load(path).q_values(MC_STATES), q)  # the file is intact


@pytest.mark.parametrize(("name", "value", "error", "words"), BAD_HYPERPARAMETERS, ids=HYPERPARAMETER_IDS)
def test_a_bad_hyperparameter_is_refused_in_custom_objects(
    saved: tuple[Path, np.ndarray], name: str, value: Any, error: type, words: str
) -> None:
    path, q = saved
    if (name, value) == ("learning_rate", 0):  # rl-zoo3's enjoy loads models to watch them so: learn refuses it
        watched = AdaptiveLinearSarsa.load(path, custom_objects={name: value})
        np.testing.assert_array_equal(watched.q_values(MC_STATES), q)
        with pytest.raises(error, match=words):
            watched.learn(100)
        assert watched.num_timesteps == 300
    else:
        with pytest.raises(error, match=words):
            AdaptiveLinearSarsa.load(path, custom_objects={name: value})
    np.testing.assert_array_equal(AdaptiveLinearSarsa.load(path).q_values(MC_STATES), q)


@pytest.mark.parametrize(
    ("value", "error", "words"),
    [(0, ValueError, r"stats_window_size must be >= 1 \(episodes"), (2.5, TypeError, r"stats_window_size must be an")],
)
def test_stats_window_size_is_a_positive_integer(value: Any, error: type, words: str) -> None:
    with pytest.raises(error, match=words):
        AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", stats_window_size=value)


def test_the_boundaries_of_every_range_are_accepted() -> None:
    """0 and 1 are valid for gamma, lambda and epsilon, 0 for the trace threshold; ints become floats."""
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", gamma=1, trace_decay=0, exploration_rate=1, trace_threshold=0, seed=0
    )
    assert (model.gamma, model.trace_decay, model.exploration_rate, model.trace_threshold) == (1.0, 0.0, 1.0, 0.0)
    assert all(type(v) is float for v in (model.gamma, model.trace_decay, model.exploration_rate))
    model.learn(100)
    linear = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", learning_rate=lambda p: 0.01 * p,
                                 step_size="constant", seed=0)  # fmt: skip
    linear.learn(100)
    # the last step's size is the schedule at the progress before it (1 - 99/100); it reaches 0 after
    assert linear.alpha == pytest.approx(0.01 * (1 - 99 / 100)) and linear.lr_schedule(0.0) == 0.0


def test_an_assignment_takes_effect(tmp_path: Path) -> None:
    """A valid assignment is stored checked and reaches what depends on it: the schedule and the live step size,
    the policy's epsilon, per-function step sizes for step_size='auto'."""
    model = learned(step_size="constant", learning_rate=0.02)
    model.learning_rate = 0.01
    assert model.lr_schedule(1.0) == 0.01 and model.alpha == 0.01
    model.learn(50, reset_num_timesteps=False)
    assert model.alpha == 0.01  # the constant step size follows the new schedule
    model.exploration_rate = 0.25
    assert model.policy.epsilon == 0.25
    model.step_size = "auto"
    assert model.extractor.sarsa.step_sizes
    model.learn(50, reset_num_timesteps=False)
    assert np.all(np.isfinite(model.extractor.weights))
    model.gamma = np.float32(0.5)
    assert model.gamma == 0.5 and type(model.gamma) is float


# ---------------------------------------------------------------- learn's own arguments


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        (dict(total_timesteps=-1), ValueError, r"total_timesteps must be >= 1 \(environment steps.*got -1"),
        (dict(total_timesteps=0), ValueError, r"total_timesteps must be >= 1 .*got 0"),
        (dict(total_timesteps=math.nan), TypeError, r"total_timesteps must be an integer .*got float nan"),
        (dict(total_timesteps=math.inf), TypeError, r"total_timesteps must be an integer .*got float inf"),
        (dict(total_timesteps=1000.5), TypeError, r"total_timesteps must be an integer .*got float 1000.5"),
        (dict(total_timesteps="1000"), TypeError, r"total_timesteps must be an integer .*got str '1000'"),
        (dict(total_timesteps=None), TypeError, r"total_timesteps must be an integer .*got NoneType"),
        (dict(total_timesteps=True), TypeError, r"total_timesteps must be an integer .*got bool"),
        (dict(total_timesteps=[1000]), TypeError, r"total_timesteps must be an integer .*got list"),
        (dict(total_timesteps=1000, log_interval=0), ValueError, r"log_interval must be >= 1 \(episodes between"),
        (dict(total_timesteps=1000, log_interval=-4), ValueError, r"log_interval must be >= 1 .*None for no logs"),
        (dict(total_timesteps=1000, log_interval=1.5), TypeError, r"log_interval must be an integer .*got float"),
        (dict(total_timesteps=1000, log_interval="4"), TypeError, r"log_interval must be an integer .*got str"),
        (dict(total_timesteps=1000, log_interval=True), TypeError, r"log_interval must be an integer .*got bool"),
        (dict(total_timesteps=100, reset_num_timesteps="no"), TypeError, r"reset_num_timesteps must be True or"),
        (dict(total_timesteps=100, progress_bar=1), TypeError, r"progress_bar must be True or False, got int 1"),
    ],
)
def test_bad_learn_arguments_are_refused_before_anything_changes(
    tmp_path: Path, kwargs: dict, error: type, words: str
) -> None:
    """``learn(-1)`` and ``learn(nan)`` returned having done nothing; ``log_interval=0`` raised ZeroDivisionError
    inside ``learn``, ``learn("1000")`` a bare TypeError."""
    model = learned()
    before = snapshot(model)
    steps = model.num_timesteps
    with pytest.raises(error, match=words):
        model.learn(**kwargs)
    assert model.num_timesteps == steps
    assert_unchanged(model, before, tmp_path)


def test_whole_float_steps_and_no_logs_are_accepted() -> None:
    """``learn(1e3)`` (SB3's examples write it so) runs 1000 steps; ``log_interval=None`` writes no logs."""
    model = learned(steps=int(1e3))
    assert model.num_timesteps == 1000
    model.learn(2e2, log_interval=None, reset_num_timesteps=False)
    assert model.num_timesteps == 1200


# ---------------------------------------------------------------- every keyword used or refused

#: (features_extractor_kwargs, words): a keyword the chosen basis or family does not use (the landed package
#: ignored Fourier scale=50, B-spline n_centres=99, RBF order=7 and reported an internal function's keyword for
#: split_tolerance with basis='fixed')
UNUSED_KEYWORDS = [
    (
        dict(family="fourier", scale=50),
        r"family='fourier' \(a comparison family\) does not use .*\['scale'\]; it "
        r"takes \['order'\]",
    ),
    (dict(family="bspline", n_centres=99), r"family='bspline' \(a wavelet family\) does not use .*\['n_centres'\]"),
    (dict(family="rbf", order=7), r"family='rbf' .*\['order'\]; it takes \['n_centres', 'rbf_width'\]"),
    (dict(family="polynomial", n_tiles=4), r"family='polynomial' .*\['n_tiles'\]; it takes \['order'\]"),
    (dict(family="tiles", order=2), r"family='tiles' \(tile coding\) does not use .*\['order'\]"),
    (
        dict(family="tiles", scale=1),
        r"family='tiles' .*\['scale'\]; it takes \['binary', 'n_tiles', 'n_tilings', 'tile_offsets', 'tile_width'\]",
    ),
    (dict(family="haar", n_tilings=2), r"family='haar' \(a wavelet family\) .*\['n_tilings'\]"),
    (dict(family="rbf", scale=1, n_centres=4), r"family='rbf' .*\['scale'\]"),
    (dict(family="fourier", rbf_width=2.0), r"family='fourier' .*\['rbf_width'\]"),
    (
        dict(split_tolerance=0.1),
        r"split_tolerance=0.1, a keyword of the adaptive bases \(basis='awr', "
        r"basis='mawb'\); basis='fixed' \(the default\) does not grow",
    ),
    (dict(basis="fixed", conjunction_tolerance="auto"), r"\(basis='ibfdd', basis='mawb'\).*Pass basis='mawb'"),
    (dict(per_action=True), r"per_action=True, a keyword of the adaptive bases"),
    (dict(max_basis_size=50), r"max_basis_size=50, a keyword of the adaptive bases"),
    (dict(basis="mawb", family="tiles", n_tiles=4, order=2), r"family='tiles' \(Haar tiles with basis='mawb'\)"),
    (dict(basis="awr", family="tiles", variant="full"), r"with basis='awr'\) does not use the keyword\(s\) \['var"),
    (dict(basis="mawb", n_tiles=4), r"family='bspline' \(a wavelet family with basis='mawb'\) .*\['n_tiles'\]"),
    (dict(basis="awr", conjunction_tolerance=0.1), r"basis='awr' does not take the keyword\(s\) \['conjunction_t"),
    (dict(basis="ibfdd", split_tolerance=0.1), r"basis='ibfdd' does not take the keyword\(s\) \['split_tolerance"),
    (dict(basis="mawb", n_centres=6), r"basis='mawb' does not take the keyword\(s\) \['n_centres'\]"),
    (dict(basis="ifdd", scale=1), r"basis='ifdd' does not take the keyword\(s\) \['scale'\]"),
    (dict(basis="awr", max_candidates=10), r"basis='awr' does not take the keyword\(s\) \['max_candidates'\]"),
]


@pytest.mark.parametrize(("extractor", "words"), UNUSED_KEYWORDS, ids=[str(e)[:50] for e, _ in UNUSED_KEYWORDS])
def test_a_keyword_the_basis_does_not_use_is_refused(extractor: dict, words: str) -> None:
    with pytest.raises(TypeError, match=words):
        sarsa("MountainCar-v0", **extractor)


#: (policy_kwargs, words): keywords at the wrong level (``policy_kwargs=dict(basis="mawb")`` gave no hint)
WRONG_LEVEL = [
    (
        dict(basis="mawb"),
        r"basis='mawb', a basis keyword one level too high: pass "
        r"policy_kwargs=dict\(features_extractor_kwargs=dict\(basis='mawb'\)\)",
    ),
    (dict(family="haar"), r"family='haar', a basis keyword one level too high"),
    (dict(scale=2), r"features_extractor_kwargs=dict\(scale=2\)"),
    (dict(observation_bounds=(-1, 1)), r"observation_bounds=\(-1, 1\), a basis keyword one level too high"),
    (dict(split_tolerance=0.5), r"features_extractor_kwargs=dict\(split_tolerance=0.5\)"),
    (dict(per_action=True), r"features_extractor_kwargs=dict\(per_action=True\)"),
    (dict(gamma=0.9), r"policy_kwargs holds gamma=0.9, a setting of the learner.*AdaptiveLinearSarsa\(\.\.\., gamma="),
    (dict(learning_rate=0.1), r"AdaptiveLinearSarsa\(\.\.\., learning_rate=0.1\)"),
    (dict(epsilon=0.1), r"epsilon=0.1, a setting of the learner.*AdaptiveLinearSarsa\(\.\.\., exploration_rate=0.1"),
    (dict(lr_schedule=None), r"policy_kwargs holds 'lr_schedule', which AdaptiveLinearSarsa sets itself"),
    (
        dict(net_arch=[64]),
        r"WaveletPolicy does not take the keyword 'net_arch' in policy_kwargs; it takes "
        r"\['features_extractor_class', 'features_extractor_kwargs', 'normalize_images'\]",
    ),
    (
        dict(features_extractor_kwargs=dict(gamma=0.9)),
        r"features_extractor_kwargs holds gamma=0.9, a setting of "
        r"the learner, not of the basis",
    ),
    (dict(features_extractor_kwargs=dict(exploration_rate=0.1)), r"AdaptiveLinearSarsa\(\.\.\., exploration_rate"),
    (dict(features_extractor_kwargs=dict(epsilon=0.1)), r"AdaptiveLinearSarsa\(\.\.\., exploration_rate=0.1\)"),
    (dict(features_extractor_kwargs=dict(normalize_images=False)), r"'normalize_images', a keyword of the policy"),
    (dict(features_extractor_kwargs=dict(n_actions=3)), r"'n_actions', which the learner sets itself"),
    (dict(features_extractor_kwargs="mawb"), r"features_extractor_kwargs must be a dict, got str 'mawb'"),
]


@pytest.mark.parametrize(("policy_kwargs", "words"), WRONG_LEVEL, ids=[str(p)[:50] for p, _ in WRONG_LEVEL])
def test_a_keyword_at_the_wrong_level_names_the_right_place(policy_kwargs: dict, words: str) -> None:
    with pytest.raises(TypeError, match=words):
        AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", policy_kwargs=policy_kwargs)


def test_policy_kwargs_must_be_a_dict() -> None:
    with pytest.raises(TypeError, match=r"policy_kwargs must be a dict, got list .*features_extractor_kwargs"):
        AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", policy_kwargs=[("basis", "mawb")])


# ---------------------------------------------------------------- size guards on candidates and initial functions

#: the 19-lane car, 20 dimensions, 3 actions
CAR = 20


@pytest.mark.parametrize(
    ("basis", "kwargs", "words"),
    [
        # the landed package: still building after 100 s at 3.9 GB
        ("mawb", dict(scale=8, max_scale=8), r"190 x 258\^2 = 12,647,160 conjunction candidates"),
        ("mawb", dict(scale=7), r"190 x 130\^2 = 3,211,000 conjunction candidates"),  # 38 s, 1.4 GB
        ("ibfdd", dict(scale=7), r"190 x 130\^2 = 3,211,000"),  # 36 s, 1.4 GB
        ("mawb", dict(scale=6), r"190 x 66\^2 = 827,640 conjunction candidates"),  # 7.6 s, 272 MB
        ("mawb", dict(scale=5, per_action=True), r"3 bases x D \(D - 1\) / 2 x n\^2 = 3 bases x 190 x 34\^2 = 658,920"),
        ("ibfdd", dict(family="tiles", n_tiles=40), r"190 x 40\^2 = 304,000 conjunction candidates"),
        ("mawb", dict(scale=4, max_candidates=1000), r"= 61,560 conjunction candidates.*max_candidates=1,000"),
    ],
)
def test_a_candidate_set_too_large_is_refused_before_it_is_built(basis: str, kwargs: dict, words: str) -> None:
    per_action = kwargs.pop("per_action", False)
    message = refused(
        ValueError, words, lambda: make_adaptive_basis(CAR, basis, n_actions=3, per_action=per_action, **kwargs)
    )
    assert "above max_candidates=" in message and "lower scale" in message and "basis='awr'" in message


@pytest.mark.parametrize(
    ("n_dims", "kwargs"),
    [
        (2, dict(basis="ibfdd", scale=1)),
        (3, dict(basis="mawb", scale=2, per_action=True, initial_basis="atoms")),
        (4, dict(basis="mawb", family="tiles", n_tiles=3, initial_basis="atoms")),
        (5, dict(basis="ibfdd", family="haar", scale=1, per_action=True)),
        (3, dict(basis="mawb", family="db2", scale=1, initial_basis="atoms")),
    ],
)
def test_the_counted_candidates_are_the_built_ones_and_the_limit_is_exact(n_dims: int, kwargs: dict) -> None:
    """``owners x D (D - 1) / 2 x n^2`` equals the candidates built; the limit accepts that count, refuses one less."""
    basis = kwargs.pop("basis")
    built = make_adaptive_basis(n_dims, basis, n_actions=3, **kwargs)
    per_dim = len(built.initial_atoms) // n_dims
    owners = len(built.owners)
    assert built.n_candidates == owners * n_dims * (n_dims - 1) // 2 * per_dim**2
    assert make_adaptive_basis(n_dims, basis, n_actions=3, max_candidates=built.n_candidates, **kwargs).n_candidates
    with pytest.raises(ValueError, match=rf"= {built.n_candidates:,} conjunction candidates.*max_candidates="
                       rf"{built.n_candidates - 1:,}"):  # fmt: skip
        make_adaptive_basis(n_dims, basis, n_actions=3, max_candidates=built.n_candidates - 1, **kwargs)


def test_a_tensor_start_on_two_dimensions_has_no_candidate_that_is_a_basis_function() -> None:
    """IBFDD from the full tensor product of MountainCar's 2 dimensions: every cross pair is already a function, so
    there are no candidates (adding one crashed with "Tile ... already exists" during learn); 3 dimensions keep
    the 3 x 4^2 x 3 pairs, none of which is a (3-atom) basis function."""
    model = sarsa("MountainCar-v0", basis="ibfdd", initial_basis="tensor", scale=1, conjunction_tolerance=0.0)
    assert (model.extractor.basis.n_basis, model.extractor.basis.n_candidates) == (16, 0)
    model.learn(300)
    assert model.extractor.basis.n_basis == 16 and np.all(np.isfinite(model.extractor.weights))
    assert make_adaptive_basis(3, "ibfdd", initial_basis="tensor", scale=1).n_candidates == 3 * 4**2


def test_the_vectorised_candidates_are_the_loop_ones() -> None:
    """``TileSet.add_many`` stores what ``add`` called row by row stores: the same ids, fields, pool, anchor lists
    and index (the candidate construction of every run depends on it; the fingerprints pin whole runs)."""
    basis = make_adaptive_basis(3, "mawb", scale=2, per_action=True, n_actions=2, initial_basis="atoms")
    atoms, dims = basis.initial_atoms, basis.atoms.dim
    one_by_one = TileSet(basis.atoms)
    for owner in basis.owners:
        for i, a in enumerate(atoms):
            for b in atoms[i + 1 :]:
                if dims[a] != dims[b]:
                    one_by_one.add(owner, one_by_one.canonical((a, b)))
    triples = [one_by_one.canonical(t) for t in zip(atoms[:6], atoms[6:12], atoms[12:18], strict=True)]
    for key in triples:
        one_by_one.add(-1, key)
    bulk = basis.ibfdd.candidates  # built by add_many
    bulk.add_many(np.full(len(triples), -1), np.asarray(triples))
    expected, got = one_by_one.get_state(), bulk.get_state()
    assert expected.keys() == got.keys()
    for key in expected:
        np.testing.assert_array_equal(np.asarray(got[key]), np.asarray(expected[key]), err_msg=key)
    assert bulk._keys == one_by_one._keys
    with pytest.raises(ValueError, match="a tile that already exists"):
        bulk.add_many(np.array([-1]), np.asarray(triples[:1]))
    with pytest.raises(ValueError, match="sorted by dimension"):
        bulk.add_many(np.array([-1]), np.asarray([triples[0][::-1]]))


@pytest.mark.parametrize(
    ("n_dims", "basis", "kwargs", "words"),
    [
        (
            2,
            "awr",
            dict(initial_basis="atoms", scale=17, max_scale=17),
            r"D x 131074 = 2 x 131074 = 262,148 functions, above "
            r"max_initial_functions=100,000",
        ),
        (8, "awr", dict(scale=1, per_action=True), r"3 x 4\^8 = 196,608 functions.*initial_basis='atoms'"),
        (1, "mawb", dict(scale=17, max_scale=20), r"= 131,074 functions, above max_initial_functions"),
        (3, "awr", dict(scale=2, max_initial_functions=200), r"6\^3 = 216 functions, above max_initial_functions=200"),
        (2, "ifdd", dict(n_tiles=60_000), r"D x n_tiles = 2 x 60000 = 120,000 functions, above max_initial_functions"),
        (2, "ifdd+", dict(n_tiles=6, per_action=True, max_initial_functions=35), r"3 x 2 x 6 = 36 functions"),
    ],
)
def test_an_initial_adaptive_basis_too_large_is_refused(n_dims: int, basis: str, kwargs: dict, words: str) -> None:
    """An adaptive basis is stored function by function: 262,148 initial functions took 14 s and 640 MB."""
    per_action = kwargs.pop("per_action", False)
    refused(ValueError, words, lambda: make_adaptive_basis(n_dims, basis, 3, per_action, **kwargs))


def test_a_candidate_set_just_under_the_default_limit_is_built() -> None:
    """The 20-D car at scale 5: 190 x 34^2 = 219,640 candidates, under the default 250,000 (it builds in seconds)."""
    assert DEFAULT_MAX_CANDIDATES == 250_000
    assert make_adaptive_basis(CAR, "mawb", n_actions=3, scale=5).n_candidates == 219_640


# ---------------------------------------------------------------- bounds from every source


@pytest.mark.parametrize(
    ("bounds", "words"),
    [
        (([-1.2, -1e7], [0.6, 1e7]), r"dimension 1 has low bound -10000000.0 from observation_bounds.*at most 1e\+06"),
        (([-1.2, -0.07], [0.6, 1e9]), r"dimension 1 has high bound 1000000000.0 from observation_bounds"),
        ((-1e7, 1e7), r"dimension 0 has low bound -10000000.0 from observation_bounds.*squeeze every observation"),
        (([-1.2, -np.inf], [0.6, 0.07]), r"low bound -inf from observation_bounds, which cannot be scaled"),
        (([0.6, -0.07], [-1.2, 0.07]), r"dimension 0 has high \(-1.2\) <= low \(0.6\) from observation_bounds"),
    ],
)
def test_observation_bounds_are_held_to_the_box_limits(bounds: Any, words: str) -> None:
    """Bounds of 1e9 made the basis see every state as one point (Q spread 3e-12, one action everywhere)."""
    with pytest.raises(ValueError, match=words):
        sarsa("MountainCar-v0", observation_bounds=bounds)


@pytest.mark.parametrize(
    ("clip", "words"),
    [
        (math.inf, r"low bound -inf from VecNormalize\(clip_obs=inf\).*VecNormalize's default clip_obs=10.0"),
        (1e9, r"from VecNormalize\(clip_obs=1000000000.0\).*at most 1e\+06"),
        (0.0, r"high \(0.0\) <= low \(-0.0\) from VecNormalize\(clip_obs=0.0\)"),
    ],
)
def test_vec_normalize_bounds_are_held_to_the_same_limits(clip: float, words: str) -> None:
    """``VecNormalize(clip_obs=inf)`` was refused as "observation_bounds must be finite" though none were given."""
    env = VecNormalize(make_vec_env("MountainCar-v0", n_envs=1, seed=0), norm_obs=True, clip_obs=clip)
    with pytest.raises(ValueError, match=words):
        AdaptiveLinearSarsa("WaveletPolicy", env, seed=0)


def test_a_box_beyond_the_limit_names_the_box() -> None:
    env = gym.make("MountainCar-v0")
    env.observation_space = gym.spaces.Box(np.array([-1.2, -1e9]), np.array([0.6, 1e9]))
    with pytest.raises(ValueError, match=r"from the observation space \(Box\).*Pass observation_bounds"):
        sarsa(env)


# ---------------------------------------------------------------- files of other algorithms


@pytest.fixture(scope="module")
def foreign(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Untrained models of six SB3 algorithms, saved."""
    folder = tmp_path_factory.mktemp("foreign")
    paths = {}
    for name, env in (("DQN", "MountainCar-v0"), ("PPO", "MountainCar-v0"), ("A2C", "MountainCar-v0"),
                      ("SAC", "Pendulum-v1"), ("TD3", "Pendulum-v1"), ("DDPG", "Pendulum-v1")):  # fmt: skip
        getattr(stable_baselines3, name)("MlpPolicy", env, policy_kwargs=dict(net_arch=[4]), seed=0).save(folder / name)
        paths[name] = folder / f"{name}.zip"
    return paths


FOREIGN = [("DQN", "DQN"), ("PPO", "PPO"), ("A2C", "A2C"), ("SAC", "SAC"), ("TD3", "DDPG or TD3"),
           ("DDPG", "DDPG or TD3")]  # fmt: skip


@pytest.mark.parametrize(("saved_by", "named"), FOREIGN)
def test_load_names_the_algorithm_of_a_foreign_file(foreign: dict[str, Path], saved_by: str, named: str) -> None:
    with pytest.raises(ValueError, match=rf"This file holds a {named} model, not an AdaptiveLinearSarsa one"):
        AdaptiveLinearSarsa.load(foreign[saved_by])


@pytest.mark.parametrize(("saved_by", "named"), FOREIGN)
def test_set_parameters_names_the_algorithm_of_a_foreign_file(
    tmp_path: Path, foreign: dict[str, Path], saved_by: str, named: str
) -> None:
    model = learned()
    before = snapshot(model)
    with pytest.raises(ValueError, match=rf"This file holds a {named} model, not an AdaptiveLinearSarsa one"):
        model.set_parameters(foreign[saved_by])
    assert_unchanged(model, before, tmp_path)


def test_a_foreign_file_object_is_refused_and_an_own_one_still_loads(
    foreign: dict[str, Path], saved: tuple[Path, np.ndarray]
) -> None:
    """An open file is read for its algorithm and rewound, so SB3 reads it whole after the check."""
    with open(foreign["DQN"], "rb") as file, pytest.raises(ValueError, match="holds a DQN model"):
        AdaptiveLinearSarsa.load(file)
    path, q = saved
    with open(path, "rb") as file:
        np.testing.assert_array_equal(AdaptiveLinearSarsa.load(file).q_values(MC_STATES), q)
    model = learned()
    model.set_parameters(path)
    np.testing.assert_array_equal(model.q_values(MC_STATES), q)


def test_an_unknown_load_keyword_is_refused(saved: tuple[Path, np.ndarray]) -> None:
    path, q = saved
    with pytest.raises(TypeError, match=r"load\(\) got the keyword\(s\) \['gama'\], which AdaptiveLinearSarsa "
                       r"neither takes nor saves.*'gamma'"):  # fmt: skip
        AdaptiveLinearSarsa.load(path, gama=0.9)
    loaded = AdaptiveLinearSarsa.load(path, gamma=0.5, custom_objects={"exploration_rate": 0.1})
    assert (loaded.gamma, loaded.exploration_rate) == (0.5, 0.1)
    np.testing.assert_array_equal(loaded.q_values(MC_STATES), q)
