"""3D Mountain Car (Taylor, Kuhlmann & Stone 2008): Mountain Car in a two-dimensional valley (thesis 3.5.6)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_mawb.envs.rendering import GREEN, RED, Canvas


class MountainCar3DEnv(gym.Env):
    """
    ## Description

    The three-dimensional Mountain Car of Taylor, Kuhlmann & Stone (2008), "Autonomous transfer for
    reinforcement learning" (AAMAS), used in section 3.5.6 of the thesis. A car sits at the bottom of a valley
    whose height is ``sin(3x) + sin(3y)`` over the square ``[-1.2, 0.6]^2``; its engine is too weak to climb
    out directly, so it must rock back and forth along both axes to reach the corner ``x >= 0.5, y >= 0.5``.
    Each axis follows exactly the one-dimensional Mountain Car update of Sutton & Barto (1998) (gymnasium's
    ``MountainCar-v0``); the axes are coupled only through the shared action.

    ## Observation Space

    The observation is a float32 `ndarray` of shape `(4,)`:

    | Num | Observation                  | Min   | Max  | Unit         |
    |-----|------------------------------|-------|------|--------------|
    | 0   | position `x` of the car      | -1.2  | 0.6  | position (m) |
    | 1   | position `y` of the car      | -1.2  | 0.6  | position (m) |
    | 2   | velocity `xdot` along x      | -0.07 | 0.07 | velocity (v) |
    | 3   | velocity `ydot` along y      | -0.07 | 0.07 | velocity (v) |

    ## Action Space

    `Discrete(5)`:

    - 0: coast (no force on either axis)
    - 1: accelerate towards -x
    - 2: accelerate towards +x
    - 3: accelerate towards -y
    - 4: accelerate towards +y

    ## Transition Dynamics

    With ``a_x, a_y`` in {-1, 0, +1} given by the action (at most one of them non-zero), each axis ``p`` in
    {x, y} with velocity ``v`` is updated independently:

    *v <- clip(v + FORCE * a_p - GRAVITY * cos(3 p), -MAX_SPEED, MAX_SPEED)*

    *p <- clip(p + v, MIN_POSITION, MAX_POSITION)*

    with ``FORCE = 0.001``, ``GRAVITY = 0.0025``, ``MAX_SPEED = 0.07``. Both ends of both axes are inelastic
    walls: if ``p`` is at ``MIN_POSITION`` with ``v < 0``, or at ``MAX_POSITION`` with ``v > 0``, then ``v``
    is set to 0. (Gymnasium's 2-D car only needs the left wall because it terminates at 0.5 before reaching
    0.6; here one axis can reach 0.6 while the other has not reached the goal, so the right wall is an
    inelastic wall too. Beyond the hill top at ``pi/6`` the ground slopes down towards the right wall, so a
    car that has crossed the top of one axis stays pinned near that wall while it works on the other axis.)

    ## Reward

    -1 for every step, including the one that reaches the goal.

    ## Starting State

    ``x`` and ``y`` are drawn independently and uniformly from
    ``[-pi/6 - START_NOISE, -pi/6 + START_NOISE]`` with ``START_NOISE = 0.05`` (the valley floor is at
    ``-pi/6``); both velocities are 0.

    ## Episode End

    1. Termination: ``x >= GOAL_POSITION`` and ``y >= GOAL_POSITION`` (``GOAL_POSITION = 0.5``).
    2. Truncation: 5000 steps (set by the registration of ``MountainCar3D-v0``, not by ``step``).

    A good policy takes a few hundred steps (the per-axis energy-pumping policy of the tests about 250);
    a uniformly random policy almost never reaches the goal within 5000 steps, so episode returns lie in
    ``[-5000, -1]``.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import sb3_mawb
    >>> env = gym.make("MountainCar3D-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (4,)

    ```

    ``render_mode="rgb_array"`` draws the valley from above (height ``sin(3x) + sin(3y)`` shaded), the goal
    corner and the car.

    ## Version History

    * v0: Initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    MIN_POSITION = -1.2
    MAX_POSITION = 0.6
    MAX_SPEED = 0.07
    GOAL_POSITION = 0.5
    FORCE = 0.001
    GRAVITY = 0.0025
    START_POSITION = -math.pi / 6
    START_NOISE = 0.05
    #: (a_x, a_y) for each action: coast, -x, +x, -y, +y.
    ACTION_FORCES = ((0, 0), (-1, 0), (1, 0), (0, -1), (0, 1))

    def __init__(self, render_mode: str | None = None) -> None:
        """Build the environment; ``render_mode`` is None or ``"rgb_array"``."""
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"MountainCar3DEnv got render_mode={render_mode!r}; allowed: None or 'rgb_array'.")
        self.render_mode = render_mode
        low = np.array([self.MIN_POSITION, self.MIN_POSITION, -self.MAX_SPEED, -self.MAX_SPEED], np.float32)
        self.observation_space = spaces.Box(
            low,
            np.array([self.MAX_POSITION, self.MAX_POSITION, self.MAX_SPEED, self.MAX_SPEED], np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Discrete(5)
        self.state: np.ndarray | None = None

    def _axis_step(self, position: float, velocity: float, push: int) -> tuple[float, float]:
        """One-dimensional Mountain Car update of one axis, with inelastic walls at both bounds."""
        velocity += self.FORCE * push - self.GRAVITY * math.cos(3.0 * position)
        velocity = min(max(velocity, -self.MAX_SPEED), self.MAX_SPEED)
        position = min(max(position + velocity, self.MIN_POSITION), self.MAX_POSITION)
        if (position == self.MIN_POSITION and velocity < 0) or (position == self.MAX_POSITION and velocity > 0):
            velocity = 0.0
        return position, velocity

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``action`` (0 coast, 1 -x, 2 +x, 3 -y, 4 +y) for one step; see Transition Dynamics."""
        if self.state is None:
            raise RuntimeError("MountainCar3DEnv.step was called before reset; call env.reset() first.")
        if not self.action_space.contains(action):
            raise ValueError(f"MountainCar3DEnv got action {action!r}; allowed: integers 0..4.")
        ax, ay = self.ACTION_FORCES[int(action)]
        x, y, xdot, ydot = (float(v) for v in self.state)
        x, xdot = self._axis_step(x, xdot, ax)
        y, ydot = self._axis_step(y, ydot, ay)
        self.state = np.array([x, y, xdot, ydot], dtype=np.float64)
        terminated = bool(x >= self.GOAL_POSITION and y >= self.GOAL_POSITION)
        return self.state.astype(np.float32), -1.0, terminated, False, {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at rest near the valley floor ``(-pi/6, -pi/6)``; see Starting State."""
        super().reset(seed=seed)
        positions = self.np_random.uniform(
            self.START_POSITION - self.START_NOISE, self.START_POSITION + self.START_NOISE, size=2
        )
        self.state = np.array([positions[0], positions[1], 0.0, 0.0], dtype=np.float64)
        return self.state.astype(np.float32), {}

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: a 300 x 300 top view of the valley, the goal corner and the car."""
        if self.render_mode != "rgb_array":
            return None
        lo, hi = self.MIN_POSITION, self.MAX_POSITION
        canvas = Canvas((300, 300), (lo, hi, lo, hi))
        grid = np.linspace(lo, hi, 300)
        height = np.sin(3 * grid)[None, :] + np.sin(3 * grid[::-1])[:, None]  # rows run from y = hi down
        shade = (90 + 80 * (height - height.min()) / (height.max() - height.min())).astype(np.uint8)
        canvas.image[:] = shade[:, :, None]
        canvas.rect(self.GOAL_POSITION, self.GOAL_POSITION, hi, hi, GREEN)
        if self.state is not None:
            canvas.disc(float(self.state[0]), float(self.state[1]), 0.02 * (hi - lo), RED)
        return canvas.image
