"""Placing the robot and reading its planar pose (x, y, yaw)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from priamos.data.angles import wrap_angle
from priamos.sim.lookup import (
    actuator_ids,
    joint_dof_addresses,
    joint_qpos_addresses,
    raw,
    require_finite,
)


def set_pose(physics: Any, x: float, y: float, yaw: float) -> None:
    """Place the robot at (x, y) with heading `yaw` (radians), at rest, kinematics up to date.

    The base servos' set-points are moved with it, so the robot stays where it was put.
    """
    pose = require_finite("pose (x, y, yaw)", (x, y, yaw), 3)
    model, data = raw(physics)
    data.qpos[joint_qpos_addresses(model)] = pose
    data.qvel[joint_dof_addresses(model)] = 0.0
    data.ctrl[actuator_ids(model)] = pose
    mujoco.mj_forward(model, data)


def get_pose(physics: Any) -> tuple[float, float, float]:
    """The robot's (x, y, yaw) with yaw wrapped into [-pi, pi)."""
    model, data = raw(physics)
    x, y, th = data.qpos[joint_qpos_addresses(model)]
    if not np.all(np.isfinite((x, y, th))):
        raise FloatingPointError(f"the robot's pose is not finite: {(x, y, th)}")
    return float(x), float(y), float(wrap_angle(th))
