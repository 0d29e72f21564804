"""PRIAMOS skill acquisition from human demonstration, in MuJoCo (docs/design.md, "Layout").

Sub-packages, arrows running one way (cli -> experiments -> sim / data / learning):
- `priamos.sim`: the simulated robot, its scenes (`priamos/models/`, package data), sensors,
  the dm-control task suite, the teacher, the users of refinement and the window;
- `priamos.data`: what a reading means and the files that hold data (demonstration files, ROS
  bags, Minari datasets, rerun recordings), without MuJoCo;
- `priamos.learning`: the paper's method on plain arrays, without MuJoCo;
- `priamos.experiments`: the replication, comparison, sweeps and benchmark, and their runs;
- `priamos.cli`: the `priamos` command line.

`import priamos` loads no MuJoCo: it registers the Gymnasium IDs (`PRIAMOS/CornerT-v0`, ...).
`priamos.set_pose` and `priamos.get_pose` load it on first use; the sub-packages and modules
are imported by name (`from priamos.sim import suite`).
"""

import importlib
import os
from typing import Any

from priamos.registration import register as _register_gymnasium_ids

# Offscreen rendering needs a GL backend; EGL works headless. A user with an X display keeps
# dm_control's default, GLFW, which opens its windows there (so DISPLAY, not has_display()).
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

_register_gymnasium_ids()

_LAZY = {"get_pose": "priamos.sim.pose", "set_pose": "priamos.sim.pose"}
__all__ = ["get_pose", "set_pose"]


def __getattr__(name: str) -> Any:
    """PEP 562: the names that need MuJoCo, from their module on first use."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'priamos' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
