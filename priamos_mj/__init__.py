"""Simulated PRIAMOS in MuJoCo: the robot and its scenes, the sonar, the operator, the task
suite, the teacher and recording, the users of refinement, the window, and the demonstration
files and ROS bags (docs/design.md, "Layout").

`import priamos_mj` loads no MuJoCo: it registers the Gymnasium IDs, and the demonstration
files (`priamos_mj.demos`) and bags (`priamos_mj.rosbag`) work without the physics.
`priamos_mj.set_pose` and `priamos_mj.get_pose` load it on first use; the sub-packages and
modules are imported by name (`from priamos_mj import suite`).
"""

import importlib
import os
from typing import Any

from priamos_mj.registration import register as _register_gymnasium_ids

# Offscreen rendering needs a GL backend; EGL works headless. A user with an X display keeps
# dm_control's default, GLFW, which opens its windows there (so DISPLAY, not has_display()).
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

_register_gymnasium_ids()

_LAZY = {"get_pose": "priamos_mj.pose", "set_pose": "priamos_mj.pose"}
__all__ = ["get_pose", "set_pose"]


def __getattr__(name: str) -> Any:
    """PEP 562: the names that need MuJoCo, from their module on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'priamos_mj' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
