"""The plotting module: the value grid is the model's own Q, tile supports contain the states they are active at."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.bases import make_fixed_basis
from sb3_mawb.plotting import plot_basis_histogram, plot_value_function, value_grid


@pytest.fixture(scope="module")
def model() -> AdaptiveLinearSarsa:
    m = AdaptiveLinearSarsa(
        "WaveletPolicy", "MountainCar-v0", seed=3, policy_kwargs=dict(features_extractor_kwargs=dict(scale=1))
    )
    m.learn(3000)
    return m


def test_value_grid_is_max_q(model: AdaptiveLinearSarsa) -> None:
    grid = value_grid(model, resolution=7)
    low, high = model.observation_space.low, model.observation_space.high
    assert grid["x"][0] == pytest.approx(low[0]) and grid["x"][-1] == pytest.approx(high[0])
    for iy in (0, 3, 6):
        for ix in (0, 2, 5):
            q = model.policy.q_values(np.array([grid["x"][ix], grid["y"][iy]]))[0]
            assert grid["value"][iy, ix] == pytest.approx(q.max(), abs=1e-12)
            assert grid["action"][iy, ix] == int(np.argmax(q))


@pytest.mark.parametrize("kwargs", [dict(family="bspline", order=2, scale=1), dict(family="tiles", n_tiles=5)])
def test_tile_supports_contain_active_states(kwargs: dict) -> None:
    basis = make_fixed_basis(2, **kwargs)
    tiles = basis.tiles()
    rng = np.random.default_rng(0)
    for s in rng.random((200, 2)):
        idx, _ = basis.active(s)
        assert np.all(tiles["lo"][idx] <= s) and np.all(s <= tiles["hi"][idx])
    assert np.all(tiles["n_factors"] == 2)


def test_figures_smoke(model: AdaptiveLinearSarsa) -> None:
    fig = plot_value_function(model, resolution=20)
    assert len(fig.axes) == 4  # two panels, two colour bars
    assert len(fig.axes[0].patches) == model.policy.n_basis
    fig = plot_basis_histogram(model)
    assert sum(p.get_height() for p in fig.axes[0].patches) == model.policy.n_basis


def test_value_grid_needs_two_dims() -> None:
    m = AdaptiveLinearSarsa(
        "WaveletPolicy", "Acrobot4D-v0", policy_kwargs=dict(features_extractor_kwargs=dict(scale=0))
    )
    with pytest.raises(ValueError, match="2-D"):
        value_grid(m)
