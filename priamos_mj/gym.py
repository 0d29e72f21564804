"""Gymnasium IDs for the suite's tasks, through shimmy's dm-control compatibility wrapper.

`import priamos_mj` registers them, so that `gymnasium.make("PRIAMOS/CornerT-v0")` works;
keyword arguments of `make` go to `suite.load` as `task_kwargs` (e.g. `end_at_goal=False`),
except `environment_kwargs` and `render_mode`.
"""

from __future__ import annotations

from typing import Any

NAMESPACE = "PRIAMOS"
VERSION = 0
# Gymnasium's CamelCase name of each task.
IDS = {
    "corner_t": f"{NAMESPACE}/CornerT-v{VERSION}",
    "corner_l": f"{NAMESPACE}/CornerL-v{VERSION}",
    "docking": f"{NAMESPACE}/Docking-v{VERSION}",
}


def make_env(
    task: str,
    render_mode: str | None = None,
    environment_kwargs: dict | None = None,
    **task_kwargs: Any,
) -> Any:
    """A Gymnasium view of suite task `task` (shimmy's `DmControlCompatibilityV0`).

    `operator` may be given as the dict a demonstration file's env_kwargs holds.
    """
    from shimmy import DmControlCompatibilityV0

    from priamos_mj import suite
    from priamos_mj.operator import OperatorConfig

    if isinstance(task_kwargs.get("operator"), dict):
        task_kwargs["operator"] = OperatorConfig(**task_kwargs["operator"])

    return DmControlCompatibilityV0(
        suite.load(task, task_kwargs, environment_kwargs), render_mode=render_mode
    )


def register() -> None:
    """Register every task's ID with Gymnasium (again: a no-op)."""
    from gymnasium.envs.registration import register as gym_register
    from gymnasium.envs.registration import registry

    for task, env_id in IDS.items():
        if env_id not in registry:
            gym_register(
                id=env_id,
                entry_point="priamos_mj.gym:make_env",
                kwargs={"task": task},
            )
