"""The throughput helpers of the benchmarks (sb3_mawb.experiments.throughput): they run and count what they say."""

from __future__ import annotations

from functools import partial

import pytest

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.experiments.throughput import floor_rate, learn_rate

BSPLINE = dict(basis="fixed", family="bspline", order=2, scale=2)


def model(kwargs: dict) -> partial:
    return partial(
        AdaptiveLinearSarsa, "WaveletPolicy", "MountainCar-v0", seed=0,
        policy_kwargs=dict(features_extractor_kwargs=kwargs),
    )  # fmt: skip


def test_learn_rate_reports_the_basis_size() -> None:
    rate, n_basis = learn_rate(model(BSPLINE), 300)
    assert n_basis == 36 and rate > 0.0  # 6 x 6 order-2 B-splines at scale 2


def test_learn_rate_warms_up_the_continuing_learn() -> None:
    made: list[AdaptiveLinearSarsa] = []

    def make() -> AdaptiveLinearSarsa:
        made.append(model(BSPLINE)())
        return made[-1]

    learn_rate(make, 300)
    # a fresh learn of 300 steps, one step of a continuing learn (the kernels only that path loads), then the 300 timed
    assert made[0].num_timesteps == 300 + 1 + 300


def test_floor_rate_enters_the_kernels_of_the_model() -> None:
    assert floor_rate(model(BSPLINE), 300, seed=0) > 0.0
    with pytest.raises(ValueError, match="compiled kernel"):
        floor_rate(model(dict(basis="ifdd", n_tiles=4)), 300, seed=0)  # IFDD's sparse pairs have no kernel
