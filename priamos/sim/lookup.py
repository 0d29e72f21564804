"""Access to the raw MuJoCo structs behind a dm_control Physics (or a plain pair)."""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

ROBOT_BODY = "priamos"
JOINTS = ("joint_x", "joint_y", "joint_th")
ACTUATORS = ("act_x", "act_y", "act_th")


class PerModel:
    """`make(model)`, computed once per model and held weakly by it (forgotten with it). The
    last model asked is looked at first: a weak-key lookup makes a weak reference every call,
    and the hot callers (the scan, the operator, every step) ask of one model in a row."""

    def __init__(self, make: Callable[[Any], Any]) -> None:
        self._make = make
        self._values: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._last: tuple[weakref.ref, Any] | None = None

    def __call__(self, model: Any) -> Any:
        last = self._last
        if last is not None and last[0]() is model:
            return last[1]
        value = self._values.get(model)
        if value is None:
            value = self._values[model] = self._make(model)
        self._last = (weakref.ref(model), value)
        return value


def raw(physics: Any) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Return (MjModel, MjData) for a dm_control Physics or any object with raw model/data."""
    model = getattr(physics, "raw_model", None)  # the suite's Physics keeps them at hand
    if model is not None:
        return model, physics.raw_data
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
            f"the model has no {kind} named {name!r}; does it include priamos/models/priamos.xml?"
        )
    return idx


def _cached(kind: str, model: mujoco.MjModel, lookup: Any) -> np.ndarray:
    """`lookup(model)` once per model (read-only): these run several times per control step.

    Keyed by the model's id, with a weak reference to tell a model from a later one at the
    same address (a WeakKeyDictionary would build a new weak reference on every lookup).
    """
    per_model = _LOOKUPS.setdefault(kind, {})
    entry = per_model.get(id(model))
    if entry is not None and entry[0]() is model:
        return entry[1]
    found = np.asarray(lookup(model))
    found.flags.writeable = False
    key = id(model)
    per_model[key] = (weakref.ref(model, lambda _: per_model.pop(key, None)), found)
    return found


_LOOKUPS: dict[str, dict[int, tuple[weakref.ref, np.ndarray]]] = {}


def joint_qpos_addresses(model: mujoco.MjModel) -> np.ndarray:
    """qpos addresses of joint_x, joint_y, joint_th (in that order)."""
    return _cached("qpos", model, lambda m: m.jnt_qposadr[_joint_ids(m)])


def joint_dof_addresses(model: mujoco.MjModel) -> np.ndarray:
    """dof addresses of joint_x, joint_y, joint_th (in that order)."""
    return _cached("dof", model, lambda m: m.jnt_dofadr[_joint_ids(m)])


def actuator_ids(model: mujoco.MjModel) -> np.ndarray:
    """Actuator ids of act_x, act_y, act_th (in that order)."""
    return _cached(
        "actuator",
        model,
        lambda m: [name_id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in ACTUATORS],
    )


def _joint_ids(model: mujoco.MjModel) -> list[int]:
    return [name_id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]


def require_finite(name: str, values: Any, size: int) -> np.ndarray:
    """Return `values` as a float64 array of `size`, or raise naming the input.

    Numbers only: strings and booleans are refused, not converted.
    """
    if isinstance(values, np.ndarray) and values.dtype == np.float64 and values.size == size:
        # The common case (an action, every control step): already what is asked for.
        arr = values.reshape(-1)
        # A few numbers: Python's isfinite on each costs less than numpy's on the array.
        if not all(map(math.isfinite, arr.tolist()) if size <= 8 else np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr.tolist()}")
        return arr
    raw = np.asarray(values, dtype=object if isinstance(values, list | tuple) else None)
    items = raw.reshape(-1) if raw.dtype == object else None
    if (items is not None and any(isinstance(v, bool | str | bytes | np.bool_) for v in items)) or (
        raw.dtype.kind not in "iufO"
    ):
        raise ValueError(f"{name}: expected {size} numbers, got {values!r}")
    try:
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {size} numbers, got {values!r}") from None
    if arr.size != size:
        raise ValueError(f"{name} must have {size} elements, got shape {np.shape(values)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr
