"""The suite's control step as it was before `priamos bench`'s second speed step, kept whole.

`priamos bench` times it beside the current step, interleaved repeat by repeat on the same
states (the two give the same trajectories bit for bit, which `tests/experiments/
test_bench_reference.py` checks), so that every "before" figure comes from the same run as its
"after". `before(env)` turns a suite environment into this version of itself: its Physics and
its task get the methods below (and the sonar scan of `priamos.sim.sonar.reference`); nothing
else changes. Not for use outside the benchmark and its tests.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import mujoco
import mujoco as mj
import numpy as np
from dm_control.rl import control
from dm_control.utils import rewards

from priamos.data.angles import wrap_angle
from priamos.sim.lookup import name_id, raw
from priamos.sim.operator import _PARKED, OPERATOR_BODY, OperatorConfig
from priamos.sim.pose import get_pose
from priamos.sim.sonar import reference as sonar_reference
from priamos.sim.stepping import period
from priamos.sim.stepping.layout import CONTROL_SPEC, STATE_SPEC, StepLayout, rollout_runner
from priamos.sim.stepping.period import DIVERGED_SPEED
from priamos.sim.suite import Navigate, Physics


class BeforePhysics(Physics):
    """`suite.Physics` with the step and the region checks as they were."""

    def step(self, nstep: int = 1) -> None:
        """Advance `nstep` sub-steps, moving the servo set-point along the current command.

        A diverging simulation does not raise: it is rolled back to the last good state and
        `diverged` is set, so that the task can end the episode cleanly. This is the hot loop
        of the suite: the period's set-points are computed at once and the sub-steps run in
        one `mujoco.rollout` call, which also returns every sub-step's state (for the speed
        check) and the robot's contact sensor (for collisions within the period). With a
        sub-step callback, or a model without the contact sensor, they run one by one.
        """
        Physics.sub_steps_taken += nstep  # all instances: what a benchmark compares against
        Physics.simulated_seconds += nstep * self.model.ptr.opt.timestep
        if self.diverged:
            return
        model, data = self.model.ptr, self.data.ptr
        ids = self._ids()
        saved = self.get_state()
        bad_before = data.warning[mj.mjtWarning.mjWARN_BADQACC].number
        if self._command is None:
            setpoints = np.tile(data.ctrl[ids.actuators], (nstep, 1))
        else:
            times = data.time + model.opt.timestep * np.arange(1, nstep + 1)
            setpoints = self._command.setpoint(times)
        outcome = None
        if self.substep_callback is None and ids.contact_sensor >= 0:
            outcome = self._rollout(setpoints, ids)
        touched, too_fast = outcome or period._substeps(self, setpoints, ids)
        if too_fast or data.warning[mj.mjtWarning.mjWARN_BADQACC].number > bad_before:
            self.set_state(saved)
            self.forward()
            self.diverged = True
            return
        mj.mj_forward(model, data)  # kinematics and contacts of the final state, for the sonar
        self._touched = touched

    def _rollout(self, setpoints: np.ndarray, ids: StepLayout) -> tuple[bool, bool] | None:
        """Run the sub-steps in one call: (robot touched anything, robot too fast).

        None, with the state as it was, where the rollout would not do what `_substeps` does:
        it resets applied forces and equality activations it is not given, and it stops at
        the first MuJoCo warning where stepping on would continue from MuJoCo's reset; and
        None where the period diverged, so that `_substeps` rolls back from the same step.
        """
        model, data = self.model.ptr, self.data.ptr
        if data.qfrc_applied.any() or data.xfrc_applied.any():
            return None
        if model.neq and not np.array_equal(data.eq_active, model.eq_active0):
            return None
        nstep = len(setpoints)
        # The operator's mocap pose is passed as a constant control column (the rollout would
        # otherwise reset it to the model's).
        control = np.empty((1, nstep, ids.control_size))
        mj.mj_getState(model, data, control[0, 0], CONTROL_SPEC)
        control[0, 1:] = control[0, 0]
        control[0][:, ids.actuators] = setpoints
        initial = np.empty((1, ids.state_size))
        mj.mj_getState(model, data, initial[0], STATE_SPEC)
        warmstart = data.qacc_warmstart.reshape(1, -1).copy()
        warnings = data.warning.number.copy()  # the rollout clears the counters
        state = np.empty((1, nstep, ids.state_size))
        sensordata = np.empty((1, nstep, model.nsensordata))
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
        diverging = data.warning.number.any()
        data.warning.number[:] = warnings
        # MuJoCo flags only accelerations beyond 1e10; a robot this fast is already lost.
        if diverging or np.abs(state[0][:, ids.qvel_columns]).max() > DIVERGED_SPEED:
            # Rare: back to the period's start, and the sub-step loop finds the step where it
            # went wrong, so that the state rolled back to is the same as ever.
            mj.mj_setState(model, data, initial[0], STATE_SPEC)
            mj.mj_setState(model, data, control[0, 0], CONTROL_SPEC)
            data.qacc_warmstart[:] = warmstart[0]
            return None
        return bool(sensordata[0, :, ids.contact_sensor].any()), False

    def in_region(self, site: str, yaw_tolerance: float | None = None) -> bool:
        """Whether the robot's centre lies in the box site `site` (and its heading within
        `yaw_tolerance` rad of the site's x axis, if given)."""
        sid = name_id(self.model.ptr, mj.mjtObj.mjOBJ_SITE, site)
        x, y, _ = get_pose(self)
        centre = self.data.site_xpos[sid]
        frame = self.data.site_xmat[sid].reshape(3, 3)
        local = frame.T @ (np.array([x, y, centre[2]]) - centre)
        half = self.model.site_size[sid]
        if np.any(np.abs(local[:2]) > half[:2]):
            return False
        return yaw_tolerance is None or abs(self.yaw_error(site)) <= yaw_tolerance

    def yaw_error(self, site: str) -> float:
        """The robot's heading minus the site's x-axis heading, wrapped (rad)."""
        return float(wrap_angle(get_pose(self)[2] - self.site_yaw(site)))

    def site_yaw(self, site: str) -> float:
        """Heading (rad) of the x axis of a site."""
        sid = name_id(self.model.ptr, mj.mjtObj.mjOBJ_SITE, site)
        frame = self.data.site_xmat[sid].reshape(3, 3)
        return float(np.arctan2(frame[1, 0], frame[0, 0]))

    def site_pose(self, site: str) -> np.ndarray:
        """(x, y, yaw) of a site."""
        sid = name_id(self.model.ptr, mj.mjtObj.mjOBJ_SITE, site)
        return np.array([*self.data.site_xpos[sid][:2], self.site_yaw(site)])

    def distance_to(self, site: str) -> float:
        """Planar distance (m) from the robot's centre to a site's centre."""
        return float(np.linalg.norm(self.pose()[:2] - self.site_pose(site)[:2]))


class BeforeNavigate(Navigate):
    """`suite.Navigate` with the per-step methods as they were."""

    def before_step(self, action: np.ndarray, physics: Physics) -> None:
        """Start executing the offset; NaN or infinite actions are refused."""
        action = _require_finite("action (Dx, Dy, Dalpha)", action, 3)
        self._action = np.clip(action, -self._bounds, self._bounds)
        self._pose_before = physics.planar_qpos()
        physics.command_offset(self._action, self.sample_period)

    def after_step(self, physics: Physics) -> None:
        """Let the operator catch up, then scan once (the sonar's 1 Hz cycle)."""
        _follow(physics, self.operator)
        delta = physics.planar_qpos() - self._pose_before
        c, s = np.cos(self._pose_before[2]), np.sin(self._pose_before[2])
        self._odometry = np.array(
            [c * delta[0] + s * delta[1], -s * delta[0] + c * delta[1], delta[2]]
        )
        self._scan = sonar_reference.scan(physics, self.random, self.sonar_config)

    def success(self, physics: Physics) -> bool:
        """Whether the robot is in the goal region with the goal's heading."""
        return physics.in_region("goal_region", self.yaw_tolerance)

    def get_reward(self, physics: Physics) -> float:
        """1 in the goal region with the right heading, decaying smoothly with distance."""
        near = rewards.tolerance(
            physics.distance_to("goal_region"),
            bounds=(0.0, 0.1),
            margin=5.0,
            sigmoid="gaussian",
            value_at_margin=0.1,
        )
        aligned = rewards.tolerance(
            abs(physics.yaw_error("goal_region")),
            bounds=(0.0, self.yaw_tolerance),
            margin=np.pi,
            sigmoid="gaussian",
            value_at_margin=0.1,
        )
        return 1.0 if self.success(physics) else float(near * (0.5 + 0.5 * aligned)) * 0.99

    def get_termination(self, physics: Physics) -> float | None:
        """0 on success (if `end_at_goal`), collision or divergence; None otherwise (time limit:
        dm_control's 1)."""
        if physics.diverged or physics.collided():
            return 0.0
        if self.end_at_goal and self.success(physics):
            return 0.0
        return None


def before(env: control.Environment) -> control.Environment:
    """`env` (from `suite.load`) with the control step as it was; returned for chaining."""
    env.physics.__class__ = BeforePhysics
    env.task.__class__ = BeforeNavigate
    return env


def _mocap_id_lookup(model: mujoco.MjModel) -> int:
    body = name_id(model, mujoco.mjtObj.mjOBJ_BODY, OPERATOR_BODY)
    mocap = int(model.body_mocapid[body])
    if mocap < 0:
        raise ValueError(f"body {OPERATOR_BODY!r} must be a mocap body")
    return mocap


def _follow(physics: Any, config: OperatorConfig) -> None:
    """Put the operator at its offset beside the robot's current pose (or park it if disabled)."""
    model, data = raw(physics)
    mocap = _mocap_id_lookup(model)
    if not config.enabled:
        data.mocap_pos[mocap] = _PARKED
    else:
        x, y, yaw = get_pose(physics)
        c, s = np.cos(yaw), np.sin(yaw)
        ox, oy = config.offset
        data.mocap_pos[mocap] = (x + c * ox - s * oy, y + s * ox + c * oy, 0.0)
        data.mocap_quat[mocap] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    mujoco.mj_kinematics(model, data)


def _require_finite(name: str, values: Any, size: int) -> np.ndarray:
    """Return `values` as a float64 array of `size`, or raise naming the input.

    Numbers only: strings and booleans are refused, not converted.
    """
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


_SWAPPED = {
    Physics: ("step", "_rollout", "in_region", "yaw_error", "site_yaw", "site_pose", "distance_to"),
    Navigate: ("before_step", "after_step", "success", "get_reward", "get_termination"),
}
_BEFORE = {Physics: BeforePhysics, Navigate: BeforeNavigate}
_ABSENT = object()  # a method the current class has not (`_rollout`): set in the block only


@contextlib.contextmanager
def everywhere() -> Iterator[None]:
    """Every suite environment, wherever it is made, steps as before within the block (for
    timing a whole replication both ways)."""
    saved = {
        (cls, name): cls.__dict__.get(name, _ABSENT)
        for cls, names in _SWAPPED.items()
        for name in names
    }
    try:
        for cls, names in _SWAPPED.items():
            for name in names:
                setattr(cls, name, _BEFORE[cls].__dict__[name])
        yield
    finally:
        for (cls, name), method in saved.items():
            if method is _ABSENT:
                delattr(cls, name)
            else:
                setattr(cls, name, method)
