"""Gymnasium views of the suite's tasks, through shimmy's dm-control compatibility wrapper.

`import priamos` registers the IDs (`priamos.registration`), so that
`gymnasium.make("PRIAMOS/CornerT-v0")` works; keyword arguments of `make` go to `suite.load`
as `task_kwargs` (e.g. `end_at_goal=False`), except `environment_kwargs` and `render_mode`.

`reset(seed=s)` starts where `suite.load(task, {"random": s})` does. dm_control's random state
takes seeds below 2**32 only; a larger one (minari's `DataCollector` draws 64-bit seeds) seeds
it from the seed's 32-bit words, so that every seed gymnasium accepts works and repeats.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from shimmy import DmControlCompatibilityV0

from priamos.registration import IDS, NAMESPACE, VERSION, register
from priamos.sim import suite
from priamos.sim.operator import OperatorConfig
from priamos.sim.sonar import sensor_layout

__all__ = ["IDS", "NAMESPACE", "VERSION", "SuiteEnv", "environment_facts", "make_env", "register"]

_SEED_WORD = 2**32


class SuiteEnv(DmControlCompatibilityV0):
    """shimmy's Gymnasium view of a suite environment, taking every seed gymnasium takes."""

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """shimmy's reset; a seed of 2**32 or more seeds the task from its 32-bit words."""
        if seed is None or seed < _SEED_WORD:  # shimmy's own (negative seeds: its error)
            return super().reset(seed=seed, options=options)
        words, rest = [], int(seed)
        while rest:
            rest, word = divmod(rest, _SEED_WORD)
            words.append(word)
        gymnasium.Env.reset(self, seed=seed)  # gymnasium's own generator, as shimmy seeds it
        self.np_random = np.random.RandomState(words)  # the task's, before it restarts
        return super().reset(seed=None, options=options)


def make_env(
    task: str,
    render_mode: str | None = None,
    environment_kwargs: dict | None = None,
    **task_kwargs: Any,
) -> Any:
    """A Gymnasium view of suite task `task` (`SuiteEnv`, shimmy's `DmControlCompatibilityV0`).

    `operator` may be given as the dict a demonstration file's env_kwargs holds.
    """
    if isinstance(task_kwargs.get("operator"), dict):
        task_kwargs["operator"] = OperatorConfig(**task_kwargs["operator"])

    return SuiteEnv(suite.load(task, task_kwargs, environment_kwargs), render_mode=render_mode)


def environment_facts(env_id: str, env_kwargs: dict[str, Any]) -> tuple[float, Any, Any]:
    """(sample period, sensor positions, sensor directions) of our Gymnasium environment
    `env_id` made with `env_kwargs`: what a Minari dataset collected on it by someone else
    leaves to the environment (`priamos.data.minari_io.read_dataset`)."""
    env = gymnasium.make(env_id, **env_kwargs)
    try:
        dm_env = env.unwrapped._env
        positions, directions = sensor_layout(dm_env.physics)
        return float(dm_env.control_timestep()), positions, directions
    finally:
        env.close()
