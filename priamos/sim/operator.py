"""The human operator who walks beside the robot during a demonstration (paper, Figure 3)."""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from priamos.sim.lookup import PerModel, name_id, raw
from priamos.sim.pose import get_pose

OPERATOR_BODY = "operator"
_PARKED = np.array([0.0, 0.0, -10.0])  # below the floor, out of every sensor's plane
_PARKED_LIST = _PARKED.tolist()


@dataclasses.dataclass(frozen=True)
class OperatorConfig:
    """Where the operator walks, in the robot's frame: beside it on `side`, a little behind."""

    enabled: bool = True
    side: str = "left"  # "left" (+y of the robot) or "right"
    # A person keeps clear of the platform and of the corridor walls: diagonally behind it.
    distance: float = 0.6  # m from the robot's centre line to the operator's
    behind: float = 0.55  # m behind the robot's centre

    def __post_init__(self) -> None:
        if self.side not in ("left", "right"):
            raise ValueError(f"OperatorConfig.side must be 'left' or 'right', got {self.side!r}")
        if not (np.isfinite(self.distance) and np.isfinite(self.behind)):
            raise ValueError(
                f"OperatorConfig offsets must be finite, got {self.distance}, {self.behind}"
            )
        # The robot is 0.7 m x 0.6 m and the operator about 0.2 m in radius.
        if self.distance < 0.5 and abs(self.behind) < 0.55:
            raise ValueError(
                f"OperatorConfig puts the operator inside the robot: distance={self.distance} m, "
                f"behind={self.behind} m (need distance >= 0.5 or |behind| >= 0.55)"
            )

    @property
    def offset(self) -> np.ndarray:
        """The operator's position in the robot's frame (x forward, y left)."""
        lateral = self.distance if self.side == "left" else -self.distance
        return np.array([-self.behind, lateral])


def has_operator(physics: Any) -> bool:
    """Whether the model has the operator body of priamos/models/operator.xml."""
    model, _ = raw(physics)
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OPERATOR_BODY) >= 0


def _lookup_mocap_id(model: mujoco.MjModel) -> int:
    body = name_id(model, mujoco.mjtObj.mjOBJ_BODY, OPERATOR_BODY)
    mocap = int(model.body_mocapid[body])
    if mocap < 0:
        raise ValueError(f"body {OPERATOR_BODY!r} must be a mocap body")
    return mocap


# The operator's mocap index, looked up once per model (`follow` runs every step).
_mocap_id = PerModel(_lookup_mocap_id)


def is_parked(physics: Any) -> bool:
    """Whether the operator stands where `park` puts it (so parking it again changes nothing)."""
    model, data = raw(physics)
    return data.mocap_pos[_mocap_id(model)].tolist() == _PARKED_LIST  # == per coordinate


def follow(physics: Any, config: OperatorConfig) -> None:
    """Put the operator at its offset beside the robot's current pose (or park it if disabled)."""
    model, data = raw(physics)
    mocap = _mocap_id(model)
    if not config.enabled:
        data.mocap_pos[mocap] = _PARKED
    else:
        x, y, yaw = get_pose(physics)
        c, s = np.cos(yaw), np.sin(yaw)
        ox, oy = config.offset
        data.mocap_pos[mocap] = (x + c * ox - s * oy, y + s * ox + c * oy, 0.0)
        data.mocap_quat[mocap] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    mujoco.mj_kinematics(model, data)


def park(physics: Any) -> None:
    """Move the operator out of the scene."""
    follow(physics, OperatorConfig(enabled=False))


def operator_geoms(physics: Any) -> np.ndarray:
    """Ids of the operator's geoms (empty if the model has no operator)."""
    model, _ = raw(physics)
    if not has_operator(physics):
        return np.zeros(0, dtype=np.int64)
    body = name_id(model, mujoco.mjtObj.mjOBJ_BODY, OPERATOR_BODY)
    return np.flatnonzero(model.geom_bodyid == body)
