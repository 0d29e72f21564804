"""A control period's physics: the hot loop behind `priamos.sim.physics.Physics.step`.

The Physics holds the accessors (pose, regions, contacts) and the command being executed, as
dm_control's domains do; this module advances it. Three paths give the same trajectory bit for
bit: one compiled call (`priamos.sim.stepping.kernel`), one `mujoco.rollout` call where that is
not built, and the sub-steps one by one in Python where a sub-step callback must run. A period
that diverges is rolled back to its start and the Physics' `diverged` flag tells the task.
"""

from __future__ import annotations

from typing import Any

import mujoco as mj
import numpy as np

from priamos.sim.stepping.layout import (
    CONTROL_SPEC,
    STATE_SPEC,
    DataViews,
    StepLayout,
    rollout_runner,
)

# Joint speeds (m/s, rad/s) no servo-driven motion or collision of the base comes near: 25 times
# its top speed, still under 5 cm per 5 ms sub-step, so nothing can pass through a 0.15 m wall
# unnoticed. Faster means the simulation has gone wrong.
DIVERGED_SPEED = 10.0
_NO_OFFSET = np.zeros(3)  # start and target of the compiled loop when no command is running


def step(physics: Any, nstep: int = 1) -> None:
    """Advance a suite `Physics` by `nstep` sub-steps, moving the servo set-point along its
    current command.

    A diverging simulation does not raise: it is rolled back to the last good state and
    `diverged` is set, so that the task can end the episode cleanly. This is the hot loop
    of the suite: the period's set-points are computed at once and the sub-steps run in
    one compiled call of MuJoCo's mj_step (`priamos.sim.stepping.kernel`), which saves the starting
    state first, checks the speed and the robot's contact sensor (for collisions within
    the period) after each sub-step, and ends with the final mj_forward; where it
    is not built, in one `mujoco.rollout` call. With a sub-step callback, or a model
    without the contact sensor, they run one by one in Python. All three give the same
    trajectory bit for bit.
    """
    if physics.diverged:
        return
    model, data = physics.raw_model, physics.raw_data
    ids = physics._ids()
    views = ids.views(data)
    # Without a callback, and with the contact sensor, the period runs in one call.
    in_one_call = physics.substep_callback is None and ids.contact_sensor >= 0
    loop = views.substep_loop(ids, DIVERGED_SPEED) if in_one_call else None
    if loop is not None:
        # The state saved, the sub-steps and the final mj_forward, in one compiled call.
        touched, diverged = _compiled_period(physics, loop, nstep)
        if diverged:
            _roll_back(physics, loop.saved)
        else:
            physics._touched = touched
        return
    bad_before = views.warnings[mj.mjtWarning.mjWARN_BADQACC]
    setpoints = _period_setpoints(physics, nstep)
    outcome = _rollout(physics, setpoints, ids, views) if in_one_call else None
    if outcome is None:
        # Only the sub-step loop can stop mid-period; the rollout leaves the state as it
        # found it whenever it declines, so this is the period's start either way.
        saved = physics.get_state()
        outcome = _substeps(physics, setpoints, ids)
    touched, too_fast = outcome
    if too_fast or views.warnings[mj.mjtWarning.mjWARN_BADQACC] > bad_before:
        _roll_back(physics, saved)
        return
    mj.mj_forward(model, data)  # kinematics and contacts of the final state, for the sonar
    physics._touched = touched


def _roll_back(physics: Any, saved: np.ndarray) -> None:
    """Back to the period's start after it diverged (`diverged` tells the task)."""
    physics.set_state(saved)
    physics.forward()
    physics.diverged = True


def _period_setpoints(physics: Any, nstep: int) -> np.ndarray:
    """The set-points of the period's sub-steps, (nstep, actuators)."""
    model, data = physics.raw_model, physics.raw_data
    if physics._command is None:
        return np.tile(data.ctrl[physics._ids().actuators], (nstep, 1))
    return physics._command.period_setpoints(data.time, nstep, model.opt.timestep)


def _compiled_period(physics: Any, loop: Any, nstep: int) -> tuple[bool, bool]:
    """`_substeps` without a callback, and the final mj_forward, in one compiled call
    (`priamos.sim.stepping.kernel.Loop.period`, which saves the starting state in `loop.saved`):
    (robot touched anything, the period diverged); it stops where `_substeps` stops."""
    command = physics._command
    if command is None:  # the servos hold the set-points ctrl has
        return loop.period(None, _NO_OFFSET, _NO_OFFSET, nstep)
    blend = command.period_blend(physics.raw_data.time, nstep, physics.raw_model.opt.timestep)
    return loop.period(blend, command.start, command.target, nstep)


def _rollout(
    physics: Any, setpoints: np.ndarray, ids: StepLayout, views: DataViews
) -> tuple[bool, bool] | None:
    """Run the sub-steps in one call: (robot touched anything, robot too fast).

    None, with the state as it was, where the rollout would not do what `_substeps` does:
    it resets applied forces and equality activations it is not given, and it stops at
    the first MuJoCo warning where stepping on would continue from MuJoCo's reset; and
    None where the period diverged, so that `_substeps` rolls back from the same step.
    """
    model, data = physics.raw_model, physics.raw_data
    if views.qfrc_applied.any() or views.xfrc_applied.any():
        return None
    if model.neq and not np.array_equal(data.eq_active, model.eq_active0):
        return None
    nstep = len(setpoints)
    buffers = ids.rollout_buffers(nstep)
    # The operator's mocap pose is passed as a constant control column (the rollout would
    # otherwise reset it to the model's).
    control = buffers.control
    mj.mj_getState(model, data, control[0, 0], CONTROL_SPEC)
    control[0, 1:] = control[0, 0]
    control[0, :, ids.actuator_columns] = setpoints
    initial = buffers.initial
    mj.mj_getState(model, data, initial[0], STATE_SPEC)
    warmstart = buffers.warmstart
    warmstart[0] = views.qacc_warmstart
    warnings = buffers.warnings
    warnings[:] = views.warnings  # the rollout clears the counters
    state, sensordata = buffers.state, buffers.sensordata
    rollout_runner().rollout(
        [model],
        [data],
        initial,
        control,
        control_spec=CONTROL_SPEC,
        skip_checks=True,
        nstep=nstep,
        initial_warmstart=warmstart,
        state=state,
        sensordata=sensordata,
    )
    diverging = views.warnings.any()
    views.warnings[:] = warnings
    # MuJoCo flags only accelerations beyond 1e10; a robot this fast is already lost.
    if diverging or np.abs(state[0, :, ids.qvel_slice]).max() > DIVERGED_SPEED:
        # Rare: back to the period's start, and the sub-step loop finds the step where it
        # went wrong, so that the state rolled back to is the same as ever.
        mj.mj_setState(model, data, initial[0], STATE_SPEC)
        mj.mj_setState(model, data, control[0, 0], CONTROL_SPEC)
        views.qacc_warmstart[:] = warmstart[0]
        return None
    return bool(sensordata[0, :, ids.contact_sensor].any()), False


def _substeps(physics: Any, setpoints: np.ndarray, ids: StepLayout) -> tuple[bool, bool]:
    """Run the sub-steps one by one, with the callback; stops early when too fast."""
    model, data = physics.raw_model, physics.raw_data
    touched = False
    bad_before = data.warning[mj.mjtWarning.mjWARN_BADQACC].number
    for k, setpoint in enumerate(setpoints):
        data.ctrl[ids.actuators] = setpoint
        mj.mj_step(model, data)
        if physics.substep_callback is not None and k % physics.substep_callback_every == 0:
            physics.substep_callback()
        if data.ncon and not touched:
            touched = bool(np.any(model.geom_bodyid[data.contact.geom[: data.ncon]] == ids.robot))
        if np.abs(data.qvel[ids.dofs]).max() > DIVERGED_SPEED:
            return touched, True
        if data.warning[mj.mjtWarning.mjWARN_BADQACC].number > bad_before:
            return touched, False
    return touched, False
