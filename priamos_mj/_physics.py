"""Access to the raw MuJoCo structs behind a dm_control Physics (or a plain pair)."""

from __future__ import annotations

import dataclasses
import math
import threading
import weakref
from collections.abc import Callable
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from priamos_mj import substep_kernel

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
            f"the model has no {kind} named {name!r}; does it include models/priamos.xml?"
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


# The rollout sets the state and these inputs on every sub-step; anything else it resets.
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = (
    mujoco.mjtState.mjSTATE_CTRL
    | mujoco.mjtState.mjSTATE_MOCAP_POS
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT
)
# dm_control's get_state: qpos, qvel, act and the plugins' state (none where there are none).
SAVED_STATE_SPEC = (
    mujoco.mjtState.mjSTATE_QPOS
    | mujoco.mjtState.mjSTATE_QVEL
    | mujoco.mjtState.mjSTATE_ACT
    | mujoco.mjtState.mjSTATE_PLUGIN
)
CONTACT_SENSOR = "robot_contact"
_runners = threading.local()


def rollout_runner() -> mujoco.rollout.Rollout:
    """A rollout runner on the calling thread, one per thread (no thread pool)."""
    runner = getattr(_runners, "runner", None)
    if runner is None:
        runner = _runners.runner = mujoco.rollout.Rollout(nthread=0)
    return runner


def add_contact_sensor(spec: mujoco.MjSpec) -> None:
    """Add a sensor that counts the robot's contacts at every sub-step.

    The rollout of a period returns only sensor data per sub-step, not the contact list; this
    sensor (evaluated with the positions, after collision detection) finds exactly the contacts
    `Physics._robot_in_contact` looks for: any contact of a geom of the robot's body.
    """
    sensor = spec.add_sensor(
        name=CONTACT_SENSOR,
        type=mujoco.mjtSensor.mjSENS_CONTACT,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        objname=ROBOT_BODY,
    )
    sensor.intprm[:3] = [1, 0, 1]  # data "found" (how many contacts match), no reduction, 1 slot


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """`indices` as a slice where they are consecutive (basic indexing copies nothing)."""
    indices = np.asarray(indices)
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


@dataclasses.dataclass(frozen=True)
class DataViews:
    """Views of one MjData's arrays that `Physics.step` reads every control step.

    An MjData's arrays never move, but each attribute access builds a new view; these are
    built once per MjData.
    """

    data: mujoco.MjData
    warnings: np.ndarray  # data.warning.number
    qfrc_applied: np.ndarray
    xfrc_applied: np.ndarray
    qacc_warmstart: np.ndarray
    qpos: np.ndarray
    _cache: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, data: mujoco.MjData) -> DataViews:
        return cls(
            data=data,
            warnings=data.warning.number,
            qfrc_applied=data.qfrc_applied,
            xfrc_applied=data.xfrc_applied,
            qacc_warmstart=data.qacc_warmstart,
            qpos=data.qpos,
        )

    def substep_loop(self, layout: StepLayout, speed_limit: float) -> Any | None:
        """The compiled sub-step loop bound to this MjData (`substep_kernel.Loop`), or None
        where it is not built or turned off."""
        loop = self._cache.get("loop", self)
        if loop is self:  # not asked before
            loop = self._cache["loop"] = (
                substep_kernel.Loop(
                    layout.model,
                    self.data,
                    layout.actuators,
                    layout.dofs,
                    layout.contact_sensor,
                    mujoco.mjtWarning.mjWARN_BADQACC,
                    speed_limit,
                    saved_spec=SAVED_STATE_SPEC,
                )
                if substep_kernel.available()
                else None
            )
        return loop if substep_kernel.enabled() else None


@dataclasses.dataclass(frozen=True)
class RolloutBuffers:
    """The arrays one rollout of `nstep` sub-steps fills, allocated once and reused."""

    control: np.ndarray
    initial: np.ndarray
    warmstart: np.ndarray
    warnings: np.ndarray
    state: np.ndarray
    sensordata: np.ndarray


@dataclasses.dataclass(frozen=True)
class StepLayout:
    """What `Physics.step` looks up once per model."""

    model: mujoco.MjModel
    actuators: np.ndarray
    dofs: np.ndarray
    robot: int
    contact_sensor: int  # index into sensordata, -1 if the model has no such sensor
    state_size: int
    control_size: int
    qvel_columns: np.ndarray  # the robot's dofs within a rollout state row
    actuator_columns: slice | np.ndarray  # the actuators within a control row
    qvel_slice: slice | np.ndarray  # qvel_columns, as a slice where consecutive
    # qpos of joint_x, joint_y, joint_th, as a slice where consecutive (no fancy index)
    qpos_index: slice | np.ndarray
    _cache: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, model: mujoco.MjModel) -> StepLayout:
        dofs = joint_dof_addresses(model)
        sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, CONTACT_SENSOR)
        before_qvel = mujoco.mj_stateSize(
            model, mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
        )
        actuators = actuator_ids(model)
        # CONTROL_SPEC's row starts with ctrl, one column per actuator.
        return cls(
            model=model,
            actuators=actuators,
            dofs=dofs,
            robot=name_id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY),
            contact_sensor=int(model.sensor_adr[sensor]) if sensor >= 0 else -1,
            state_size=mujoco.mj_stateSize(model, STATE_SPEC),
            control_size=mujoco.mj_stateSize(model, CONTROL_SPEC),
            qvel_columns=before_qvel + dofs,
            actuator_columns=_as_slice(actuators),
            qvel_slice=_as_slice(before_qvel + dofs),
            qpos_index=_as_slice(joint_qpos_addresses(model)),
        )

    def views(self, data: mujoco.MjData) -> DataViews:
        """The views of `data` (built on first use, and again for another MjData)."""
        views = self._cache.get("views")
        if views is None or views.data is not data:
            views = self._cache["views"] = DataViews.of(data)
        return views

    def rollout_buffers(self, nstep: int) -> RolloutBuffers:
        """Buffers for a rollout of `nstep` sub-steps (one set per length, reused)."""
        key = ("rollout", nstep)
        buffers = self._cache.get(key)
        if buffers is None:
            buffers = self._cache[key] = RolloutBuffers(
                control=np.empty((1, nstep, self.control_size)),
                initial=np.empty((1, self.state_size)),
                warmstart=np.empty((1, self.model.nv)),
                warnings=np.empty(mujoco.MjData(self.model).warning.number.shape, dtype=np.int32),
                state=np.empty((1, nstep, self.state_size)),
                sensordata=np.empty((1, nstep, self.model.nsensordata)),
            )
        return buffers
