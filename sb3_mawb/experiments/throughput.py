"""Steps per CPU second, measured the same way by every benchmark: the bare env, the VecEnv limit, a model's learn()."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from numba import njit
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_mawb.bases.active import ActiveSet
from sb3_mawb.bases.base import KERNEL_NONE
from sb3_mawb.sarsa.sarsa import AdaptiveLinearSarsa
from sb3_mawb.sarsa.sarsa_lambda import SarsaLambda

#: the clock of every rate: this process' CPU time. Each measured loop is single-threaded, and on a shared machine
#: wall time also counts the other jobs' turns, which moved the rows of one run by up to 3x (a learner "faster"
#: than the bare env)
clock = time.process_time


def bare_rate(env_id: str, steps: int, seed: int, **env_kwargs: Any) -> float:
    """Random-action steps/s of the env itself: ``env.step`` and ``env.reset`` in a plain loop (``env_kwargs`` go
    to ``gymnasium.make``)."""
    env = gym.make(env_id, **env_kwargs)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(0, env.action_space.n, size=steps)  # type: ignore[attr-defined]
    start = clock()
    for t in range(steps):
        _, _, terminated, truncated, _ = env.step(int(actions[t]))
        if terminated or truncated:
            env.reset()
    return steps / (clock() - start)


def random_vecenv(env_id: str | gym.envs.registration.EnvSpec, steps: int, seed: int) -> tuple[DummyVecEnv, np.ndarray]:
    """A seeded, reset ``DummyVecEnv(Monitor(env))`` and ``steps`` random actions for it, shape ``(steps, 1)``."""
    env = DummyVecEnv([lambda: Monitor(gym.make(env_id))])
    env.seed(seed)
    env.reset()
    return env, np.random.default_rng(seed).integers(0, env.action_space.n, size=(steps, 1))  # type: ignore[attr-defined]


def vecenv_rate(env_id: str | gym.envs.registration.EnvSpec, steps: int, seed: int) -> float:
    """Random-action steps/s of ``DummyVecEnv(Monitor(env))``: the limit of any SB3-style training loop."""
    env, actions = random_vecenv(env_id, steps, seed)
    start = clock()
    for t in range(steps):
        env.step(actions[t])
    return steps / (clock() - start)


def learn_rate(make: Callable[[], BaseAlgorithm], steps: int) -> tuple[float, int]:
    """Steps/s of ``model.learn(steps, reset_num_timesteps=False)`` after a warm-up of 1,000 steps (numba
    compilation, buffers) and one more step through that same continuing ``learn`` (its first call in a process
    loads kernels a fresh ``learn`` does not use: 11-21 ms measured, which fell in the timed part before), and the
    number of basis functions at the end (0 for a model without a basis, such as DQN). Adaptive bases adapt
    throughout (no schedule)."""
    model = make()
    model.learn(min(1000, steps))
    model.learn(1, reset_num_timesteps=False)
    start = clock()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (clock() - start)
    return rate, model.basis.n_basis if isinstance(model, AdaptiveLinearSarsa) else 0


@njit(cache=True)
def _enter(*args):  # pragma: no cover - compiled
    """Do nothing with any arguments: the price of entering compiled code with them."""
    return 0


def floor_rate(make: Callable[[], AdaptiveLinearSarsa], steps: int, seed: int) -> float:
    """Steps/s of the least any ``AdaptiveLinearSarsa`` step can cost with this model's basis: the VecEnv limit's
    loop plus entering the step's one compiled call
    (:func:`~sb3_mawb.sarsa.kernels.transition`) with arrays of the model's sizes, doing no work.

    :param make: builds the model (an ``AdaptiveLinearSarsa`` on a single registered env).
    :param steps: steps to time.
    :param seed: the seed of the random actions.
    """
    model = make()
    basis, scaler = model.basis, model.extractor.scaler
    if basis.kernel().kind == KERNEL_NONE:
        raise ValueError(
            f"floor_rate needs a basis with a compiled kernel (every fixed basis and wavelet rule), got "
            f"{type(basis).__name__}, whose active functions are found in Python."
        )
    sarsa = SarsaLambda(basis.capacity, int(model.action_space.n))  # type: ignore[attr-defined]
    sarsa.set_inputs(basis.shrink, scaler.low, scaler.inv_range)
    sarsa.attach([ActiveSet(basis), ActiveSet(basis)])
    uniforms = np.zeros(4)
    assert model.env is not None
    env, actions = random_vecenv(model.env.envs[0].spec.id, steps, seed)  # type: ignore[attr-defined]

    def enter(obs: np.ndarray) -> int:
        return _enter(obs, sarsa.ints, sarsa.floats, uniforms, 0, 0, -1.0, 1, 0)

    enter(np.zeros(basis.n_dims, dtype=np.float32))  # compile outside the timed part
    start = clock()
    for t in range(steps):
        new_obs, rewards, dones, infos = env.step(actions[t])
        enter(new_obs[0])  # type: ignore[index]
    return steps / (clock() - start)
