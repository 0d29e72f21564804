"""Gymnasium views of the suite's tasks, through shimmy's dm-control compatibility wrapper.

`import priamos_mj` registers the IDs (`priamos_mj.registration`), so that
`gymnasium.make("PRIAMOS/CornerT-v0")` works; keyword arguments of `make` go to `suite.load`
as `task_kwargs` (e.g. `end_at_goal=False`), except `environment_kwargs` and `render_mode`.
"""

from __future__ import annotations

from typing import Any

from shimmy import DmControlCompatibilityV0

from priamos_mj import suite
from priamos_mj.operator import OperatorConfig
from priamos_mj.registration import IDS, NAMESPACE, VERSION, register

__all__ = ["IDS", "NAMESPACE", "VERSION", "make_env", "register"]


def make_env(
    task: str,
    render_mode: str | None = None,
    environment_kwargs: dict | None = None,
    **task_kwargs: Any,
) -> Any:
    """A Gymnasium view of suite task `task` (shimmy's `DmControlCompatibilityV0`).

    `operator` may be given as the dict a demonstration file's env_kwargs holds.
    """
    if isinstance(task_kwargs.get("operator"), dict):
        task_kwargs["operator"] = OperatorConfig(**task_kwargs["operator"])

    return DmControlCompatibilityV0(
        suite.load(task, task_kwargs, environment_kwargs), render_mode=render_mode
    )
