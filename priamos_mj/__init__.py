"""Simulated PRIAMOS in MuJoCo: model loading, sonar, operator, scenes and task suite."""

import os

# Offscreen rendering needs a GL backend; EGL works headless. A user with a display keeps theirs.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

from priamos_mj.gym import register as _register_gymnasium_ids
from priamos_mj.pose import get_pose, set_pose

_register_gymnasium_ids()

__all__ = ["get_pose", "set_pose"]
