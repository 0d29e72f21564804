"""The top view of a scene as plain geometry: wall outlines, region rectangles, the hull.

The rerun recordings (`priamos.data.rerun_log`, through `top_view`) and the matplotlib plots
(`priamos.experiments.replication.plots`) draw the same scene; both take it from here, read
from the compiled model rather than from a second description of the walls, so that a wall
moved in the MJCF moves in every picture.

Walls are the box geoms whose names start with `wall_` (every scene) or `dock_` (the docking
bay's blocks and plate, which the robot must not touch either). Regions are the box sites
`start_region` and `goal_region`. Everything is in world metres, seen from above (x east,
y north); an outline lists a rectangle's corners counter-clockwise.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from priamos.data.rerun_log import SceneOutline
from priamos.data.sensors import sensor_spec
from priamos.sim import suite
from priamos.sim.laser import laser_sector_layout
from priamos.sim.lookup import ROBOT_BODY, name_id, raw
from priamos.sim.sonar import sensor_layout

WALL_PREFIXES = ("wall_", "dock_")
HULL_GEOM = "priamos_hull_collision"
_CORNERS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def _rest_kinematics(model: mujoco.MjModel) -> mujoco.MjData:
    """World poses of every element at the model's reference configuration.

    A fresh MjData, so that the caller's physics (and its robot's pose) is left untouched; the
    walls and regions are fixed to the world, so any configuration gives the same outlines.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data


def _box_outline(centre: np.ndarray, frame: np.ndarray, half: np.ndarray) -> np.ndarray:
    """The (4, 2) top-view corners of a box with its centre, 3x3 frame and half sizes."""
    local = np.zeros((4, 3))
    local[:, :2] = _CORNERS * half[:2]
    return (centre + local @ frame.T)[:, :2]


def wall_names(physics: Any) -> list[str]:
    """Names of the scene's wall geoms, in model order."""
    model, _ = raw(physics)
    names = [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(model.ngeom)
    ]
    return [n for n in names if n.startswith(WALL_PREFIXES)]


def wall_outlines(physics: Any) -> np.ndarray:
    """(W, 4, 2): the top-view corners of each wall geom (see `wall_names`)."""
    model, _ = raw(physics)
    data = _rest_kinematics(model)
    outlines = []
    for name in wall_names(physics):
        gid = name_id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_BOX:
            raise ValueError(
                f"wall geom {name!r}: expected a box, got geom type {model.geom_type[gid]}"
            )
        outlines.append(
            _box_outline(
                data.geom_xpos[gid], data.geom_xmat[gid].reshape(3, 3), model.geom_size[gid]
            )
        )
    if not outlines:
        raise ValueError(
            f"the model has no geoms named {' or '.join(WALL_PREFIXES)}*: not a scene?"
        )
    return np.asarray(outlines)


def wall_segments(physics: Any) -> np.ndarray:
    """(N, 2, 2): the line segments (two ends, x and y) of every wall's outline, 4 per wall."""
    outlines = wall_outlines(physics)
    return np.stack([outlines, np.roll(outlines, -1, axis=1)], axis=2).reshape(-1, 2, 2)


def region_outline(physics: Any, site: str) -> np.ndarray:
    """(4, 2): the top-view corners of a box site, e.g. `start_region` or `goal_region`."""
    model, _ = raw(physics)
    sid = name_id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    data = _rest_kinematics(model)
    return _box_outline(
        data.site_xpos[sid], data.site_xmat[sid].reshape(3, 3), model.site_size[sid]
    )


def hull_outline(physics: Any) -> np.ndarray:
    """(4, 2): the robot's hull (its collision box) in the robot's frame, x forward, y left."""
    model, _ = raw(physics)
    gid = name_id(model, mujoco.mjtObj.mjOBJ_GEOM, HULL_GEOM)
    if model.geom_bodyid[gid] != name_id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY):
        raise ValueError(f"geom {HULL_GEOM!r} is not on the robot's body {ROBOT_BODY!r}")
    frame = np.empty(9)
    mujoco.mju_quat2Mat(frame, model.geom_quat[gid])
    return _box_outline(model.geom_pos[gid], frame.reshape(3, 3), model.geom_size[gid])


def top_view(task: str, sensor: str = "sonar") -> SceneOutline:
    """The scene of suite task `task` from above, with the layout of `sensor` ("sonar", or a
    laser: its 24 sectors), as a rerun recording draws it."""
    if task not in suite.ALL_TASKS:
        raise ValueError(f"task: expected one of {list(suite.ALL_TASKS)}, got {task!r}")
    physics = suite.load(task).physics
    layout = sensor_layout if sensor_spec(sensor).name == "sonar" else laser_sector_layout
    positions, directions = layout(physics)
    return SceneOutline(
        task=task,
        sensor=sensor,
        walls=wall_outlines(physics),
        goal=region_outline(physics, "goal_region"),
        start=region_outline(physics, "start_region"),
        hull=hull_outline(physics),
        sensor_positions=positions,
        sensor_directions=directions,
    )
