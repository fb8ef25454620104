"""The n-lane Car Driving domain (thesis section 7.4.6) as a fast vectorised numpy simulator."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_mawb.envs.rendering import BLUE, GREY, RED, WHITE, Canvas

#: Action indices shared by both versions of the domain.
LANE_LEFT, IDLE, LANE_RIGHT = 0, 1, 2

CAR_LENGTH = 5.0
"""Length of every car [m]; two cars in one lane overlap when their centres are less than this apart."""
RECYCLE_BEHIND = 30.0
"""A traffic car whose centre is this far [m] (or more) behind the agent's centre is recycled ahead."""
STEP_DURATION = 1.0
"""Simulated time of one environment step [s] (highway-env: ``policy_frequency = 1 / STEP_DURATION``)."""

COLLISION_REWARD = -10.0
"""Reward of a step in which the agent hits a car (replaces the lane reward)."""
OFFROAD_REWARD = -1.0
"""Reward of a step that ends on a shoulder."""
LEFT_LANE_REWARD = 0.0
"""Reward of a step that ends in the leftmost road lane."""
RIGHT_LANE_REWARD = 1.0
"""Reward of a step that ends in the rightmost road lane (lanes in between: linear interpolation)."""


def _check_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise a ValueError naming ``name``."""
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}; pass a positive value.")
    return value


class CarDomain:
    """The definitions shared by :class:`NLaneCarEnv` and ``NLaneCarHighwayEnv`` (thesis section 7.4.6).

    Holds the parameters and the pure parts of the dynamics that do not depend on how the cars are moved:
    sampling traffic, detecting collisions, recycling cars, the observation and the "nice" reward of Abbeel &
    Ng (2004). Traffic is stored as ``rel``, an array of shape ``(n_lanes, cars_per_lane)`` of longitudinal
    positions of car centres relative to the agent's centre [m] (``+inf`` marks an empty slot), and
    ``lane_speeds`` of shape ``(n_lanes,)`` [m/s]. The agent's lane position ``p`` is an int: 0 = left
    shoulder, 1..n = road lanes from left to right, n + 1 = right shoulder.

    :param n_lanes: number of road lanes n (>= 1), not counting the two shoulders.
    :param agent_speed: the agent's constant speed [m/s].
    :param traffic_speed_range: (low, high) of the uniform distribution of each lane's traffic speed [m/s];
        high must be below ``agent_speed``.
    :param traffic_density: mean number of cars per kilometre of one lane [1/km].
    :param min_gap: minimum centre-to-centre distance between consecutive cars of a lane [m] (>= CAR_LENGTH).
    :param sensor_range: distances beyond this are clipped to it [m].
    """

    def __init__(
        self,
        n_lanes: int = 3,
        agent_speed: float = 30.0,
        traffic_speed_range: tuple[float, float] = (15.0, 25.0),
        traffic_density: float = 10.0,
        min_gap: float = 20.0,
        sensor_range: float = 150.0,
    ) -> None:
        if isinstance(n_lanes, bool) or not isinstance(n_lanes, (int, np.integer)) or n_lanes < 1:
            raise ValueError(f"n_lanes must be an int >= 1, got {n_lanes!r}; pass e.g. n_lanes=3 or 19.")
        self.n_lanes = int(n_lanes)
        self.agent_speed = _check_positive("agent_speed", agent_speed)
        low, high = (float(v) for v in traffic_speed_range)
        if not (0.0 <= low <= high < self.agent_speed):
            raise ValueError(
                f"traffic_speed_range must satisfy 0 <= low <= high < agent_speed={self.agent_speed}, got "
                f"{traffic_speed_range!r}; the agent must be faster than every car so that cars fall behind."
            )
        self.traffic_speed_range = (low, high)
        self.traffic_density = _check_positive("traffic_density", traffic_density)
        self.min_gap = float(min_gap)
        self.mean_gap = 1000.0 / self.traffic_density
        if not (CAR_LENGTH <= self.min_gap < self.mean_gap):
            raise ValueError(
                f"min_gap must be in [CAR_LENGTH={CAR_LENGTH}, 1000 / traffic_density={self.mean_gap}), got "
                f"{min_gap!r}; lower min_gap or traffic_density."
            )
        self.sensor_range = _check_positive("sensor_range", sensor_range)
        self.spawn_distance = self.sensor_range + CAR_LENGTH
        # Enough cars per lane that the lane's K gaps span the window [-RECYCLE_BEHIND, sensor range] on
        # average twice over, so a recycled car usually lands beyond the sensor range by the density rule
        # alone.
        self.cars_per_lane = math.ceil(2.0 * (RECYCLE_BEHIND + self.spawn_distance) / self.mean_gap) + 1

    @property
    def obs_dim(self) -> int:
        """Dimension n + 1 of the observation."""
        return self.n_lanes + 1

    def observation_space(self) -> spaces.Box:
        """The bounded Box [0, 1]^(n+1), float64."""
        return spaces.Box(0.0, 1.0, shape=(self.obs_dim,), dtype=np.float64)

    def _gaps(self, rng: np.random.Generator, size: int | tuple[int, ...]) -> np.ndarray:
        """Centre-to-centre gaps between consecutive cars: ``min_gap + Exponential(mean_gap - min_gap)``."""
        return self.min_gap + rng.exponential(self.mean_gap - self.min_gap, size=size)

    def sample_initial(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
        """Draw lane speeds, traffic and the agent's start lane, in that order (both versions use this).

        Car k of a lane sits at ``-RECYCLE_BEHIND + sum of k + 1 gaps``; the agent starts in a uniformly drawn
        road lane.

        :return: ``rel`` (n_lanes, cars_per_lane), ``lane_speeds`` (n_lanes,), lane position ``p`` in 1..n.
        """
        lane_speeds = rng.uniform(*self.traffic_speed_range, size=self.n_lanes)
        rel = -RECYCLE_BEHIND + np.cumsum(self._gaps(rng, (self.n_lanes, self.cars_per_lane)), axis=1)
        lane_position = int(rng.integers(1, self.n_lanes + 1))
        return rel, lane_speeds, lane_position

    def clip_lane(self, lane_position: int, action: int) -> int:
        """The lane position after ``action`` (0 left, 1 stay, 2 right); shoulders reachable."""
        return int(min(max(lane_position + int(action) - 1, 0), self.n_lanes + 1))

    def advance(
        self, rel_old: np.ndarray, rel_new: np.ndarray, lane_position: int, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Detect a collision during a step and recycle cars; returns new ``rel``, the moved mask, and the hit
        flag.

        A car in the agent's (new) road lane is hit when the two overlapped at some moment of the step, i.e.
        when ``rel_old > -CAR_LENGTH`` and ``rel_new < CAR_LENGTH`` (the relative position only decreases, so
        this is the swept test). A hit car is removed and recycled, as is every car with ``rel_new <=
        -RECYCLE_BEHIND``. Recycling puts a car ``gap`` ahead of the frontmost other car of its lane, but
        never nearer than ``spawn_distance`` (beyond the sensor range); a lane's cars are recycled in slot
        order, lanes in parallel, and the gaps are drawn in lane order.

        :param rel_old: positions relative to the agent before the step, shape (n_lanes, cars_per_lane) [m].
        :param rel_new: positions relative to the agent after the motion of the step, same shape [m].
        :param lane_position: the agent's lane position during the step (0 .. n + 1).
        :param rng: the environment's generator (``self.np_random``).
        """
        rel = np.array(rel_new, dtype=np.float64)
        hit = np.zeros(rel.shape, dtype=bool)
        if 1 <= lane_position <= self.n_lanes:
            row = lane_position - 1
            hit[row] = (rel_old[row] > -CAR_LENGTH) & (rel[row] < CAR_LENGTH)
        moved = hit | (rel <= -RECYCLE_BEHIND)
        pending = moved.copy()
        while True:
            lanes = np.flatnonzero(pending.any(axis=1))
            if lanes.size == 0:
                break
            slots = pending[lanes].argmax(axis=1)
            pending[lanes, slots] = False
            others = np.where(pending[lanes] | ~np.isfinite(rel[lanes]), -np.inf, rel[lanes])
            others[np.arange(lanes.size), slots] = -np.inf
            front = others.max(axis=1)
            rel[lanes, slots] = np.maximum(front + self._gaps(rng, lanes.size), self.spawn_distance)
        return rel, moved, bool(hit.any())

    def observe(self, rel: np.ndarray, lane_position: int) -> np.ndarray:
        """The observation: per road lane the scaled distance to the nearest car ahead, then the lane
        coordinate.

        Component i < n is ``clip(d_i, 0, sensor_range) / sensor_range`` where ``d_i`` is the smallest
        relative position among the cars of lane i + 1 that the agent has not completely passed (``rel >
        -CAR_LENGTH``; a car alongside counts as distance 0), or 1 when the lane has none. Component n is ``p
        / (n + 1)``: 0 on the left shoulder, ``i / (n + 1)`` in road lane i, 1 on the right shoulder.
        """
        ahead = np.where(rel > -CAR_LENGTH, rel, np.inf).min(axis=1)
        obs = np.empty(self.obs_dim, dtype=np.float64)
        obs[:-1] = np.clip(ahead, 0.0, self.sensor_range) / self.sensor_range
        obs[-1] = lane_position / (self.n_lanes + 1)
        return obs

    def lane_reward(self, lane_position: int) -> float:
        """The "nice" reward of a lane position without collision: shoulders OFFROAD_REWARD, lanes linear.

        Road lane i (1..n) gives ``LEFT_LANE_REWARD + (i - 1) / (n - 1) * (RIGHT_LANE_REWARD -
        LEFT_LANE_REWARD)`` (RIGHT_LANE_REWARD when n = 1).
        """
        if lane_position == 0 or lane_position == self.n_lanes + 1:
            return OFFROAD_REWARD
        if self.n_lanes == 1:
            return RIGHT_LANE_REWARD
        fraction = (lane_position - 1) / (self.n_lanes - 1)
        return LEFT_LANE_REWARD + fraction * (RIGHT_LANE_REWARD - LEFT_LANE_REWARD)

    def reward(self, lane_position: int, collided: bool) -> float:
        """COLLISION_REWARD if the step hit a car, else :meth:`lane_reward` of the new lane position."""
        return COLLISION_REWARD if collided else self.lane_reward(lane_position)

    def check_scene(
        self, lane_position: int, cars: Sequence[Sequence[float]], lane_speeds: Sequence[float] | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Validate a hand-made scene and return it as (``rel``, ``lane_speeds``) arrays (see set_state)."""
        if not (isinstance(lane_position, (int, np.integer)) and 0 <= lane_position <= self.n_lanes + 1):
            raise ValueError(
                f"lane_position must be an int in 0..{self.n_lanes + 1} (0 and n + 1 are the shoulders), "
                f"got {lane_position!r}."
            )
        if len(cars) != self.n_lanes:
            raise ValueError(
                f"cars must hold one sequence of relative positions per road lane ({self.n_lanes}), got "
                f"{len(cars)}; use [] for an empty lane."
            )
        width = max([self.cars_per_lane, *(len(lane) for lane in cars)])
        rel = np.full((self.n_lanes, width), np.inf)
        for i, lane in enumerate(cars):
            rel[i, : len(lane)] = np.asarray(lane, dtype=np.float64)
        if not np.all(np.isfinite(rel[rel != np.inf])):
            raise ValueError("cars must hold finite relative positions [m]; got a NaN or -inf.")
        if lane_speeds is None:
            speeds = np.full(self.n_lanes, self.traffic_speed_range[0])
        else:
            speeds = np.asarray(lane_speeds, dtype=np.float64)
            if speeds.shape != (self.n_lanes,) or not np.all((speeds >= 0) & (speeds < self.agent_speed)):
                raise ValueError(
                    f"lane_speeds must be {self.n_lanes} speeds in [0, agent_speed={self.agent_speed}) "
                    f"[m/s], got {lane_speeds!r}."
                )
        return rel, speeds


def scripted_action(obs: np.ndarray, n_lanes: int) -> int:
    """A scripted driver (a reference for the learners, docs/RESULTS.md): back onto the road from a shoulder; else go
    to the neighbouring lane (or stay) with the farthest car ahead, preferring the right-most one on ties.

    :param obs: an observation of :class:`NLaneCarEnv` (or its highway-env version).
    :param n_lanes: its number of road lanes.
    """
    lane = int(round(obs[-1] * (n_lanes + 1)))
    if lane == 0:
        return LANE_RIGHT
    if lane == n_lanes + 1:
        return LANE_LEFT
    best, action = -1.0, IDLE
    for candidate_action, candidate in ((IDLE, lane), (LANE_LEFT, lane - 1), (LANE_RIGHT, lane + 1)):
        if 1 <= candidate <= n_lanes:
            score = obs[candidate - 1] + 1e-9 * candidate
            if score > best:
                best, action = score, candidate_action
    return action


class NLaneCarEnv(gym.Env):
    """The n-lane Car Driving Simulation (thesis section 7.4.6), a vectorised numpy simulator.

    ## Description
    Abbeel & Ng's (2004) car driving simulation, extended from 3 to n lanes. The agent drives at a constant
    speed on a straight road of n lanes with an off-road shoulder on each side; every other car keeps its lane
    at a constant speed below the agent's, so the agent overtakes them and must change lanes to avoid them.
    Cars that fall behind are recycled ahead of the agent. ``NLaneCarHighwayEnv`` is the same domain on
    highway-env; this version is pure numpy and runs thousands of steps per second at 99 lanes.

    ## Observation Space
    ``Box(0, 1, (n_lanes + 1,), float64)``:

    | Num   | Observation                                              | Min | Max | Unit                    |
    |-------|----------------------------------------------------------|-----|-----|-------------------------|
    | 0..n-1| distance to the nearest car ahead in road lane i + 1     | 0   | 1   | sensor_range (150 m)    |
    | n     | lane coordinate p / (n + 1)                              | 0   | 1   | n + 1 lane widths       |

    Lanes are ordered from left to right. A distance is the centre-to-centre distance to the nearest car that
    the agent has not completely passed (a car alongside counts as 0), clipped to ``sensor_range`` and divided
    by it; 1 means no car within range. The lane coordinate p is 0 on the left shoulder, 1..n in the road
    lanes and n + 1 on the right shoulder.

    ## Action Space
    ``Discrete(3)``: 0 = move one lane left, 1 = stay, 2 = move one lane right. The shoulders are reachable;
    moving beyond a shoulder leaves the agent on it.

    ## Transition Dynamics
    One step lasts ``STEP_DURATION`` = 1 s. The lane change happens at the start of the step; then each car of
    road lane i moves back relative to the agent by ``(agent_speed - lane_speeds[i]) * STEP_DURATION``. A car
    in the agent's lane is hit when the two overlapped during the step (relative position before the step >
    ``-CAR_LENGTH`` and after it < ``CAR_LENGTH``, ``CAR_LENGTH`` = 5 m). A hit car is removed and recycled
    (the agent keeps its lane and speed); so is every car ``RECYCLE_BEHIND`` = 30 m or more behind the agent.
    A recycled car reappears a random gap (``min_gap + Exponential(1000 / traffic_density - min_gap)``) ahead
    of the frontmost car of its lane, but no nearer than ``sensor_range + CAR_LENGTH``, and keeps its lane's
    speed.

    ## Reward
    "Nice" driving (Abbeel & Ng 2004): ``COLLISION_REWARD`` = -10 for a step that hits a car; otherwise
    ``OFFROAD_REWARD`` = -1 on a shoulder, and in road lane i ``(i - 1) / (n - 1)``, from 0 in the leftmost
    lane to 1 in the rightmost (1 when n = 1). A 1000-step episode's return lies in [-10000, 1000].

    ## Starting State
    Each lane's speed is uniform in ``traffic_speed_range``; car k of a lane is at ``-RECYCLE_BEHIND`` plus
    k + 1 gaps; the agent is in a uniformly chosen road lane (a car may start alongside it, as if just
    overtaken or about to be hit).

    ## Episode End
    Never terminates (collisions do not end the episode); truncated after 1000 steps by the registration's
    ``max_episode_steps``.

    ## Arguments
    ``gym.make("NLaneCar-v0", n_lanes=3, agent_speed=30.0, traffic_speed_range=(15.0, 25.0),
    traffic_density=10.0, min_gap=20.0, sensor_range=150.0)``; ``n_lanes`` >= 1 (99 is fine). Densities are
    cars per km per lane, speeds m/s, distances m. ``set_state(lane_position, cars, lane_speeds)`` places cars
    by hand.

    ## Version History
    * v0: initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        n_lanes: int = 3,
        agent_speed: float = 30.0,
        traffic_speed_range: tuple[float, float] = (15.0, 25.0),
        traffic_density: float = 10.0,
        min_gap: float = 20.0,
        sensor_range: float = 150.0,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(
                f"NLaneCarEnv got render_mode={render_mode!r}; allowed: None or 'rgb_array' (a schematic top "
                "view; NLaneCarHighway-v0 renders with highway-env)."
            )
        self.render_mode = render_mode
        self.domain = CarDomain(n_lanes, agent_speed, traffic_speed_range, traffic_density, min_gap, sensor_range)
        self.n_lanes = self.domain.n_lanes
        self.observation_space = self.domain.observation_space()
        self.action_space = spaces.Discrete(3)
        self._rel = np.full((self.n_lanes, self.domain.cars_per_lane), np.inf)
        self._lane_speeds = np.full(self.n_lanes, self.domain.traffic_speed_range[0])
        self._lane_position = 1

    def set_state(
        self, lane_position: int, cars: Sequence[Sequence[float]], lane_speeds: Sequence[float] | None = None
    ) -> np.ndarray:
        """Place the agent and the traffic by hand; returns the observation of the new state.

        :param lane_position: 0 (left shoulder), 1..n (road lanes, left to right) or n + 1 (right shoulder).
        :param cars: per road lane, the car centres' positions relative to the agent's centre [m] (``[]`` for
            an empty lane); lanes with fewer cars than ``domain.cars_per_lane`` keep the rest of their slots
            empty.
        :param lane_speeds: per road lane, the traffic speed [m/s]; default: the low end of
            traffic_speed_range.
        """
        self._rel, self._lane_speeds = self.domain.check_scene(lane_position, cars, lane_speeds)
        self._lane_position = int(lane_position)
        return self.domain.observe(self._rel, self._lane_position)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Draw lane speeds, traffic and the start lane from ``self.np_random`` (see Starting State)."""
        super().reset(seed=seed)
        self._rel, self._lane_speeds, self._lane_position = self.domain.sample_initial(self.np_random)
        obs = self.domain.observe(self._rel, self._lane_position)
        return obs, {"collision": False, "lane_position": self._lane_position}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Change lane, move traffic one STEP_DURATION, detect a collision, recycle (Transition Dynamics)."""
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (left), 1 (stay) or 2 (right), got {action!r}.")
        self._lane_position = self.domain.clip_lane(self._lane_position, action)
        closing = (self.domain.agent_speed - self._lane_speeds) * STEP_DURATION
        rel_new = self._rel - closing[:, None]
        self._rel, _, collided = self.domain.advance(self._rel, rel_new, self._lane_position, self.np_random)
        obs = self.domain.observe(self._rel, self._lane_position)
        reward = self.domain.reward(self._lane_position, collided)
        return obs, reward, False, False, {"collision": collided, "lane_position": self._lane_position}

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: a schematic top view, lanes left to right (shoulders grey), the road
        from 30 m behind the agent to the sensor range ahead, traffic blue, the agent red."""
        if self.render_mode != "rgb_array":
            return None
        n = self.n_lanes
        ahead = self.domain.sensor_range
        canvas = Canvas((300, 12 * (n + 2)), (0.0, n + 2.0, -RECYCLE_BEHIND, ahead), background=GREY)
        canvas.rect(1.0, -RECYCLE_BEHIND, n + 1.0, ahead, WHITE)
        for lane in range(n):
            for rel in self._rel[lane]:
                if np.isfinite(rel) and -RECYCLE_BEHIND <= rel <= ahead:
                    canvas.rect(lane + 1.2, rel - CAR_LENGTH / 2, lane + 1.8, rel + CAR_LENGTH / 2, BLUE)
        p = self._lane_position
        canvas.rect(p + 0.2, -CAR_LENGTH / 2, p + 0.8, CAR_LENGTH / 2, RED)
        return canvas.image
