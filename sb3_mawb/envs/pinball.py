"""Pinball (Konidaris & Barto 2009): a ball with elastic dynamics steered through polygon obstacles (thesis 3.5.5)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from importlib import resources
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

#: Names of the maps shipped in ``sb3_mawb/envs/maps/pinball_<name>.json``.
MAP_NAMES = ("simple", "medium", "hard")


@dataclass(frozen=True)
class PinballMap:
    """A pinball map: the ball, its start positions, the target and the obstacle polygons on the unit square.

    :param name: the map's name (or the path it was read from).
    :param ball_radius: radius of the ball.
    :param start_positions: candidate start positions, shape ``(n_starts, 2)``.
    :param target_position: centre of the target disc, shape ``(2,)``.
    :param target_radius: radius of the target disc.
    :param obstacles: obstacle polygons, each of shape ``(n_vertices, 2)`` (vertices in order).
    :param reference_path: waypoints (shape ``(n_waypoints, 2)``, ending at the target) along which a
        simple controller reaches the target; documents that the map is solvable.
    """

    name: str
    ball_radius: float
    start_positions: np.ndarray
    target_position: np.ndarray
    target_radius: float
    obstacles: tuple[np.ndarray, ...]
    reference_path: np.ndarray


def _map_error(source: str, problem: str) -> ValueError:
    """A ValueError naming the map file, the problem and the expected format."""
    return ValueError(
        f"pinball map {source!r}: {problem}. Expected a JSON object with 'ball_radius' (float > 0), "
        "'start_positions' (list of [x, y]), 'target_position' ([x, y]), 'target_radius' (float > 0), "
        "'obstacles' (list of polygons, each a list of >= 3 [x, y] vertices in [0, 1]^2) and optionally "
        "'reference_path' (list of [x, y])."
    )


def _points(source: str, key: str, value: Any, min_count: int) -> np.ndarray:
    """Parse a list of ``[x, y]`` points in the unit square into an ``(n, 2)`` float64 array."""
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] < min_count:
        raise _map_error(source, f"{key!r} must be a list of at least {min_count} [x, y] points, got {value!r}")
    if np.any(array < 0.0) or np.any(array > 1.0):
        raise _map_error(source, f"{key!r} has points outside the unit square: {value!r}")
    return array


def load_map(map_name: str) -> PinballMap:
    """Load a shipped map by name (``"simple"``, ``"medium"``, ``"hard"``) or a JSON map file by path."""
    if map_name in MAP_NAMES:
        text = resources.files("sb3_mawb.envs").joinpath("maps", f"pinball_{map_name}.json").read_text()
    elif map_name.endswith(".json") and os.path.isfile(map_name):
        with open(map_name, encoding="utf-8") as handle:
            text = handle.read()
    else:
        raise ValueError(
            f"unknown pinball map {map_name!r}; allowed: {', '.join(MAP_NAMES)} or the path of an existing "
            "JSON map file (see sb3_mawb/envs/maps/pinball_simple.json for the format)."
        )
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise _map_error(map_name, f"not valid JSON ({error})") from error
    if not isinstance(data, dict):
        raise _map_error(map_name, f"top level is a {type(data).__name__}, not an object")
    missing = {"ball_radius", "start_positions", "target_position", "target_radius", "obstacles"} - set(data)
    if missing:
        raise _map_error(map_name, f"missing keys {sorted(missing)}")
    ball_radius, target_radius = float(data["ball_radius"]), float(data["target_radius"])
    if not (0 < ball_radius < 0.5 and 0 < target_radius < 0.5):
        raise _map_error(map_name, f"radii must be in (0, 0.5), got ball {ball_radius}, target {target_radius}")
    target = _points(map_name, "target_position", [data["target_position"]], 1)[0]
    obstacles = tuple(_points(map_name, "obstacles[i]", polygon, 3) for polygon in data["obstacles"])
    path = data.get("reference_path", [])
    return PinballMap(
        name=map_name,
        ball_radius=ball_radius,
        start_positions=_points(map_name, "start_positions", data["start_positions"], 1),
        target_position=target,
        target_radius=target_radius,
        obstacles=obstacles,
        reference_path=_points(map_name, "reference_path", path, 0) if path else np.zeros((0, 2)),
    )


class PinballEnv(gym.Env):
    """
    ## Description

    The Pinball domain of Konidaris & Barto (2009), "Skill discovery in continuous reinforcement learning
    domains using skill chaining" (NIPS), used in section 3.5.5 of the thesis. The agent steers a ball
    through a field of polygonal obstacles on the unit square to a target disc by small thrusts; the ball
    bounces elastically off the obstacles and the square's border, so the value function is discontinuous
    along obstacle edges. Maps are JSON data files (``sb3_mawb/envs/maps/pinball_{simple,medium,hard}.json``):

    - ``simple`` (``Pinball-v0``): one field of five scattered obstacles between the start (top left) and the
      target (bottom right), open corridors along the top and the right border.
    - ``medium`` (``PinballMedium-v0``): two long walls force an S-shaped route, with obstacles inside the
      corridors.
    - ``hard`` (``PinballHard-v0``): three slanted walls form a serpentine, cluttered by small obstacles that
      narrow the corridors; two start positions.

    ## Observation Space

    The observation is a float32 `ndarray` of shape `(4,)`:

    | Num | Observation             | Min  | Max | Unit                           |
    |-----|-------------------------|------|-----|--------------------------------|
    | 0   | ball position `x`       | 0    | 1   | map widths                     |
    | 1   | ball position `y`       | 0    | 1   | map heights (y points up)      |
    | 2   | ball velocity `xdot`    | -2   | 2   | ball radii per step            |
    | 3   | ball velocity `ydot`    | -2   | 2   | ball radii per step            |

    ## Action Space

    `Discrete(5)`: 0 thrust +x, 1 thrust -x, 2 thrust +y, 3 thrust -y, 4 no thrust.

    ## Transition Dynamics

    Following the original domain's implementation, one step is:

    1. Thrust: the chosen action adds ``THRUST = 0.2`` (1/5 of a unit) to one velocity component, and both
       components are clipped to ``[-MAX_SPEED, MAX_SPEED] = [-2, 2]``.
    2. ``SUBSTEPS = 20`` sub-steps, each moving the ball by ``(xdot, ydot) * ball_radius / SUBSTEPS`` (so a
       velocity of 1 covers one ball radius per step), then resolving collisions: the ball *hits* an edge
       (of an obstacle polygon or of the square's border) when the edge is closer than ``ball_radius`` to
       the ball's centre and the ball moves towards it. One edge hit: the velocity is reflected off that
       edge (``v <- v - 2 (v . n) n`` with ``n`` the edge's unit normal), which keeps the speed. Two or more
       edges hit at once (a corner, i.e. a polygon vertex, or two obstacles): the velocity is reversed.
       If the ball's centre comes within ``target_radius`` of the target, the episode ends at once.
    3. Drag: both velocity components are multiplied by ``DRAG = 0.995``, then clipped to ``[-2, 2]`` again
       (a reflection can turn, say, ``(2, 2)`` into ``(2.83, 0)``) and the position clipped to ``[0, 1]^2``.

    The "moves towards it" condition (not in the original) keeps a ball that is still inside an edge's
    radius after bouncing from being reflected back into the edge.

    ## Reward

    -1 for a step without thrust, -5 for a step with thrust, and ``GOAL_REWARD = +10000`` (instead of the
    step's cost) for the step that reaches the target.

    ## Starting State

    One of the map's start positions, chosen uniformly with ``self.np_random``, at rest.

    ## Episode End

    1. Termination: the ball's centre is within ``target_radius`` of the target.
    2. Truncation: 5000 steps (set by the registration, not by ``step``).

    Returns lie in ``[-25000, 10000 - 1]``: at most -1 a step, at least -5, plus 10000 on reaching the
    target. The waypoint controller of the tests (following each map's ``reference_path``) reaches the target
    in about 120 (simple), 240 (medium) and 270 (hard) steps, returns about 9800, 9470 and 9250; a uniformly
    random policy rarely does within 5000 steps.

    ## Arguments

    ``map_name``: ``"simple"`` (default), ``"medium"``, ``"hard"`` or the path of a JSON map file with keys
    ``ball_radius``, ``start_positions``, ``target_position``, ``target_radius``, ``obstacles`` (list of
    polygons, each a list of ``[x, y]`` vertices in the unit square) and optionally ``reference_path``.
    ``render_mode``: ``None`` or ``"rgb_array"`` (a ``SCREEN_DIM x SCREEN_DIM x 3`` uint8 image of map,
    target and ball, drawn with numpy only).

    ```python
    >>> import gymnasium as gym
    >>> import sb3_mawb
    >>> env = gym.make("PinballMedium-v0", render_mode="rgb_array")
    >>> obs, info = env.reset(seed=0)
    >>> env.render().shape
    (400, 400, 3)

    ```

    ## Version History

    * v0: Initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    DRAG = 0.995
    THRUST = 0.2
    MAX_SPEED = 2.0
    SUBSTEPS = 20
    STEP_PENALTY = -1.0
    THRUST_PENALTY = -5.0
    GOAL_REWARD = 10000.0
    #: Unit thrust (x, y) of each action: +x, -x, +y, -y, none.
    ACTION_THRUSTS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (0.0, 0.0))
    NO_THRUST_ACTION = 4
    SCREEN_DIM = 400
    #: RGB colours of the rendering.
    COLOURS = {
        "background": (245, 245, 240),
        "obstacle": (60, 70, 110),
        "target": (210, 40, 40),
        "ball": (30, 120, 220),
    }

    def __init__(self, map_name: str = "simple", render_mode: str | None = None) -> None:
        """Load the map ``map_name`` (see Arguments) and precompute its edge arrays."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"PinballEnv got render_mode={render_mode!r}; allowed: None or 'rgb_array'.")
        self.render_mode = render_mode
        self.map = load_map(map_name)
        self.ball_radius = self.map.ball_radius
        border = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
        starts, ends = [], []
        for polygon in (*self.map.obstacles, border):
            starts.append(polygon)
            ends.append(np.roll(polygon, -1, axis=0))
        #: Edge ``i`` runs from ``edge_start[i]`` to ``edge_start[i] + edge_vector[i]``; shape ``(n_edges, 2)``.
        self.edge_start = np.concatenate(starts)
        self.edge_vector = np.concatenate(ends) - self.edge_start
        self.edge_length2 = np.einsum("ij,ij->i", self.edge_vector, self.edge_vector)
        if np.any(self.edge_length2 <= 0):
            raise ValueError(f"pinball map {map_name!r} has a polygon with two equal consecutive vertices.")
        normals = np.stack([-self.edge_vector[:, 1], self.edge_vector[:, 0]], axis=1)
        self.edge_normal = normals / np.sqrt(self.edge_length2)[:, None]
        # Per-edge scalars as Python tuples: the sub-step loop touches only a few edges, faster without numpy.
        self._edge_rows = [
            tuple(float(v) for v in row)
            for row in np.column_stack([self.edge_start, self.edge_vector, self.edge_length2, self.edge_normal])
        ]
        high = np.array([1.0, 1.0, self.MAX_SPEED, self.MAX_SPEED], dtype=np.float32)
        self.observation_space = spaces.Box(
            np.array([0.0, 0.0, -self.MAX_SPEED, -self.MAX_SPEED], dtype=np.float32), high, dtype=np.float32
        )
        self.action_space = spaces.Discrete(5)
        self.state: np.ndarray | None = None
        self._background: np.ndarray | None = None

    def edge_distances(self, position: np.ndarray) -> np.ndarray:
        """Distance from ``position`` (shape ``(2,)``) to every edge (obstacles then border), ``(n_edges,)``."""
        offset = position - self.edge_start
        t = np.clip(np.einsum("ij,ij->i", offset, self.edge_vector) / self.edge_length2, 0.0, 1.0)
        gap = offset - t[:, None] * self.edge_vector
        return np.sqrt(np.einsum("ij,ij->i", gap, gap))

    def _collide(self, x: float, y: float, vx: float, vy: float, edges: list[int]) -> tuple[float, float]:
        """Velocity after resolving the ball's contacts with the candidate ``edges`` (see Transition Dynamics)."""
        hit_normal = None
        hits = 0
        radius2 = self.ball_radius * self.ball_radius
        for index in edges:
            ax, ay, dx, dy, length2, nx, ny = self._edge_rows[index]
            t = ((x - ax) * dx + (y - ay) * dy) / length2
            t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
            gx, gy = x - ax - t * dx, y - ay - t * dy
            if gx * gx + gy * gy < radius2 and gx * vx + gy * vy < 0.0:
                hits += 1
                hit_normal = (nx, ny)
        if hits == 1:
            nx, ny = hit_normal
            dot = vx * nx + vy * ny
            return vx - 2.0 * dot * nx, vy - 2.0 * dot * ny
        if hits > 1:
            return -vx, -vy
        return vx, vy

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Thrust, move the ball in ``SUBSTEPS`` sub-steps with collisions, apply drag; see Transition Dynamics."""
        if self.state is None:
            raise RuntimeError("PinballEnv.step was called before reset; call env.reset() first.")
        if not self.action_space.contains(action):
            raise ValueError(f"PinballEnv got action {action!r}; allowed: integers 0..4.")
        x, y, vx, vy = (float(v) for v in self.state)
        thrust_x, thrust_y = self.ACTION_THRUSTS[int(action)]
        vx = min(max(vx + self.THRUST * thrust_x, -self.MAX_SPEED), self.MAX_SPEED)
        vy = min(max(vy + self.THRUST * thrust_y, -self.MAX_SPEED), self.MAX_SPEED)
        radius = self.ball_radius
        # Only edges within reach during this step can be hit (reflections keep the speed).
        reach = radius + math.hypot(vx, vy) * radius * 1.01 + 1e-9
        edges = np.flatnonzero(self.edge_distances(np.array([x, y])) < reach).tolist()
        tx, ty = (float(v) for v in self.map.target_position)
        target_radius2 = self.map.target_radius**2
        scale = radius / self.SUBSTEPS
        terminated = False
        for _ in range(self.SUBSTEPS):
            x += vx * scale
            y += vy * scale
            if edges:
                vx, vy = self._collide(x, y, vx, vy, edges)
            if (x - tx) ** 2 + (y - ty) ** 2 < target_radius2:
                terminated = True
                break
        vx = min(max(vx * self.DRAG, -self.MAX_SPEED), self.MAX_SPEED)
        vy = min(max(vy * self.DRAG, -self.MAX_SPEED), self.MAX_SPEED)
        x, y = min(max(x, 0.0), 1.0), min(max(y, 0.0), 1.0)
        self.state = np.array([x, y, vx, vy], dtype=np.float64)
        if terminated:
            reward = self.GOAL_REWARD
        else:
            reward = self.STEP_PENALTY if int(action) == self.NO_THRUST_ACTION else self.THRUST_PENALTY
        return self.state.astype(np.float32), reward, terminated, False, {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Put the ball at rest at one of the map's start positions, chosen with ``self.np_random``."""
        super().reset(seed=seed)
        start = self.map.start_positions[self.np_random.integers(len(self.map.start_positions))]
        self.state = np.array([start[0], start[1], 0.0, 0.0], dtype=np.float64)
        return self.state.astype(np.float32), {}

    def _pixel_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Map coordinates ``(x, y)`` of the pixel centres, each ``(SCREEN_DIM, SCREEN_DIM)``; row 0 is y = 1."""
        coords = (np.arange(self.SCREEN_DIM) + 0.5) / self.SCREEN_DIM
        return np.meshgrid(coords, coords[::-1])

    def _draw_disc(self, image: np.ndarray, centre: np.ndarray, radius: float, colour: tuple) -> None:
        """Paint the pixels whose centres lie within ``radius`` of ``centre`` (map coordinates)."""
        size = self.SCREEN_DIM
        # Pixel (row i, column j) has its centre at x = (j + 0.5) / size, y = 1 - (i + 0.5) / size.
        col0 = max(math.floor((centre[0] - radius) * size - 0.5), 0)
        col1 = min(math.floor((centre[0] + radius) * size) + 1, size)
        row0 = max(math.floor((1 - centre[1] - radius) * size - 0.5), 0)
        row1 = min(math.floor((1 - centre[1] + radius) * size) + 1, size)
        x = (np.arange(col0, col1) + 0.5) / size
        y = 1 - (np.arange(row0, row1) + 0.5) / size
        inside = (x[None, :] - centre[0]) ** 2 + (y[:, None] - centre[1]) ** 2 <= radius**2
        image[row0:row1, col0:col1][inside] = colour

    def _draw_background(self) -> np.ndarray:
        """The map without the ball: obstacles filled by the even-odd rule, a one-pixel border, the target."""
        px, py = self._pixel_centres()
        image = np.empty((self.SCREEN_DIM, self.SCREEN_DIM, 3), dtype=np.uint8)
        image[:] = self.COLOURS["background"]
        for polygon in self.map.obstacles:
            inside = np.zeros(px.shape, dtype=bool)
            for (ax, ay), (bx, by) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
                if ay == by:
                    continue
                crosses = (ay > py) != (by > py)
                inside ^= crosses & (px < ax + (py - ay) * (bx - ax) / (by - ay))
            image[inside] = self.COLOURS["obstacle"]
        image[[0, -1], :] = self.COLOURS["obstacle"]
        image[:, [0, -1]] = self.COLOURS["obstacle"]
        self._draw_disc(image, self.map.target_position, self.map.target_radius, self.COLOURS["target"])
        return image

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(SCREEN_DIM, SCREEN_DIM, 3)`` uint8 image of obstacles, target and ball."""
        if self.render_mode is None:
            gym.logger.warn("PinballEnv.render was called without a render_mode; pass render_mode='rgb_array'.")
            return None
        if self.state is None:
            raise RuntimeError("PinballEnv.render was called before reset; call env.reset() first.")
        if self._background is None:
            self._background = self._draw_background()
        image = self._background.copy()
        self._draw_disc(image, self.state[:2], self.ball_radius, self.COLOURS["ball"])
        return image
