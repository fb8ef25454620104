"""The statistics of docs/RESULTS.md (sb3_mawb.experiments.stats): instability, the first-episode dip, mean ± s.e."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_mawb.experiments import stats


def test_instability_counts_episodes_more_than_three_standard_deviations_below_the_mean() -> None:
    # 19 episodes at 10 and one at 0: mean 9.5, s^2 = (19 x 0.25 + 90.25) / 19 = 5, threshold 9.5 - 3 sqrt(5) = 2.79
    one_drop = np.array([10.0] * 19 + [0.0])
    assert stats.instability(one_drop) == pytest.approx(1 / 20)
    # 38 at 10, two at 0: mean 9.5, s^2 = (38 x 0.25 + 2 x 90.25) / 39 = 4.87, threshold 2.88: both count
    assert stats.instability(np.array([10.0] * 38 + [0.0, 0.0])) == pytest.approx(2 / 40)
    # no episode of 1..5 lies 3 s below the mean (the lowest is 1.26 s below)
    assert stats.instability(np.arange(1.0, 6.0)) == 0.0
    # at 1 s.e. the threshold is 9.5 - sqrt(5) = 7.26: still only the drop
    assert stats.instability(one_drop, n_se=1.0) == pytest.approx(1 / 20)
    # constant returns (MountainCar-v0's -200 cap every episode) have no drops
    assert stats.instability(np.full(80, -200.0)) == 0.0
    with pytest.raises(ValueError, match="at least 2 episodes"):
        stats.instability(np.array([1.0]))


def test_first_episode_dip_is_episode_one_minus_episode_two() -> None:
    # a dip: the second episode hits the room's -1000 cap after a first of -720
    assert stats.first_episode_dip(np.array([-720.0, -1000.0, -937.0])) == 280.0
    # a curve that climbs from the first episode (tiles) has a negative "dip"
    assert stats.first_episode_dip(np.array([-633.0, -474.0])) == -159.0
    with pytest.raises(ValueError, match="at least 2 episodes"):
        stats.first_episode_dip(np.array([-1.0]))


def test_mean_se_and_verdict() -> None:
    mean, se, n = stats.mean_se(np.array([0.05, 0.0, 0.1]))
    assert (mean, n) == (pytest.approx(0.05), 3) and se == pytest.approx(0.05 / np.sqrt(3))
    assert stats.mean_se(np.array([7.0])) == (7.0, 0.0, 1)
    with pytest.raises(ValueError, match="at least one run"):
        stats.mean_se(np.array([]))
    word, diff, se = stats.verdict(np.array([-100.0, -102.0]), np.array([-150.0, -148.0]))
    assert (word, diff) == ("better", pytest.approx(48.0)) and se == pytest.approx(np.sqrt(2.0))
