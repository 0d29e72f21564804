"""Skill application (`priamos.learning.apply`) of N runs stepped together, one control period
for all of them per pass.

The N runs (one skill, N environments, e.g. N fresh starts) advance side by side: each pass
reads the N latest readings, checks t_S and e_S on all of them, computes C_S's actions, C_S's
activations and r_S's evaluations of the N states in one numpy call each (`SkillBatch`), then
steps each environment by its own action. A run that ends drops out of the batch. Every run
keeps its own environment, hence its own random streams, and meets the same criteria in the
same order as `apply_skill`, so its record (readings, states, actions, activations,
evaluations, rewards, outcome) is the one `apply_skill` gives it run alone, bit for bit
(`tests/learning/test_apply_batch.py`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import dm_env
import numpy as np

from priamos.learning.apply import (
    EPISODE_END,
    ERROR,
    GOAL,
    STEP_LIMIT,
    STOPPED,
    ApplicationRecord,
    _action_bounds,
)
from priamos.learning.skill import Skill, sensor_of
from priamos.learning.skill_batch import SkillBatch


class _Run:
    """One run's growing record."""

    def __init__(self, ts: dm_env.TimeStep) -> None:
        self.ts = ts
        self.history: list[np.ndarray] = []
        self.states: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.activations: list[np.ndarray] = []
        self.evaluations: list[float] = []
        self.rewards: list[float | None] = []
        self.outcome = ""
        self.final_state: np.ndarray | None = None

    def record(self, skill: Skill) -> ApplicationRecord:
        n_x = len(skill.sensors) * (skill.p + 1)
        return ApplicationRecord(
            readings=np.asarray(self.history),
            states=np.asarray(self.states).reshape(-1, n_x),
            actions=np.asarray(self.actions).reshape(-1, skill.n_actions),
            activations=np.asarray(self.activations).reshape(-1, skill.control.n_units),
            evaluations=np.asarray(self.evaluations, dtype=np.float64),
            rewards=self.rewards,
            outcome=self.outcome,
            final_state=self.final_state,
            last_timestep=self.ts,
        )


def _reading(ts: dm_env.TimeStep, key: str) -> np.ndarray:
    """The readings the skill acts on, as `apply_skill` takes them from a time step."""
    obs = ts.observation
    if not isinstance(obs, dict) or key not in obs:
        keys = list(obs) if isinstance(obs, dict) else type(obs).__name__
        raise KeyError(f"observation: expected key {key!r}, found {keys}")
    return np.array(obs[key], dtype=np.float64).reshape(-1)


def apply_skill_batch(
    skill: Skill,
    envs: Sequence[dm_env.Environment],
    *,
    max_steps: int = 200,
    observation_key: str | None = None,
    stop: Callable[[int, int, np.ndarray], bool] | None = None,
    timesteps: Sequence[dm_env.TimeStep] | None = None,
) -> list[ApplicationRecord]:
    """`apply_skill(skill, env, ...)` for every env of `envs`, stepped together; one record
    per env, in order.

    `timesteps`: each run starts from its time step instead of `env.reset()`; `stop(run, step,
    y)` is asked as `apply_skill`'s `stop(step, y)` is, with the run's index in `envs`. The
    environments must share one action spec (one task's).
    """
    if not isinstance(max_steps, int) or max_steps < 0:
        raise ValueError(f"max_steps: expected an integer >= 0, got {max_steps!r}")
    if timesteps is not None and len(timesteps) != len(envs):
        raise ValueError(f"timesteps: expected one per environment ({len(envs)})")
    if not envs:
        return []
    lo, hi, dtype = _action_bounds(envs[0].action_spec(), skill.n_actions)
    key = observation_key or sensor_of(skill)
    batch = SkillBatch(skill)
    first = [env.reset() for env in envs] if timesteps is None else list(timesteps)
    runs = [_Run(ts) for ts in first]
    for run in runs:
        run.history.append(_reading(run.ts, key))
    # The perceptions of every pass, for every run (rows of runs that ended are left as they
    # were): the state of pass t is made of earlier passes' perceptions.
    percepts: list[np.ndarray] = []
    live = list(range(len(envs)))
    depth = [skill.d + k for k in range(skill.p + 1)]
    while live:
        t = len(percepts)
        now = np.zeros((len(envs), len(skill.sensors)))
        now[live] = batch.perceptions(np.stack([runs[i].history[-1] for i in live]))
        percepts.append(now)
        # x(t) = (y(t-d), ..., y(t-d-p)); the oldest reading stands in for missing ones
        # (`state_from_history`).
        x = np.concatenate([percepts[max(t - k, 0)][live] for k in depth], axis=1)
        p_live = now[live]
        goal, error = batch.at_goal(p_live), batch.in_error(p_live)
        acting: list[int] = []
        for row, i in enumerate(live):
            run = runs[i]
            if goal[row]:
                run.outcome = GOAL
            elif error[row]:
                run.outcome = ERROR
            elif run.ts.last():
                run.outcome = EPISODE_END
            elif t >= max_steps:
                run.outcome = STEP_LIMIT
            elif stop is not None and stop(i, t, run.history[-1]):
                run.outcome = STOPPED
            if run.outcome:
                run.final_state = x[row]
            else:
                acting.append(row)
        if not acting:
            break
        states = x[acting]
        actions, activations, values = batch.step(states)
        actions = np.clip(actions, lo, hi)
        for k, row in enumerate(acting):
            run = runs[live[row]]
            run.states.append(states[k])
            run.actions.append(actions[k])
            run.activations.append(activations[k])
            run.evaluations.append(float(values[k]))
            run.ts = envs[live[row]].step(actions[k].astype(dtype))
            run.rewards.append(None if run.ts.reward is None else float(run.ts.reward))
            run.history.append(_reading(run.ts, key))
        live = [live[row] for row in acting]
    return [run.record(skill) for run in runs]
