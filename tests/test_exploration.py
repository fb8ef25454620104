"""Exploration and discount defaults: the epsilon schedule by hand, a +1-a-step chain, the discount warnings."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_mawb import AdaptiveLinearSarsa
from sb3_mawb.sarsa.exploration import DEFAULT_EXPLORATION, EpsilonSchedule
from sb3_mawb.sarsa.sarsa import GAMMA_WARN_EPISODES
from tests.helpers import Actions

#: the chain's episode cap (it never terminates)
CHAIN_STEPS = 10


class Chain(gym.Env):
    """Two states observed as 0 and 1; action ``a`` moves to state ``a``; +1 every step, no termination (a
    ``TimeLimit`` truncates it). Every (state, action) is worth ``1 / (1 - gamma)``."""

    observation_space = gym.spaces.Box(0.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        return np.full(1, float(action), np.float32), 1.0, False, False, {}


def chain() -> gym.Env:
    return TimeLimit(Chain(), CHAIN_STEPS)


def test_schedule_by_hand() -> None:
    """epsilon(t) = final + (initial - final)(1 - t / n) for t < n, then final: from 1 to 0.05 over 4 steps."""
    schedule = EpsilonSchedule(1.0, 0.05, 4)
    got = [schedule(t) for t in range(7)]
    assert got == pytest.approx([1.0, 0.7625, 0.525, 0.2875, 0.05, 0.05, 0.05], abs=1e-15)
    assert [EpsilonSchedule.constant(0.05)(t) for t in (0, 1, 10**9)] == [0.05, 0.05, 0.05]
    assert DEFAULT_EXPLORATION == EpsilonSchedule(1.0, 0.05, 5_000)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(initial=1.5), "initial must be a number in \\[0, 1\\], got 1.5"),
        (dict(final=-0.1), "final must be a number in \\[0, 1\\], got -0.1"),
        (dict(n_steps=-1), "n_steps must be an integer >= 0 \\(0: a constant epsilon\\), got -1"),
        (dict(n_steps=2.5), "got 2.5"),
    ],
)
def test_schedule_refuses_what_it_cannot_be(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        EpsilonSchedule(**kwargs)


def test_model_follows_the_schedule_over_learn_calls() -> None:
    """The clock is the model's experience: a second ``learn`` (which restarts num_timesteps) goes on from it,
    also after save and load; a float is the thesis' constant epsilon."""
    model = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0, exploration_rate=EpsilonSchedule(1.0, 0.0, 200))
    model.learn(100)
    assert model.exploration_rate == 0.5 and model.policy.epsilon == 0.5
    model.learn(50)
    assert model.exploration_rate == 0.25 and model.exploration_steps == 100
    model.learn(100)
    assert model.exploration_rate == 0.0
    constant = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0, exploration_rate=0.05)
    assert constant.exploration_schedule == EpsilonSchedule(0.05, 0.05, 0)
    constant.learn(20)
    assert constant.exploration_rate == 0.05


def test_save_load_keeps_the_schedule_clock(tmp_path) -> None:
    model = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0, exploration_rate=EpsilonSchedule(1.0, 0.0, 200))
    model.learn(100)
    model.save(tmp_path / "m")
    loaded = AdaptiveLinearSarsa.load(tmp_path / "m", env=chain())
    assert loaded.exploration_schedule == EpsilonSchedule(1.0, 0.0, 200) and loaded.exploration_rate == 0.5
    loaded.learn(50)  # a new learn: the clock is 100 + 50
    assert loaded.exploration_rate == 0.25


def steps_to_try_both(model: AdaptiveLinearSarsa, budget: int) -> int:
    """The number of steps until both actions have been sent to the environment (budget + 1: not within it)."""
    recorder = Actions()
    model.learn(budget, callback=recorder)
    seen: set[int] = set()
    for step, action in enumerate(recorder.actions, start=1):
        seen.add(action)
        if len(seen) == 2:
            return step
    return budget + 1


#: the default learner tries both actions within this many steps (see the test's docstring)
BOTH_ACTIONS_WITHIN = 20


def test_default_learner_tries_both_actions_on_a_positive_chain() -> None:
    """With the default schedule epsilon(t) >= 1 - 0.95 t / 5000 >= 0.996 for t <= 20, and an exploring step picks
    either action with probability 1/2, so an action is missed in the first 20 steps with probability at most
    (1 - 0.996 / 2)^20 < 1e-6 (whatever the greedy choice); measured 2-3 steps on every seed. On +1 a step, Q = 0
    at the start is pessimistic: once the first action's Q is above 0 the thesis' constant epsilon 0.05 leaves it
    with probability 0.025 a step (40 steps on average); measured 43 and 108 steps on seeds 0 and 2 (2-7 on the
    others, where the first move changed the state before the greedy choice settled)."""
    for seed in range(10):
        model = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=seed)
        assert steps_to_try_both(model, 200) <= BOTH_ACTIONS_WITHIN
    thesis = [
        steps_to_try_both(AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=seed, exploration_rate=0.05), 200)
        for seed in range(10)
    ]
    assert thesis[0] > 2 * BOTH_ACTIONS_WITHIN and thesis[2] > 4 * BOTH_ACTIONS_WITHIN


def start_q(model: AdaptiveLinearSarsa) -> np.ndarray:
    return model.q_values(np.array([[0.0], [1.0]]))


def test_auto_step_size_does_not_lock_on_the_chain() -> None:
    """At gamma 0.99 every (state, action) of the chain is worth 1 / (1 - 0.99) = 100. With the former defaults
    (constant epsilon 0.05, ``auto_step_start`` 0.01) ``step_size="auto"`` locks: the first action's Q grows while
    the other's stays near 0 and the greedy policy never leaves it (after 2,000 steps the smallest Q is 0.4-1.2
    against a largest of 32-45 on 3 seeds). The defaults learn every Q: 84.0-86.1 on the 3 seeds. Each change alone
    goes part of the way: the schedule with start 0.01 learns both actions but slowly (14-21), start 0.1 with
    epsilon 0.05 still leaves one Q at 7-26 against 68-87."""
    for seed in range(3):
        model = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=seed, step_size="auto", gamma=0.99)
        model.learn(2_000)
        q = start_q(model)
        assert q.min() > 70.0 and q.max() < 100.0 and q.max() / q.min() < 1.1
        former = dict(exploration_rate=0.05, auto_step_start=0.01, gamma=0.99)
        locked = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=seed, step_size="auto", **former)
        locked.learn(2_000)
        q = start_q(locked)
        assert q.min() < 0.1 * q.max() and q.min() < 5.0


def test_gamma_1_on_a_task_without_termination_warns() -> None:
    """The chain is only ever truncated, after 10 steps: at gamma 1 its values have no fixed point. The learner
    warns once, at the end of episode GAMMA_WARN_EPISODES, and names the gamma whose horizon is half an episode,
    1 - 2 / 10 = 0.8."""
    steps = GAMMA_WARN_EPISODES * CHAIN_STEPS
    model = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0, gamma=1.0)
    model.learn(steps - 1)
    match = f"gamma is 1 and none of the first {GAMMA_WARN_EPISODES} episodes terminated .* 1 - 2 / 10 = 0.8 unless"
    with pytest.warns(RuntimeWarning, match=match):
        model.learn(1, reset_num_timesteps=False)  # the last step of episode 50
    assert model.terminations == 0 and model._episode_num == GAMMA_WARN_EPISODES


def test_a_horizon_longer_than_the_episodes_of_a_task_without_termination_warns() -> None:
    """Below 1 the chain's values head for 1 / (1 - gamma), reached from 0 only after many times the horizon: at
    the default 0.999 (a horizon of 1,000 steps, 100 times the 10-step episodes) they are 102.8-105.5 of 1,000 after
    the 500 steps of 50 episodes, and the learner warns; at gamma 0.9 (a horizon of 10 steps, one episode) they are
    within 0.5 of their 10 (truncation is bootstrapped: taken for termination, Q would be the steps left, 1 to 10)
    and it does not. Without a Monitor (a VecEnv given as it is) the episodes' length is
    unknown and only gamma 1 warns."""
    steps = GAMMA_WARN_EPISODES * CHAIN_STEPS
    default = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0)
    assert default.gamma == 0.999
    match = "gamma is 0.999 .* the horizon 1 / \\(1 - gamma\\) = 1,000 steps is 100.0 times the episodes' 10"
    with pytest.warns(RuntimeWarning, match=match):
        default.learn(steps)
    q = start_q(default)
    assert np.all(q > 100.0) and np.all(q < 110.0)
    short = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0, gamma=0.9)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        short.learn(steps)
        AdaptiveLinearSarsa("WaveletPolicy", DummyVecEnv([chain]), seed=0).learn(steps)
    assert short._episode_num == GAMMA_WARN_EPISODES
    assert start_q(short) == pytest.approx(np.full((2, 2), 10.0), abs=0.5)
    with pytest.warns(RuntimeWarning, match="gamma is 1 .* Pass gamma < 1 unless"):
        AdaptiveLinearSarsa("WaveletPolicy", DummyVecEnv([chain]), seed=0, gamma=1.0).learn(steps)


def test_an_epsilon_set_by_hand_replaces_the_schedule(tmp_path) -> None:
    """Assigning ``exploration_rate`` or passing it to ``load`` fixes epsilon there: ``learn`` keeps it."""
    model = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0)
    assert model.exploration_rate == 1.0 and model.exploration_schedule == DEFAULT_EXPLORATION
    model.exploration_rate = 0.3
    assert model.exploration_schedule == EpsilonSchedule.constant(0.3) and model.policy.epsilon == 0.3
    model.learn(50)
    assert model.exploration_rate == 0.3
    model.exploration_rate = 0.3  # the schedule's own value: nothing changes
    assert model.exploration_schedule == EpsilonSchedule.constant(0.3)
    fresh = AdaptiveLinearSarsa("WaveletPolicy", chain(), seed=0)
    fresh.learn(100)  # 1 - 0.95 * 100 / 5000 = 0.981
    assert fresh.exploration_rate == pytest.approx(0.981)
    fresh.save(tmp_path / "m")
    loaded = AdaptiveLinearSarsa.load(tmp_path / "m", env=chain(), custom_objects={"exploration_rate": 0.2})
    assert loaded.exploration_schedule == EpsilonSchedule.constant(0.2) and loaded.policy.epsilon == 0.2
    loaded.learn(50, reset_num_timesteps=False)
    assert loaded.exploration_rate == 0.2
    kept = AdaptiveLinearSarsa.load(tmp_path / "m", env=chain())
    assert kept.exploration_schedule == DEFAULT_EXPLORATION and kept.exploration_rate == pytest.approx(0.981)
