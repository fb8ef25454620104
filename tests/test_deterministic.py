"""Same seed, same run: identical actions, rewards, observations and weights; another seed gives another run."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from sb3_mawb import AdaptiveLinearSarsa

N_STEPS = 2000


class Recorder(BaseCallback):
    """Keeps ``locals["actions"]``, ``locals["rewards"]`` and ``locals["new_obs"]`` of every step."""

    def __init__(self) -> None:
        super().__init__()
        self.actions: list[int] = []
        self.rewards: list[float] = []
        self.observations: list[np.ndarray] = []

    def _on_step(self) -> bool:
        self.actions.append(int(self.locals["actions"][0]))
        self.rewards.append(float(self.locals["rewards"][0]))
        self.observations.append(np.array(self.locals["new_obs"][0]))
        return True


def run(env_id: str, seed: int, basis: dict) -> tuple[Recorder, np.ndarray]:
    # a higher exploration rate than the default makes the random draws matter on every few steps
    model = AdaptiveLinearSarsa(
        "WaveletPolicy", env_id, seed=seed, exploration_rate=0.2,
        policy_kwargs=dict(features_extractor_kwargs=basis),
    )  # fmt: skip
    record = Recorder()
    model.learn(N_STEPS, callback=record)
    assert len(record.actions) == N_STEPS
    return record, model.extractor.weights.copy()


CASES = [
    ("MountainCar-v0", dict(family="bspline", order=2, scale=2)),
    ("Acrobot-v1", dict(family="fourier", order=1)),
]


@pytest.mark.parametrize(("env_id", "basis"), CASES)
def test_same_seed_same_run(env_id: str, basis: dict) -> None:
    first, w_first = run(env_id, 7, basis)
    second, w_second = run(env_id, 7, basis)
    assert first.actions == second.actions
    assert first.rewards == second.rewards
    np.testing.assert_array_equal(np.array(first.observations), np.array(second.observations))
    np.testing.assert_array_equal(w_first, w_second)
    assert len(set(first.actions)) == 3  # every action was taken: the run exercises exploration


@pytest.mark.parametrize(("env_id", "basis"), CASES)
def test_other_seed_other_run(env_id: str, basis: dict) -> None:
    first, w_first = run(env_id, 7, basis)
    other, w_other = run(env_id, 8, basis)
    assert first.actions != other.actions
    assert not np.array_equal(np.array(first.observations), np.array(other.observations))
    assert not np.array_equal(w_first, w_other)


def test_predict_is_seeded() -> None:
    """Non-deterministic ``predict`` draws from the policy's RNG, seeded by the algorithm's seed."""
    obs = np.tile(np.array([-0.5, 0.0], dtype=np.float32), (500, 1))

    def sample(seed: int) -> np.ndarray:
        model = AdaptiveLinearSarsa("WaveletPolicy", "MountainCar-v0", seed=seed, exploration_rate=0.5)
        return model.predict(obs, deterministic=False)[0]

    a, b, c = sample(1), sample(1), sample(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # all Q are 0: ties are broken at random, so every action appears about a third of the time
    counts = np.bincount(a, minlength=3)
    assert np.all(counts > 100)
