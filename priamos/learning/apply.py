"""Skill application (paper, Figure 2) against any `dm_env.Environment`.

Loop: read the sonar, stop if t_S (goal) or e_S (error) fires, else act with C_S, step. The run also
ends when the environment ends the episode, after `max_steps` actions, or when `stop` says so (the
user pressing stop). The returned record is what refinement (Section 6) and review need.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import dm_env
import numpy as np
from dm_env import specs

from priamos.learning.skill import Skill, sensor_of

GOAL = "goal"  # t_S fired
ERROR = "error"  # e_S fired
EPISODE_END = "episode_end"  # the environment ended the episode (time limit, collision, ...)
STEP_LIMIT = "step_limit"
STOPPED = "stopped"  # the user (the `stop` callback) stopped the robot
OUTCOMES = (GOAL, ERROR, EPISODE_END, STEP_LIMIT, STOPPED)


@dataclass
class ApplicationRecord:
    """One application of a skill: per step k, the state x, the action u and what C_S knew."""

    readings: np.ndarray  # (steps + 1, n_sensors): every reading seen, the last one is final
    states: np.ndarray  # (steps, n_x): the state each action was computed from
    actions: np.ndarray  # (steps, n_actions): the full-size actions sent to the environment
    activations: np.ndarray  # (steps, units): C_S's unit activations at each state
    evaluations: np.ndarray  # (steps,): r_S at each state
    rewards: list[float | None] = field(default_factory=list)  # the environment's rewards
    outcome: str = ""  # which criterion ended the run, one of OUTCOMES
    final_state: np.ndarray | None = None  # the state at termination (the one t_S/e_S judged)
    last_timestep: dm_env.TimeStep | None = None

    @property
    def steps(self) -> int:
        return int(self.actions.shape[0])

    def novel(self, r_min: float) -> np.ndarray:
        """Which steps met a new situation (every activation below r_min), shape (steps,)."""
        if self.activations.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        return (self.activations < r_min).all(axis=1)


def _action_bounds(spec: object, n: int) -> tuple[np.ndarray, np.ndarray, np.dtype]:
    if not isinstance(spec, specs.Array):
        raise ValueError(
            f"action_spec: expected a single dm_env Array spec, got {type(spec).__name__}"
        )
    if tuple(spec.shape) != (n,):
        raise ValueError(
            f"action_spec: the skill acts with {n} components, the environment wants {spec.shape}"
        )
    if isinstance(spec, specs.BoundedArray):
        lo = np.broadcast_to(np.asarray(spec.minimum, np.float64), (n,))
        hi = np.broadcast_to(np.asarray(spec.maximum, np.float64), (n,))
    else:
        lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    return lo, hi, np.dtype(spec.dtype)


def apply_skill(
    skill: Skill,
    env: dm_env.Environment,
    *,
    max_steps: int = 200,
    observation_key: str | None = None,
    stop: Callable[[int, np.ndarray], bool] | None = None,
    timestep: dm_env.TimeStep | None = None,
) -> ApplicationRecord:
    """Apply `skill` in `env` until t_S, e_S, the episode's end, `max_steps` or `stop(step, y)`.

    `timestep`: start from this time step instead of calling `env.reset()` (e.g. after placing
    the robot). `observation_key`: the readings the skill acts on; None, its own sensor's
    (`sensor_of(skill)`). Criteria are checked on every reading, the first one included, goal
    before error (the goal lies inside the known states, and reaching it is what the run is for).
    """
    if not isinstance(max_steps, int) or max_steps < 0:
        raise ValueError(f"max_steps: expected an integer >= 0, got {max_steps!r}")
    lo, hi, dtype = _action_bounds(env.action_spec(), skill.n_actions)
    ts = env.reset() if timestep is None else timestep
    observation_key = observation_key or sensor_of(skill)

    def reading(ts: dm_env.TimeStep) -> np.ndarray:
        obs = ts.observation
        if not isinstance(obs, dict) or observation_key not in obs:
            keys = list(obs) if isinstance(obs, dict) else type(obs).__name__
            raise KeyError(f"observation: expected key {observation_key!r}, found {keys}")
        y = np.array(obs[observation_key], dtype=np.float64).reshape(-1)
        skill.perception(y)  # checks the shape and finiteness, naming the problem
        return y

    history = [reading(ts)]
    states, actions, acts, evals, rewards = [], [], [], [], []
    outcome = ""
    while True:
        y = history[-1]
        x = skill.state(history)
        if skill.at_goal(y):
            outcome = GOAL
        elif skill.in_error(y):
            outcome = ERROR
        elif ts.last():
            outcome = EPISODE_END
        elif len(actions) >= max_steps:
            outcome = STEP_LIMIT
        elif stop is not None and stop(len(actions), y):
            outcome = STOPPED
        if outcome:
            break
        u = np.clip(skill.act(x), lo, hi)
        states.append(x)
        actions.append(u)
        acts.append(skill.activations(x))
        evals.append(skill.evaluate(x))
        ts = env.step(u.astype(dtype))
        rewards.append(None if ts.reward is None else float(ts.reward))
        history.append(reading(ts))
    n_x = len(skill.sensors) * (skill.p + 1)
    return ApplicationRecord(
        readings=np.asarray(history),
        states=np.asarray(states).reshape(-1, n_x),
        actions=np.asarray(actions).reshape(-1, skill.n_actions),
        activations=np.asarray(acts).reshape(-1, skill.control.n_units),
        evaluations=np.asarray(evals, dtype=np.float64),
        rewards=rewards,
        outcome=outcome,
        final_state=x,
        last_timestep=ts,
    )
