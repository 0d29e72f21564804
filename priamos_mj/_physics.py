"""Access to the raw MuJoCo structs behind a dm_control Physics (or a plain pair)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

ROBOT_BODY = "priamos"
JOINTS = ("joint_x", "joint_y", "joint_th")
ACTUATORS = ("act_x", "act_y", "act_th")


def raw(physics: Any) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Return (MjModel, MjData) for a dm_control Physics or any object with raw model/data."""
    model, data = physics.model, physics.data
    model = getattr(model, "ptr", model)
    data = getattr(data, "ptr", data)
    if not isinstance(model, mujoco.MjModel) or not isinstance(data, mujoco.MjData):
        raise TypeError(
            f"expected a dm_control Physics or an object with MjModel .model and MjData .data, "
            f"got {type(physics).__name__}"
        )
    return model, data


def name_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    """The id of a named element, with an error that says which model lacks it."""
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        kind = str(obj).split(".")[-1].removeprefix("mjOBJ_").lower()
        raise ValueError(
            f"the model has no {kind} named {name!r}; does it include models/priamos.xml?"
        )
    return idx


def joint_qpos_addresses(model: mujoco.MjModel) -> np.ndarray:
    """qpos addresses of joint_x, joint_y, joint_th (in that order)."""
    ids = [name_id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]
    return model.jnt_qposadr[ids]


def joint_dof_addresses(model: mujoco.MjModel) -> np.ndarray:
    """dof addresses of joint_x, joint_y, joint_th (in that order)."""
    ids = [name_id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]
    return model.jnt_dofadr[ids]


def actuator_ids(model: mujoco.MjModel) -> np.ndarray:
    """Actuator ids of act_x, act_y, act_th (in that order)."""
    return np.array([name_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in ACTUATORS])


def require_finite(name: str, values: Any, size: int) -> np.ndarray:
    """Return `values` as a float64 array of `size`, or raise naming the input."""
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.size != size:
        raise ValueError(f"{name} must have {size} elements, got shape {np.shape(values)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr
