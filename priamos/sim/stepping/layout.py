"""What a period's stepping looks up once per model: the state specs the rollout uses, the
robot's contact sensor, the views of MjData's arrays and the reused rollout buffers."""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

import priamos.sim.stepping.kernel as substep_kernel
from priamos.sim.lookup import (
    ROBOT_BODY,
    actuator_ids,
    joint_dof_addresses,
    joint_qpos_addresses,
    name_id,
)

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
