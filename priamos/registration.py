"""The suite's Gymnasium IDs, registered on `import priamos` without loading MuJoCo.

`gymnasium.make("PRIAMOS/CornerT-v0")` then builds the environment through
`priamos.sim.gym:make_env` (the entry point a Minari dataset's env_spec stores), where MuJoCo
is first loaded.
"""

from __future__ import annotations

from gymnasium.envs.registration import register as gym_register
from gymnasium.envs.registration import registry

NAMESPACE = "PRIAMOS"
VERSION = 0
ENTRY_POINT = "priamos.sim.gym:make_env"
# Gymnasium's CamelCase name of each task.
IDS = {
    "corner_t": f"{NAMESPACE}/CornerT-v{VERSION}",
    "corner_l": f"{NAMESPACE}/CornerL-v{VERSION}",
    "docking": f"{NAMESPACE}/Docking-v{VERSION}",
}


def register() -> None:
    """Register every task's ID with Gymnasium (again: a no-op)."""
    for task, env_id in IDS.items():
        if env_id not in registry:
            gym_register(id=env_id, entry_point=ENTRY_POINT, kwargs={"task": task})
