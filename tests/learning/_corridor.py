"""A small real dm_env task for the learning tests: a robot with 24 range sensors in a corridor.

The corridor runs along x from 0 to LENGTH between side walls at y = +-HALF_WIDTH. Sensor k looks
at angle 15 k degrees; a wall hit beyond the critical incidence angle returns no echo (MAX_RANGE),
as a sonar does. Actions are (Dx, Dy, Dalpha) offsets per step; only the translation moves the
robot (it never turns). Touching the end wall ends the episode with discount 0.
"""

from __future__ import annotations

import math

import dm_env
import numpy as np
from dm_env import specs

LENGTH = 4.0
HALF_WIDTH = 0.6
MAX_RANGE = 5.0
BLIND = 0.15
CRITICAL = math.radians(25.0)
N_SENSORS = 24
GOAL_FRONT = 0.6  # the teacher stops this far from the end wall


def ranges(x: float, y: float, noise: np.ndarray | None = None) -> np.ndarray:
    """24 sonar readings at (x, y), heading +x."""
    out = np.full(N_SENSORS, MAX_RANGE)
    for k in range(N_SENSORS):
        th = math.radians(15.0 * k)
        c, s = math.cos(th), math.sin(th)
        hits = []
        if c > 1e-9:
            hits.append(((LENGTH - x) / c, abs(th if th < math.pi else th - 2 * math.pi)))
        if c < -1e-9:
            hits.append((x / -c, abs(math.pi - th)))
        if s > 1e-9:
            hits.append(((HALF_WIDTH - y) / s, abs(math.pi / 2 - th)))
        if s < -1e-9:
            hits.append(((HALF_WIDTH + y) / -s, abs(1.5 * math.pi - th)))
        dist, incidence = min(hits)
        if incidence <= CRITICAL and dist < MAX_RANGE:
            out[k] = dist
    if noise is not None:
        out = np.where(out < MAX_RANGE, out + noise, out)
    return np.clip(out, 0.05, MAX_RANGE)


class Corridor(dm_env.Environment):
    """Drive to GOAL_FRONT before the end wall; reward 1 when there, else 0."""

    def __init__(
        self, seed: int = 0, start: tuple[float, float] = (0.5, 1.0), time_limit: int = 60
    ):
        self._rng = np.random.default_rng(seed)
        self._start = start
        self._time_limit = time_limit
        self.x = self.y = 0.0
        self._t = 0

    def _obs(self) -> dict[str, np.ndarray]:
        return {"sonar": ranges(self.x, self.y, self._rng.normal(0.0, 0.01, N_SENSORS))}

    def reset(self) -> dm_env.TimeStep:
        self.x = float(self._rng.uniform(*self._start))
        self.y = 0.0
        self._t = 0
        return dm_env.restart(self._obs())

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        a = np.asarray(action, dtype=np.float64)
        self.x += float(np.clip(a[0], -0.3, 0.3))
        self.y = float(np.clip(self.y + np.clip(a[1], -0.3, 0.3), -0.4, 0.4))
        self.x = max(self.x, 0.2)
        self._t += 1
        obs = self._obs()
        if self.x >= LENGTH - 0.2:
            return dm_env.termination(0.0, obs)
        reward = 1.0 if abs((LENGTH - self.x) - GOAL_FRONT) < 0.15 else 0.0
        if self._t >= self._time_limit:
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> dict[str, specs.Array]:
        return {"sonar": specs.Array((N_SENSORS,), np.float64, name="sonar")}

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray(
            (3,), np.float64, [-0.3, -0.3, -0.5], [0.3, 0.3, 0.5], name="action"
        )


def demonstrate(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A teacher drives from the start region to the goal: fast, then slow, a little unsteady.

    Like the suite's teacher and the paper's operator it reacts one sample late (d = 1): u(t)
    answers the position it saw at t - 1, which is what learning with d = 1 assumes.
    """
    env = Corridor(seed)
    rng = np.random.default_rng(1000 + seed)
    ts = env.reset()
    readings, actions = [], []
    seen = env.x  # at t = 0 the teacher has seen the start, nothing earlier
    while True:
        y = ts.observation["sonar"]
        front = LENGTH - seen
        if front <= GOAL_FRONT + 0.05:
            u = np.zeros(3)
        else:
            step = 0.25 if front > 1.3 else 0.1
            u = np.array([step + rng.normal(0, 0.01), rng.normal(0, 0.005), rng.normal(0, 0.001)])
            u[0] = min(u[0], front - GOAL_FRONT)
        readings.append(y)
        actions.append(u)
        if not u.any() or len(actions) > 50:
            break
        seen = env.x
        ts = env.step(u)
    return np.asarray(readings), np.asarray(actions)
