"""PRIAMOS domain: go around a corner (T, L) and dock, as dm-control tasks."""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable
from typing import Any

import mujoco as mj
import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers
from dm_env import specs

from priamos_mj import base as omnibase
from priamos_mj import sonar as sonar_model
from priamos_mj._physics import (
    CONTROL_SPEC,
    STATE_SPEC,
    DataViews,
    StepLayout,
    add_contact_sensor,
    name_id,
    require_finite,
    rollout_runner,
)
from priamos_mj.models import MODELS_DIR, SCENES
from priamos_mj.operator import OperatorConfig, follow, is_parked, operator_geoms
from priamos_mj.pose import set_pose

_DEFAULT_SAMPLE_PERIOD = 1.0  # s: the paper's 1 Hz sonar scans
_CORNER_TIME_LIMIT = 120.0  # s: about twice a demonstration
_DOCKING_TIME_LIMIT = 200.0
_INCLUDED = ("priamos.xml", "operator.xml")
# Joint speeds (m/s, rad/s) no servo-driven motion or collision of the base comes near: 25 times
# its top speed, still under 5 cm per 5 ms sub-step, so nothing can pass through a 0.15 m wall
# unnoticed. Faster means the simulation has gone wrong.
_DIVERGED_SPEED = 10.0
_NO_OFFSET = np.zeros(3)  # start and target of the compiled loop when no command is running

SUITE = containers.TaggedTasks()

# dm_control's `rewards.tolerance(..., sigmoid="gaussian", value_at_margin=0.1)` scale.
_GAUSSIAN_SCALE = float(np.sqrt(-2 * np.log(0.1)))


def gaussian_tolerance(x: float, lower: float, upper: float, margin: float) -> float:
    """`rewards.tolerance(x, (lower, upper), margin, "gaussian", 0.1)` for a scalar `x`, with
    the same operations in the same order (so the same bits), without its argument checks
    and array round trips: a reward is two of these per control step. The arithmetic is on
    Python floats (IEEE doubles, as numpy's scalars; ** is C's pow in both); the exponential
    stays numpy's, whose own implementation may differ from the math module's."""
    if lower <= x <= upper:
        return 1.0
    d = float(lower - x if x < lower else x - upper) / margin
    return float(np.exp(-0.5 * (d * _GAUSSIAN_SCALE) ** 2))


def cos_sin(angle: float) -> tuple[float, float]:
    """numpy's cosine and sine of `angle`, as Python floats (numpy's own implementation may
    differ from the math module's in the last bit, and trajectories are kept bit for bit)."""
    return float(np.cos(angle)), float(np.sin(angle))


def _wrap(angle: float) -> float:
    """`pose.wrap_angle` on one float: Python's float modulo is numpy's (both floor-mod)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def get_model_and_assets(scene: str) -> tuple[str, dict[str, bytes]]:
    """The MJCF string of a scene and the files it includes."""
    xml = SCENES[scene].read_text()
    assets = {name: (MODELS_DIR / name).read_bytes() for name in _INCLUDED}
    return xml, assets


def _make(
    scene: str,
    task_cls: type,
    task_kwargs: dict | None,
    environment_kwargs: dict | None,
    time_limit: float,
) -> control.Environment:
    physics = Physics.from_xml_string(*get_model_and_assets(scene))
    task = task_cls(**(task_kwargs or {}))
    environment_kwargs = dict(environment_kwargs or {})
    environment_kwargs.setdefault("time_limit", time_limit)
    return Environment(physics, task, control_timestep=task.sample_period, **environment_kwargs)


class Environment(control.Environment):
    """dm_control's Environment whose `observation_spec` agrees with `flat_observation=True`.

    dm_control flattens the observations but returns a task's own spec unchanged, so the spec
    would name `sonar` and `odometry` while the data holds one `observations` array.
    """

    def restart(self) -> None:
        """The next `step` starts a new episode, as after an episode's end (`reset` does too)."""
        self._reset_next_step = True

    def observation_spec(self) -> collections.OrderedDict:
        spec = super().observation_spec()
        if not self._flat_observation:
            return spec
        return collections.OrderedDict({control.FLAT_OBSERVATION_KEY: flat_spec(spec)})


def flat_spec(spec: collections.OrderedDict) -> specs.BoundedArray:
    """The spec of dm_control's `flatten_observation` of observations matching `spec`.

    Concatenated in the spec's key order (as `flatten_observation` does for an OrderedDict);
    bounds carried over, infinite where a part is unbounded.
    """
    lows, highs = [], []
    for part in spec.values():
        size = int(np.prod(part.shape))
        if isinstance(part, specs.BoundedArray):
            lows.append(np.broadcast_to(part.minimum, part.shape).ravel().astype(np.float64))
            highs.append(np.broadcast_to(part.maximum, part.shape).ravel().astype(np.float64))
        else:
            lows.append(np.full(size, -np.inf))
            highs.append(np.full(size, np.inf))
    dtype = np.result_type(*(part.dtype for part in spec.values()))
    return specs.BoundedArray(
        (sum(len(lo) for lo in lows),),
        dtype,
        np.concatenate(lows),
        np.concatenate(highs),
        name=control.FLAT_OBSERVATION_KEY,
    )


@SUITE.add("benchmarking", "training")
def corner_t(time_limit=_CORNER_TIME_LIMIT, random=None, environment_kwargs=None, **kwargs):
    """Drive up the corridor of the T-junction and around the corner into its east branch."""
    return _make("t_corner", Navigate, {"random": random, **kwargs}, environment_kwargs, time_limit)


@SUITE.add("benchmarking", "test")
def corner_l(time_limit=_CORNER_TIME_LIMIT, random=None, environment_kwargs=None, **kwargs):
    """Drive up the corridor and around the unknown L-shaped bend."""
    return _make("l_corner", Navigate, {"random": random, **kwargs}, environment_kwargs, time_limit)


@SUITE.add("benchmarking", "training")
def docking(time_limit=_DOCKING_TIME_LIMIT, random=None, environment_kwargs=None, **kwargs):
    """Enter the docking bay and stop, aligned, in front of the charging plate.

    Starts, as in the corners, within a robot-sized patch and +-10 degrees of a mark (the scene's
    `start_region`), where the demonstrations started too; `wide_start=True` draws them from the
    room's whole south half and +-30 degrees (`start_region_wide`), to measure how far a skill
    generalises beyond its demonstrations.
    """
    wide = kwargs.pop("wide_start", False)
    if not isinstance(wide, bool):
        raise ValueError(f"wide_start: expected True or False, got {wide!r}")
    start = {"start_site": "start_region_wide", "start_yaw_spread_deg": 30.0} if wide else {}
    kwargs = {"yaw_tolerance_deg": 5.0, **start, **kwargs}
    return _make("docking", Navigate, {"random": random, **kwargs}, environment_kwargs, time_limit)


ALL_TASKS = tuple(name for name, _ in SUITE.items())


def load(
    task_name: str, task_kwargs: dict | None = None, environment_kwargs: dict | None = None
) -> control.Environment:
    """Load a PRIAMOS task by name, e.g. `load("corner_t", task_kwargs={"random": 0})`."""
    if task_name not in SUITE:
        raise ValueError(f"unknown task {task_name!r}: expected one of {list(ALL_TASKS)}")
    return SUITE[task_name](environment_kwargs=environment_kwargs, **(task_kwargs or {}))


class Physics(mujoco.Physics):
    """Physics with accessors for the PRIAMOS base, its regions and its contacts."""

    _command: omnibase.OffsetCommand | None = None
    diverged: bool = False
    # Sub-steps asked of every Physics in this process, for `priamos bench`'s ratio of a whole
    # replication to the bare physics it ran (an integer add per control period).
    sub_steps_taken: int = 0
    # Whether the robot touched anything during the last `step` (a contact mid-period that is
    # gone by its end is still a collision).
    _touched: bool = False
    # The last goal_terms: ((site id, x, y, yaw), its answer), for a static site.
    _goal_terms_kept: tuple | None = None
    # Called every `substep_callback_every` sub-steps if set, e.g. an interactive viewer's sync.
    substep_callback: Callable[[], None] | None = None
    substep_callback_every: int = 10

    # The raw MjModel and MjData (dm_control's `.model.ptr` and `.data.ptr`, three properties
    # deep, read a dozen times per control step), set whenever dm_control loads new data.
    raw_model: mj.MjModel
    raw_data: mj.MjData
    # What is looked up once per model; forgotten with the model.
    _PER_MODEL = (
        "_ids_cache",
        "_site_ids",
        "_static_sites",
        "_goal_terms_kept",
        "_operator_table",
    )

    def _reload_from_data(self, data: wrapper.MjData) -> None:
        super()._reload_from_data(data)
        self.raw_model, self.raw_data = data.model.ptr, data.ptr
        for name in self._PER_MODEL:
            self.__dict__.pop(name, None)

    @classmethod
    def from_xml_string(cls, xml_string: str, assets: dict | None = None) -> Physics:
        """Compile a scene, adding the robot's contact sensor (see `add_contact_sensor`)."""
        files = dict(assets or {})
        include = {name: files.pop(name) for name in list(files) if name.endswith(".xml")}
        spec = mj.MjSpec.from_string(xml_string, include=include, assets=files or None)
        add_contact_sensor(spec)
        return cls.from_model(wrapper.MjModel(spec.compile()))

    def pose(self) -> np.ndarray:
        """The robot's (x, y, yaw), yaw wrapped: `get_pose`, with the ids looked up once."""
        return np.array(self._xy_yaw())

    def planar_qpos(self) -> np.ndarray:
        """qpos of joint_x, joint_y, joint_th (yaw unwrapped), a copy."""
        ids = self._ids()
        return ids.views(self.raw_data).qpos[ids.qpos_index].copy()

    def planar_floats(self) -> list[float]:
        """`planar_qpos()` as three Python floats (the per-step arithmetic runs on floats)."""
        ids = self._ids()
        return ids.views(self.raw_data).qpos[ids.qpos_index].tolist()

    def command_offset(self, offset: np.ndarray, duration: float) -> None:
        """Start executing a body-frame offset over the next `duration` seconds."""
        self._command = omnibase.plan_offset(self, offset, duration)

    def command_clipped_offset(
        self,
        offset: np.ndarray,
        duration: float,
        start: np.ndarray | None = None,
        heading: tuple[float, float] | None = None,
    ) -> None:
        """`command_offset` for an offset already checked and within the speed limits (the
        task's clipped action): `base.plan_offset`'s arithmetic without its checks. `start`
        (`planar_qpos()` now) and `heading` (the cosine and sine of its yaw) may be passed
        where the caller has them."""
        if start is None:
            start = self.planar_qpos()
        heading = heading if heading is not None else cos_sin(start[2])
        dx, dy, dalpha = np.asarray(offset, dtype=np.float64).tolist()
        self._command_planar(dx, dy, dalpha, duration, start, start.tolist(), heading)

    def _command_planar(
        self,
        dx: float,
        dy: float,
        dalpha: float,
        duration: float,
        start: np.ndarray,
        start_floats: list[float],
        heading: tuple[float, float],
    ) -> None:
        """`command_clipped_offset` on floats: `start` is `planar_qpos()`, `start_floats` its
        `tolist()`, `heading` the cosine and sine of its yaw."""
        c, s = heading
        x, y, yaw = start_floats
        # Python floats: the same IEEE operations as numpy's (start + delta), at a third of the
        # cost.
        target = np.array((x + (c * dx - s * dy), y + (s * dx + c * dy), yaw + dalpha))
        self._command = omnibase.OffsetCommand(
            start=start, target=target, t0=float(self.raw_data.time), duration=duration
        )

    def clear_command(self) -> None:
        """Forget any offset in progress (the servos hold the current set-point)."""
        self._command = None
        self.diverged = False
        self._touched = False

    def step(self, nstep: int = 1) -> None:
        """Advance `nstep` sub-steps, moving the servo set-point along the current command.

        A diverging simulation does not raise: it is rolled back to the last good state and
        `diverged` is set, so that the task can end the episode cleanly. This is the hot loop
        of the suite: the period's set-points are computed at once and the sub-steps run in
        one compiled call of MuJoCo's mj_step (`substep_kernel`), which saves the starting
        state first, checks the speed and the robot's contact sensor (for collisions within
        the period) after each sub-step, and ends with the final mj_forward; where it
        is not built, in one `mujoco.rollout` call. With a sub-step callback, or a model
        without the contact sensor, they run one by one in Python. All three give the same
        trajectory bit for bit.
        """
        Physics.sub_steps_taken += nstep  # all instances: what a benchmark compares against
        if self.diverged:
            return
        model, data = self.raw_model, self.raw_data
        ids = self._ids()
        views = ids.views(data)
        # Without a callback, and with the contact sensor, the period runs in one call.
        in_one_call = self.substep_callback is None and ids.contact_sensor >= 0
        loop = views.substep_loop(ids, _DIVERGED_SPEED) if in_one_call else None
        if loop is not None:
            # The state saved, the sub-steps and the final mj_forward, in one compiled call.
            touched, diverged = self._compiled_period(loop, nstep)
            if diverged:
                self._roll_back(loop.saved)
            else:
                self._touched = touched
            return
        bad_before = views.warnings[mj.mjtWarning.mjWARN_BADQACC]
        setpoints = self._period_setpoints(nstep)
        outcome = self._rollout(setpoints, ids, views) if in_one_call else None
        if outcome is None:
            # Only the sub-step loop can stop mid-period; the rollout leaves the state as it
            # found it whenever it declines, so this is the period's start either way.
            saved = self.get_state()
            outcome = self._substeps(setpoints, ids)
        touched, too_fast = outcome
        if too_fast or views.warnings[mj.mjtWarning.mjWARN_BADQACC] > bad_before:
            self._roll_back(saved)
            return
        mj.mj_forward(model, data)  # kinematics and contacts of the final state, for the sonar
        self._touched = touched

    def _roll_back(self, saved: np.ndarray) -> None:
        """Back to the period's start after it diverged (`diverged` tells the task)."""
        self.set_state(saved)
        self.forward()
        self.diverged = True

    def _period_setpoints(self, nstep: int) -> np.ndarray:
        """The set-points of the period's sub-steps, (nstep, actuators)."""
        model, data = self.raw_model, self.raw_data
        if self._command is None:
            return np.tile(data.ctrl[self._ids().actuators], (nstep, 1))
        return self._command.period_setpoints(data.time, nstep, model.opt.timestep)

    def _compiled_period(self, loop: Any, nstep: int) -> tuple[bool, bool]:
        """`_substeps` without a callback, and the final mj_forward, in one compiled call
        (`substep_kernel.Loop.period`, which saves the starting state in `loop.saved`): (robot
        touched anything, the period diverged); it stops where `_substeps` stops."""
        command = self._command
        if command is None:  # the servos hold the set-points ctrl has
            return loop.period(None, _NO_OFFSET, _NO_OFFSET, nstep)
        blend = command.period_blend(self.raw_data.time, nstep, self.raw_model.opt.timestep)
        return loop.period(blend, command.start, command.target, nstep)

    def _rollout(
        self, setpoints: np.ndarray, ids: StepLayout, views: DataViews
    ) -> tuple[bool, bool] | None:
        """Run the sub-steps in one call: (robot touched anything, robot too fast).

        None, with the state as it was, where the rollout would not do what `_substeps` does:
        it resets applied forces and equality activations it is not given, and it stops at
        the first MuJoCo warning where stepping on would continue from MuJoCo's reset; and
        None where the period diverged, so that `_substeps` rolls back from the same step.
        """
        model, data = self.raw_model, self.raw_data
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
        if diverging or np.abs(state[0, :, ids.qvel_slice]).max() > _DIVERGED_SPEED:
            # Rare: back to the period's start, and the sub-step loop finds the step where it
            # went wrong, so that the state rolled back to is the same as ever.
            mj.mj_setState(model, data, initial[0], STATE_SPEC)
            mj.mj_setState(model, data, control[0, 0], CONTROL_SPEC)
            views.qacc_warmstart[:] = warmstart[0]
            return None
        return bool(sensordata[0, :, ids.contact_sensor].any()), False

    def _substeps(self, setpoints: np.ndarray, ids: StepLayout) -> tuple[bool, bool]:
        """Run the sub-steps one by one, with the callback; stops early when too fast."""
        model, data = self.raw_model, self.raw_data
        touched = False
        bad_before = data.warning[mj.mjtWarning.mjWARN_BADQACC].number
        for k, setpoint in enumerate(setpoints):
            data.ctrl[ids.actuators] = setpoint
            mj.mj_step(model, data)
            if self.substep_callback is not None and k % self.substep_callback_every == 0:
                self.substep_callback()
            if data.ncon and not touched:
                touched = bool(
                    np.any(model.geom_bodyid[data.contact.geom[: data.ncon]] == ids.robot)
                )
            if np.abs(data.qvel[ids.dofs]).max() > _DIVERGED_SPEED:
                return touched, True
            if data.warning[mj.mjtWarning.mjWARN_BADQACC].number > bad_before:
                return touched, False
        return touched, False

    def _ids(self) -> StepLayout:
        """Ids and sizes the step needs, looked up once per model."""
        ids = getattr(self, "_ids_cache", None)
        if ids is None:
            ids = self._ids_cache = StepLayout.of(self.raw_model)
        return ids

    def _site_id(self, site: str) -> int:
        """The id of a named site, looked up once per model (several calls per control step)."""
        model = self.raw_model
        cache = getattr(self, "_site_ids", None)
        if cache is None or cache[0] is not model:
            cache = self._site_ids = (model, {})
        sid = cache[1].get(site)
        if sid is None:
            sid = cache[1][site] = name_id(model, mj.mjtObj.mjOBJ_SITE, site)
        return sid

    def _xy_yaw(self) -> tuple[float, float, float]:
        """`get_pose(self)`, with the qpos addresses looked up once per model."""
        ids = self._ids()
        x, y, th = ids.views(self.raw_data).qpos[ids.qpos_index].tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise FloatingPointError(f"the robot's pose is not finite: {(x, y, th)}")
        return x, y, _wrap(th)

    def in_region(self, site: str, yaw_tolerance: float | None = None) -> bool:
        """Whether the robot's centre lies in the box site `site` (and its heading within
        `yaw_tolerance` rad of the site's x axis, if given)."""
        inside, _, yaw_error = self.goal_terms(site)
        return inside and (yaw_tolerance is None or abs(yaw_error) <= yaw_tolerance)

    def goal_terms(self, site: str) -> tuple[bool, float, float]:
        """`in_region(site)`, `distance_to(site)` and `yaw_error(site)` from one reading of the
        pose (the same operations, so the same values)."""
        sid = self._site_id(site)
        x, y, yaw = self._xy_yaw()
        # The reward and the termination both ask, from the same pose: the second is the
        # first's answer, where the site cannot have moved (it is welded to the world).
        key = (sid, x, y, yaw)
        kept = self._goal_terms_kept
        if kept is not None and kept[0] == key:
            return kept[1]
        site = self._static_site(sid)
        if site is None:  # a site that may move: read where it is now, keep nothing
            data = self.raw_data
            site = _SiteFrame.of(data.site_xpos[sid], data.site_xmat[sid], self.raw_model, sid)
            return self._goal_terms(site, x, y, yaw)
        terms = self._goal_terms(site, x, y, yaw)
        self._goal_terms_kept = (key, terms)
        return terms

    @staticmethod
    def _goal_terms(site: _SiteFrame, x: float, y: float, yaw: float) -> tuple[bool, float, float]:
        cx, cy = site.centre_xy
        dx, dy = x - cx, y - cy
        inside = site.contains(dx, dy)
        offset = np.array((dx, dy))
        # np.linalg.norm's own arithmetic: numpy's dot (fused multiply-adds on some CPUs),
        # then a square root (correctly rounded in both numpy and the math module).
        distance = math.sqrt(offset.dot(offset))
        return inside, distance, _wrap(yaw - site.yaw)

    def _site_is_static(self, sid: int) -> bool:
        """Whether site `sid` is welded to the world (no joint, not mocap): it never moves."""
        model = self.raw_model
        return bool(model.body_weldid[model.site_bodyid[sid]] == 0)

    def _static_site(self, sid: int) -> _SiteFrame | None:
        """Site `sid`'s pose and size, read once per model where the site never moves."""
        model = self.raw_model
        cache = getattr(self, "_static_sites", None)
        if cache is None or cache[0] is not model:
            cache = self._static_sites = (model, {})
        if sid not in cache[1]:
            frame = None
            if self._site_is_static(sid):
                # Its pose does not depend on the state: MuJoCo's kinematics of any state give
                # it (a fresh MjData's, so that this does not depend on when it is first asked).
                scratch = mj.MjData(model)
                mj.mj_kinematics(model, scratch)
                frame = _SiteFrame.of(scratch.site_xpos[sid], scratch.site_xmat[sid], model, sid)
            cache[1][sid] = frame
        return cache[1][sid]

    def yaw_error(self, site: str) -> float:
        """The robot's heading minus the site's x-axis heading, wrapped (rad)."""
        return _wrap(self._xy_yaw()[2] - self._site_yaw(self._site_id(site)))

    def site_yaw(self, site: str) -> float:
        """Heading (rad) of the x axis of a site."""
        return self._site_yaw(self._site_id(site))

    def _site_yaw(self, sid: int) -> float:
        frame = self.raw_data.site_xmat[sid]  # row-major 3x3: [3] is (1, 0), [0] is (0, 0)
        return float(np.arctan2(frame[3], frame[0]))

    def site_pose(self, site: str) -> np.ndarray:
        """(x, y, yaw) of a site."""
        sid = self._site_id(site)
        return np.array([*self.raw_data.site_xpos[sid][:2], self._site_yaw(sid)])

    def distance_to(self, site: str) -> float:
        """Planar distance (m) from the robot's centre to a site's centre."""
        x, y, _ = self._xy_yaw()
        centre = self.raw_data.site_xpos[self._site_id(site)]
        return float(np.linalg.norm(np.array([x - centre[0], y - centre[1]])))

    def is_operator_geom(self, geoms: np.ndarray) -> np.ndarray:
        """`np.isin(geoms, operator_geoms(self))` for geom ids, -1 (no geom) included: a table
        per model looked up (privileged() asks every step)."""
        table = getattr(self, "_operator_table", None)
        if table is None:
            # One entry per geom and a last one, False, that id -1 reads.
            table = np.zeros(self.raw_model.ngeom + 1, dtype=bool)
            table[operator_geoms(self)] = True
            self._operator_table = table
        return table[np.asarray(geoms, dtype=np.int64)]

    def collided(self) -> bool:
        """Whether any geom of the robot is in contact with anything, or was at any sub-step
        of the last `step`."""
        return self._touched or self._robot_in_contact()

    def _robot_in_contact(self) -> bool:
        data = self.raw_data
        ncon = data.ncon
        if ncon == 0:
            return False
        bodies = self.raw_model.geom_bodyid[data.contact.geom[:ncon]]
        return bool(np.any(bodies == self._ids().robot))


@dataclasses.dataclass(frozen=True)
class _SiteFrame:
    """A site's centre, frame (row-major 3x3), half-sizes and heading: copies, as `goal_terms`
    reads them."""

    centre: np.ndarray
    frame: np.ndarray
    half: np.ndarray
    yaw: float
    centre_xy: tuple[float, float] = dataclasses.field(init=False)
    # (frame[0][i], frame[1][i], half[i]) for the site's x and y axes (i = 0, 1)
    _axes: tuple = dataclasses.field(init=False, repr=False)

    # A point this near (m) to the box's side is decided by numpy's arithmetic: above it, the
    # float sums below and numpy's (a few roundings of metre-sized terms apart, under 1e-14
    # m) cannot fall on different sides.
    _NEAR_SIDE = 1e-9

    def __post_init__(self) -> None:
        f = self.frame.tolist()
        axes = tuple((f[0][i], f[1][i], float(self.half[i])) for i in (0, 1))
        object.__setattr__(self, "centre_xy", (float(self.centre[0]), float(self.centre[1])))
        object.__setattr__(self, "_axes", axes)

    @classmethod
    def of(cls, xpos: np.ndarray, xmat: np.ndarray, model: mj.MjModel, sid: int) -> _SiteFrame:
        # row-major 3x3: [3] is (1, 0), [0] is (0, 0)
        yaw = float(np.arctan2(xmat[3], xmat[0]))
        return cls(xpos.copy(), xmat.reshape(3, 3).copy(), model.site_size[sid].copy(), yaw)

    def contains(self, dx: float, dy: float) -> bool:
        """Whether the point (dx, dy) from the centre, at the centre's height, lies in the box:
        `frame.T @ offset` within the half-sizes, as numpy decides it. The point's local
        coordinates are summed on floats; where one lies within `_NEAR_SIDE` of a side,
        numpy's product decides, so that the answer is numpy's bit for bit."""
        for fx, fy, half in self._axes:
            margin = abs(fx * dx + fy * dy) - half
            if abs(margin) <= self._NEAR_SIDE:
                local = self.frame.T @ np.array((dx, dy, 0.0))
                return not (abs(local[0]) > self.half[0] or abs(local[1]) > self.half[1])
            if margin > 0:
                return False
        return True


class Navigate(base.Task):
    """Reach the scene's `goal_region` site from a random pose in its `start_region` site.

    Action: the body-frame offset (Dx [m], Dy [m], Dalpha [rad]) for one sample period,
    bounded by the base's speed limits; executed smoothly within the period.
    Observation: `sonar` (24 readings, m) and `odometry` (the body-frame offset actually
    executed during the last period). The true pose is not observed; `privileged(physics)`
    gives it to teachers and evaluators.
    Reward: in [0, 1], 1 inside the goal region (with heading), decaying with distance.
    Termination: reaching the goal (discount 0), a collision (discount 0), a diverging
    simulation (discount 0); the time limit ends with discount 1. With `end_at_goal=False`
    (`task_kwargs={"end_at_goal": False}`) reaching the goal does not end the episode, so that a
    skill's own termination criterion t_S must (application and refinement); the reward still
    says 1 in the goal.
    """

    def __init__(
        self,
        random: Any = None,
        sample_period: float = _DEFAULT_SAMPLE_PERIOD,
        yaw_tolerance_deg: float = 35.0,
        start_yaw_spread_deg: float = 10.0,
        start_site: str = "start_region",
        start_scale: float = 1.0,
        operator: OperatorConfig | None = None,
        sonar_config: sonar_model.SonarConfig | None = None,
        end_at_goal: bool = True,
    ) -> None:
        if not isinstance(end_at_goal, bool):
            raise ValueError(f"end_at_goal: expected True or False, got {end_at_goal!r}")
        self.end_at_goal = end_at_goal
        if not (np.isfinite(sample_period) and sample_period > 0):
            raise ValueError(f"sample_period must be a positive number of s, got {sample_period}")
        self.sample_period = float(sample_period)
        self.yaw_tolerance = np.deg2rad(yaw_tolerance_deg)
        self.start_yaw_spread = np.deg2rad(start_yaw_spread_deg)
        self.start_site = str(start_site)
        if not (
            isinstance(start_scale, int | float) and np.isfinite(start_scale) and start_scale > 0
        ):
            raise ValueError(f"start_scale: expected a finite factor > 0, got {start_scale!r}")
        # Scales the start region's half-sizes and the heading spread alike (1: as the scene has
        # them), to measure how success changes when the start spread halves or doubles.
        self.start_scale = float(start_scale)
        self.operator = operator or OperatorConfig(enabled=False)
        self.sonar_config = sonar_config or sonar_model.DEFAULT_CONFIG
        self._bounds = omnibase.offset_bounds(self.sample_period)
        self._lower = -self._bounds
        self._limits = tuple(zip(self._lower.tolist(), self._bounds.tolist(), strict=True))
        self._scan: sonar_model.Scan | None = None
        self._odometry = np.zeros(3)
        self._pose_before = [0.0, 0.0, 0.0]  # planar_floats() at the period's start
        self._heading_before = (1.0, 0.0)  # cos_sin of its yaw
        super().__init__(random=random)

    def reseed(self, random: int | None) -> None:
        """The random state `Navigate(random=random)` starts with (dm_control's Task turns a
        seed into a RandomState): the environment runs on as one loaded with that seed."""
        self._random = np.random.RandomState(random)

    # -- episode ------------------------------------------------------------------------
    def initialize_episode(self, physics: Physics) -> None:
        """Place the robot at a random pose in the start region; read the sonar once."""
        physics.clear_command()
        sid = physics.model.name2id(self.start_site, "site")
        centre = physics.data.site_xpos[sid]
        frame = physics.data.site_xmat[sid].reshape(3, 3)
        half = physics.model.site_size[sid][:2] * self.start_scale
        local = self.random.uniform(-half, half)
        x, y = centre[:2] + frame[:2, :2] @ local
        spread = self.start_yaw_spread * self.start_scale
        yaw = physics.site_yaw(self.start_site) + self.random.uniform(-spread, spread)
        set_pose(physics, x, y, yaw)
        # base.Task.initialize_episode calls after_step: odometry from this pose (zero), one scan.
        self._pose_before = physics.planar_floats()
        self._heading_before = cos_sin(self._pose_before[2])
        super().initialize_episode(physics)

    def before_step(self, action: np.ndarray, physics: Physics) -> None:
        """Start executing the offset; NaN or infinite actions are refused."""
        dx, dy, dalpha = require_finite("action (Dx, Dy, Dalpha)", action, 3).tolist()
        # np.clip's values: max with the lower bound, then min with the upper (the bounds are
        # not zero, so no sign of a zero can differ), on floats.
        (lo_x, hi_x), (lo_y, hi_y), (lo_a, hi_a) = self._limits
        dx, dy = min(max(dx, lo_x), hi_x), min(max(dy, lo_y), hi_y)
        dalpha = min(max(dalpha, lo_a), hi_a)
        start = physics.planar_qpos()
        self._pose_before = start_floats = start.tolist()
        self._heading_before = heading = cos_sin(start[2])
        physics._command_planar(dx, dy, dalpha, self.sample_period, start, start_floats, heading)

    def after_step(self, physics: Physics) -> None:
        """Let the operator catch up, then scan once (the sonar's 1 Hz cycle)."""
        if self.operator.enabled or not is_parked(physics):
            follow(physics, self.operator)
        x, y, yaw = physics.planar_floats()
        x0, y0, yaw0 = self._pose_before
        dx, dy, dalpha = x - x0, y - y0, yaw - yaw0
        c, s = self._heading_before  # the frame at the period's start
        self._odometry = np.array([c * dx + s * dy, -s * dx + c * dy, dalpha])
        self._scan = sonar_model.scan(physics, self.random, self.sonar_config)

    # -- specs ----------------------------------------------------------------------------
    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """Body-frame offset per sample period: Dx [m], Dy [m], Dalpha [rad].

        An action outside these bounds is clipped to them (the base's speed limits), as a
        real base's controller would saturate; NaN, infinite, string or boolean actions are
        refused with a ValueError.
        """
        return specs.BoundedArray(
            shape=(3,),
            dtype=np.float64,
            minimum=-self._bounds,
            maximum=self._bounds,
            name="offset_dx_m_dy_m_dalpha_rad",
        )

    def observation_spec(self, physics: Physics) -> collections.OrderedDict:
        """`sonar` (24,) float64 in [0, max_range] (MAX_RANGE by default); `odometry` (3,)."""
        return collections.OrderedDict(
            sonar=specs.BoundedArray(
                (sonar_model.NUM_SENSORS,),
                np.float64,
                0.0,
                self.sonar_config.max_range,
                name="sonar",
            ),
            odometry=specs.Array((3,), np.float64, name="odometry"),
        )

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """The sonar scan of this step and the odometry of the last period (fresh copies)."""
        return collections.OrderedDict(
            sonar=self._scan.readings.copy(), odometry=self._odometry.copy()
        )

    # -- outcome --------------------------------------------------------------------------
    def success(self, physics: Physics) -> bool:
        """Whether the robot is in the goal region with the goal's heading."""
        return physics.in_region("goal_region", self.yaw_tolerance)

    def get_reward(self, physics: Physics) -> float:
        """1 in the goal region with the right heading, decaying smoothly with distance."""
        inside, distance, yaw_error = physics.goal_terms("goal_region")
        yaw_error = abs(yaw_error)
        if inside and yaw_error <= self.yaw_tolerance:  # success(), from the same pose
            return 1.0
        near = gaussian_tolerance(distance, 0.0, 0.1, 5.0)
        aligned = gaussian_tolerance(yaw_error, 0.0, self.yaw_tolerance, np.pi)
        return float(near * (0.5 + 0.5 * aligned)) * 0.99

    def get_termination(self, physics: Physics) -> float | None:
        """0 on success (if `end_at_goal`), collision or divergence; None otherwise (time limit:
        dm_control's 1)."""
        if physics.diverged or physics.collided():
            return 0.0
        if self.end_at_goal and self.success(physics):
            return 0.0
        return None

    def privileged(self, physics: Physics) -> dict[str, Any]:
        """What a teacher or an evaluator may know and a learner may not."""
        return {
            "pose": physics.pose(),
            "goal": physics.site_pose("goal_region"),
            "success": self.success(physics),
            "collision": physics.collided(),
            "diverged": physics.diverged,
            "echo_geoms": self._scan.echo_geoms.copy(),
            "operator_sensors": physics.is_operator_geom(self._scan.echo_geoms),
        }


def positioning_accuracy(task_name: str) -> float:
    """The task's positioning accuracy (m): the smaller half-extent of its goal region.

    One number per task, the one its goal region uses and that learning gives t_S (Section 5:
    "the desired positioning accuracy"), so that the skill's goal and the task's agree.
    """
    physics = load(task_name).physics
    sid = physics.model.name2id("goal_region", "site")
    return float(physics.model.site_size[sid][:2].min())


def privileged(env: control.Environment) -> dict[str, Any]:
    """The privileged state of a suite environment (true pose, goal, echo sources)."""
    return env.task.privileged(env.physics)
