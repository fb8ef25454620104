"""Tests of the n-lane Car Driving domain: numpy simulator, highway-env version, and their agreement."""

import copy
import os
import pickle
import subprocess
import sys

# SDL's "dummy" video driver renders all-black frames here; "offscreen" draws properly without a display.
os.environ["SDL_VIDEODRIVER"] = "offscreen"

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from highway_env.envs.common.action import DiscreteMetaAction
from highway_env.vehicle.graphics import VehicleGraphics

import sb3_mawb  # noqa: F401  (registers the environments)
from sb3_mawb.envs.car import (
    CAR_LENGTH,
    COLLISION_REWARD,
    IDLE,
    LANE_LEFT,
    LANE_RIGHT,
    OFFROAD_REWARD,
    NLaneCarEnv,
    scripted_action,
)
from sb3_mawb.envs.car_highway import NLaneCarHighwayEnv

OBS_TOLERANCE = 1e-9
"""Agreement of the two versions' observations (absolute). highway-env moves cars in 10 sub-steps of 0.1 s and the
numpy simulator in one product, so relative positions differ by floating-point rounding only (~1e-12 m)."""


def run_episode(env: gym.Env, seed: int, policy: str) -> tuple[float, int]:
    """Return and number of collisions of one episode (ends by the registration's time limit)."""
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    total, collisions, done, steps = 0.0, 0, False, 0
    while not done:
        action = scripted_action(obs, env.unwrapped.n_lanes) if policy == "scripted" else env.action_space.sample()
        obs, reward, terminated, truncated, info = env.step(action)
        assert not terminated
        total += reward
        collisions += info["collision"]
        done = truncated
        steps += 1
    assert steps == 1000
    return total, collisions


@pytest.mark.parametrize("n_lanes", [1, 3, 19, 99])
def test_check_env_numpy(n_lanes):
    env = gym.make("NLaneCar-v0", n_lanes=n_lanes)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (n_lanes + 1,)
    assert env.spec.max_episode_steps == 1000


def test_check_env_highway():
    env = gym.make("NLaneCarHighway-v0", n_lanes=3)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space == gym.make("NLaneCar-v0", n_lanes=3).observation_space


WITHOUT_HIGHWAY_ENV = """
import sys
sys.modules["highway_env"] = None  # importing highway_env (or any submodule) now raises ImportError
import gymnasium as gym
import sb3_mawb
obs, _ = gym.make("NLaneCar-v0", n_lanes=3).reset(seed=0)
print("numpy car", obs.shape)
try:
    gym.make("NLaneCarHighway-v0")
except ImportError as error:
    print("ImportError:", error)
"""


def test_without_highway_env_the_numpy_car_works_and_the_highway_car_names_the_extra():
    """The ``highway`` extra is optional: registration does not import highway-env, and making the env that
    needs it says which extra to install (a fresh interpreter, highway-env made unimportable)."""
    out = subprocess.run([sys.executable, "-c", WITHOUT_HIGHWAY_ENV], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = out.stdout.splitlines()
    assert lines[0] == "numpy car (4,)"
    assert lines[1].startswith("ImportError: NLaneCarHighway-v0 needs highway-env")
    assert 'pip install "sb3_mawb[highway]"' in lines[1]


def test_action_indices_are_highway_env_lateral_meta_actions():
    assert DiscreteMetaAction.ACTIONS_LAT == {LANE_LEFT: "LANE_LEFT", IDLE: "IDLE", LANE_RIGHT: "LANE_RIGHT"}


@pytest.mark.parametrize("env_id", ["NLaneCar-v0", "NLaneCarHighway-v0"])
def test_same_seed_same_trajectory(env_id):
    actions = np.random.default_rng(7).integers(0, 3, size=150)
    runs = []
    for seed in (11, 11, 12):
        env = gym.make(env_id, n_lanes=5)
        obs, _ = env.reset(seed=seed)
        trajectory = [obs]
        rewards = []
        for action in actions:
            obs, reward, *_ = env.step(int(action))
            trajectory.append(obs)
            rewards.append(reward)
        runs.append((np.array(trajectory), np.array(rewards)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert not np.array_equal(runs[0][0], runs[2][0])


@pytest.mark.parametrize("cls", [NLaneCarEnv, NLaneCarHighwayEnv])
def test_pickled_env_continues_identically(cls):
    env = cls(n_lanes=4)
    env.reset(seed=3)
    for action in (2, 2, 1, 0):
        env.step(action)
    clone = pickle.loads(pickle.dumps(env))
    for action in np.random.default_rng(0).integers(0, 3, size=60):
        a, b = env.step(int(action)), clone.step(int(action))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


@pytest.mark.parametrize("cls", [NLaneCarEnv, NLaneCarHighwayEnv])
def test_constructed_scene(cls):
    """Three lanes, agent in lane 2, speeds 20/22/25 m/s (closing 10/8/5 m per step), sensor 150 m."""
    env = cls(n_lanes=3)
    env.reset(seed=0)
    obs = env.set_state(2, [[41.0], [12.0, 200.0], [-3.0, 90.0]], lane_speeds=[20.0, 22.0, 25.0])
    # lane 3's car at -3 m is alongside (not yet passed by CAR_LENGTH = 5 m): distance 0
    np.testing.assert_allclose(obs, [41 / 150, 12 / 150, 0.0, 2 / 4], atol=OBS_TOLERANCE)

    # step 1, stay: lane 2's car goes 12 -> 4 m (< CAR_LENGTH): collision, the car is recycled ahead of the
    # 200 -> 192 m car by a gap drawn from np_random: 20 + Exponential(80)
    rng = copy.deepcopy(env.np_random)
    expected_gap = 20.0 + rng.exponential(80.0, size=1)[0]
    obs, reward, terminated, truncated, info = env.step(IDLE)
    assert reward == COLLISION_REWARD and info["collision"] and not terminated and not truncated
    np.testing.assert_allclose(obs, [31 / 150, 1.0, 85 / 150, 2 / 4], atol=OBS_TOLERANCE)
    rel = env.relative_positions() if cls is NLaneCarHighwayEnv else env._rel
    np.testing.assert_allclose(np.sort(rel[1][np.isfinite(rel[1])]), [192.0, 192.0 + expected_gap], atol=1e-9)

    # right to lane 3 (best lane, reward 1), to the right shoulder (-1), right again: stays on the shoulder
    expected = [
        (LANE_RIGHT, 1.0, [21 / 150, 1.0, 80 / 150, 3 / 4]),
        (LANE_RIGHT, OFFROAD_REWARD, [11 / 150, 1.0, 75 / 150, 1.0]),
        (LANE_RIGHT, OFFROAD_REWARD, [1 / 150, 1.0, 70 / 150, 1.0]),
        # lane 1's car is passed (1 -> -9 m); lane 3's car at -3 - 25 = -28 m cannot be hit any more
        (LANE_LEFT, 1.0, [1.0, 1.0, 65 / 150, 3 / 4]),
        # lane 3's passed car reaches -33 m and is recycled beyond the sensor range
        (LANE_LEFT, 0.5, [1.0, 1.0, 60 / 150, 2 / 4]),
        # lane 2's 192 m car comes into range (192 - 6 * 8 = 144 m)
        (LANE_LEFT, 0.0, [1.0, 144 / 150, 55 / 150, 1 / 4]),
        # lane 1's car reaches -39 m: recycled to sensor_range + CAR_LENGTH = 155 m (the lane has no other car)
        (LANE_LEFT, OFFROAD_REWARD, [1.0, 136 / 150, 50 / 150, 0.0]),
        (LANE_LEFT, OFFROAD_REWARD, [145 / 150, 128 / 150, 45 / 150, 0.0]),
    ]
    for step, (action, want_reward, want_obs) in enumerate(expected, start=2):
        obs, reward, _, _, info = env.step(action)
        assert reward == pytest.approx(want_reward), step
        assert not info["collision"]
        np.testing.assert_allclose(obs, want_obs, atol=OBS_TOLERANCE, err_msg=f"step {step}")


@pytest.mark.parametrize("cls", [NLaneCarEnv, NLaneCarHighwayEnv])
def test_changing_into_a_car_alongside_is_a_collision(cls):
    env = cls(n_lanes=1)
    env.reset(seed=0)
    obs = env.set_state(2, [[-0.5 * CAR_LENGTH]], lane_speeds=[15.0])
    np.testing.assert_allclose(obs, [0.0, 1.0])
    obs, reward, *_ = env.step(LANE_LEFT)
    assert reward == COLLISION_REWARD
    assert obs[-1] == 0.5
    np.testing.assert_allclose(obs, [1.0, 0.5])  # the hit car is recycled to 155 m, beyond the sensor range
    # one lane: its reward is RIGHT_LANE_REWARD; the recycled car closes 15 m per step
    obs, reward, *_ = env.step(IDLE)
    assert reward == 1.0
    np.testing.assert_allclose(obs, [140 / 150, 0.5])


@pytest.mark.parametrize("cls", [NLaneCarEnv, NLaneCarHighwayEnv])
def test_leaving_the_lane_avoids_the_car_ahead(cls):
    env = cls(n_lanes=2)
    env.reset(seed=0)
    env.set_state(1, [[8.0], []], lane_speeds=[20.0, 20.0])
    obs, reward, _, _, info = env.step(LANE_RIGHT)
    assert not info["collision"] and reward == 1.0
    np.testing.assert_allclose(obs, [0.0, 1.0, 2 / 3])  # car at 8 - 10 = -2 m: alongside, distance 0


@pytest.mark.parametrize("n_lanes", [3, 5])
def test_numpy_and_highway_versions_agree(n_lanes):
    """Same seed (hence the same initial traffic and recycling draws) and the scripted policy's actions (chosen
    from the numpy version's observation): observations agree to OBS_TOLERANCE = 1e-9 and rewards exactly,
    for a seeded scene of 300 steps and a hand-made one of 60."""
    fast, slow = NLaneCarEnv(n_lanes=n_lanes), NLaneCarHighwayEnv(n_lanes=n_lanes)
    obs_fast, _ = fast.reset(seed=n_lanes)
    obs_slow, _ = slow.reset(seed=n_lanes)
    np.testing.assert_allclose(obs_slow, obs_fast, atol=OBS_TOLERANCE)
    actions = np.random.default_rng(n_lanes).integers(0, 3, size=300)
    collisions = 0
    for t in range(300):
        action = scripted_action(obs_fast, n_lanes) if t % 3 else int(actions[t])
        obs_fast, r_fast, _, _, info_fast = fast.step(action)
        obs_slow, r_slow, _, _, info_slow = slow.step(action)
        np.testing.assert_allclose(obs_slow, obs_fast, atol=OBS_TOLERANCE, err_msg=f"step {t}")
        assert r_slow == r_fast, t
        assert info_slow == info_fast
        collisions += info_fast["collision"]
    assert collisions > 0  # the comparison covers collisions and recycling
    cars = [[17.3 + 11.1 * i, 163.7 - 7.9 * i] for i in range(n_lanes)]
    speeds = np.linspace(16.1, 24.3, n_lanes)
    np.testing.assert_allclose(slow.set_state(2, cars, speeds), fast.set_state(2, cars, speeds), atol=0)
    for action in [1, 2, 2, 0, 0, 0, 1, 2] * 7 + [2, 2, 2, 2]:
        obs_fast, r_fast, *_ = fast.step(action)
        obs_slow, r_slow, *_ = slow.step(action)
        np.testing.assert_allclose(obs_slow, obs_fast, atol=OBS_TOLERANCE)
        assert r_slow == r_fast


def test_highway_lane_changes_never_refused():
    """highway-env refuses a lane change to a lane more than two widths away from the car; sweeping across 19
    lanes and both shoulders one step per lane must never hit that."""
    env = NLaneCarHighwayEnv(n_lanes=19)
    env.reset(seed=0)
    env.set_state(10, [[] for _ in range(19)])
    lanes = []
    for action in [LANE_RIGHT] * 12 + [LANE_LEFT] * 22 + [LANE_RIGHT, LANE_LEFT] * 3:
        _, _, _, _, info = env.step(action)
        lanes.append(info["lane_position"])
    assert lanes == [*range(11, 21), 20, 20, *range(19, -1, -1), 0, 0, 1, 0, 1, 0, 1, 0]
    assert abs(env.vehicle.position[1] - 0.0) < 1.0  # physically on the left shoulder (y = 0 m)


def test_highway_renders_rgb_array_with_the_agent():
    env = gym.make("NLaneCarHighway-v0", n_lanes=5, render_mode="rgb_array")
    env.reset(seed=1)
    env.step(LANE_RIGHT)
    image = env.render()
    assert image.ndim == 3 and image.shape[1:] == (600, 3) and image.dtype == np.uint8
    assert np.any(np.all(image == VehicleGraphics.EGO_COLOR, axis=-1))
    assert np.any(np.all(image == VehicleGraphics.BLUE, axis=-1))
    env.close()


def test_random_and_scripted_returns():
    """Returns lie in the documented range [-10000, 1000]; the scripted driver is far better than random."""
    for n_lanes in (3, 19):
        env = gym.make("NLaneCar-v0", n_lanes=n_lanes)
        random = [run_episode(env, seed, "random") for seed in range(3)]
        scripted = [run_episode(env, seed, "scripted") for seed in range(3)]
        for total, _ in random + scripted:
            assert -10_000 <= total <= 1000
        assert max(total for total, _ in random) < -500
        assert min(total for total, _ in scripted) > 150
        assert max(c for _, c in scripted) < min(c for _, c in random)


def test_highway_scripted_episode_return():
    env = gym.make("NLaneCarHighway-v0", n_lanes=3)
    fast = gym.make("NLaneCar-v0", n_lanes=3)
    assert run_episode(env, 4, "scripted") == run_episode(fast, 4, "scripted")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n_lanes": 0},
        {"n_lanes": 2.5},
        {"traffic_speed_range": (15.0, 30.0)},
        {"traffic_density": -1.0},
        {"min_gap": 2.0},
        {"sensor_range": 0.0},
    ],
)
def test_invalid_arguments(kwargs):
    with pytest.raises(ValueError):
        NLaneCarEnv(**kwargs)


def test_invalid_action_and_scene():
    env = NLaneCarEnv(n_lanes=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(3)
    with pytest.raises(ValueError, match="lane_position"):
        env.set_state(4, [[], []])
    with pytest.raises(ValueError, match="one sequence"):
        env.set_state(1, [[]])
    with pytest.raises(ValueError, match="lane_speeds"):
        env.set_state(1, [[], []], lane_speeds=[10.0, 35.0])
