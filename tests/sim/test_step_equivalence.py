"""The suite's fast step (one compiled loop, or one rollout, per control period) against a
plain sub-step loop.

`reference_step` is `Physics.step` as it was before the rollout: per sub-step the set-point,
`mj_step`, the contact list and the speed check. For the same seed and the same actions both
must give bit-identical observations, rewards, discounts and physics states.
"""

from __future__ import annotations

import types

import mujoco as mj
import numpy as np
import pytest

from priamos.sim import suite
from priamos.sim.lookup import ROBOT_BODY, actuator_ids, joint_dof_addresses, name_id
from priamos.sim.operator import OperatorConfig
from priamos.sim.stepping import kernel as substep_kernel

DIVERGED_SPEED = 10.0


def reference_step(self: suite.Physics, nstep: int = 1) -> None:
    """The straightforward loop: every sub-step sets the control, steps and checks."""
    if self.diverged:
        return
    model, data = self.model.ptr, self.data.ptr
    actuators, dofs = actuator_ids(model), joint_dof_addresses(model)
    robot = name_id(model, mj.mjtObj.mjOBJ_BODY, ROBOT_BODY)
    saved = self.get_state()
    bad_before = data.warning[mj.mjtWarning.mjWARN_BADQACC].number
    setpoints = None
    if self._command is not None:
        times = data.time + model.opt.timestep * np.arange(1, nstep + 1)
        setpoints = self._command.setpoint(times)
    touched = False
    for k in range(nstep):
        if setpoints is not None:
            data.ctrl[actuators] = setpoints[k]
        mj.mj_step(model, data)
        if data.ncon and not touched:
            touched = bool(np.any(model.geom_bodyid[data.contact.geom[: data.ncon]] == robot))
        too_fast = np.abs(data.qvel[dofs]).max() > DIVERGED_SPEED
        if too_fast or data.warning[mj.mjtWarning.mjWARN_BADQACC].number > bad_before:
            self.set_state(saved)
            self.forward()
            self.diverged = True
            return
    mj.mj_forward(model, data)
    self._touched = touched


@pytest.fixture(params=["compiled", "rollout"])
def sub_steps(request):
    """Each test below twice: the compiled sub-step loop, and MuJoCo's rollout."""
    if request.param == "compiled" and not substep_kernel.available():
        pytest.skip(substep_kernel.status())
    old = substep_kernel.set_enabled(request.param == "compiled")
    yield request.param
    substep_kernel.set_enabled(old)


def pair(task: str, seed: int, operator: bool = True):
    """The same task twice: the suite's step, and the reference loop."""
    kwargs = {"random": seed, "operator": OperatorConfig(enabled=operator)}
    fast, slow = suite.load(task, dict(kwargs)), suite.load(task, dict(kwargs))
    slow.physics.step = types.MethodType(reference_step, slow.physics)
    return fast, slow


def physics_state(env) -> dict[str, np.ndarray]:
    data = env.physics.data.ptr
    return {
        "time": np.array([data.time]),
        "qpos": data.qpos.copy(),
        "qvel": data.qvel.copy(),
        "qacc_warmstart": data.qacc_warmstart.copy(),
        "ctrl": data.ctrl.copy(),
        "mocap_pos": data.mocap_pos.copy(),
        "warnings": data.warning.number.copy(),
        "flags": np.array([env.physics._touched, env.physics.diverged]),
    }


def assert_identical(a, b, where: str) -> None:
    assert a.step_type == b.step_type, where
    assert a.reward == b.reward and a.discount == b.discount, where
    for key in a.observation:
        np.testing.assert_array_equal(a.observation[key], b.observation[key], err_msg=where)


def run_both(task: str, seed: int, steps: int, operator: bool = True) -> int:
    """Drive both with the same random actions; returns how many steps had a contact that
    was gone by the end of the period."""
    fast, slow = pair(task, seed, operator)
    spec = fast.action_spec()
    rng = np.random.default_rng(seed)
    a, b = fast.reset(), slow.reset()
    assert_identical(a, b, f"{task} reset")
    transient = 0
    for k in range(steps):
        if a.last():
            a, b = fast.reset(), slow.reset()
        action = rng.uniform(spec.minimum, spec.maximum)
        a, b = fast.step(action), slow.step(action)
        where = f"{task} seed {seed} step {k}"
        assert_identical(a, b, where)
        for key, value in physics_state(fast).items():
            np.testing.assert_array_equal(value, physics_state(slow)[key], err_msg=f"{where} {key}")
        transient += fast.physics._touched and not fast.physics._robot_in_contact()
    return transient


@pytest.mark.parametrize(
    ("task", "seed", "operator"),
    [
        ("corner_t", 1, True),
        ("corner_t", 2, False),
        ("corner_l", 0, True),
        ("docking", 0, True),
        ("docking", 2, False),
    ],
)
def test_random_runs_are_bit_identical_to_the_reference_loop(
    task, seed, operator, sub_steps
) -> None:
    run_both(task, seed, 40, operator)


def test_a_contact_gone_by_the_end_of_the_period_is_seen_as_the_loop_sees_it(sub_steps) -> None:
    # In this run a hull corner grazes a wall mid-period (found by search, kept as a case).
    assert run_both("corner_t", 3, 30) >= 1


@pytest.mark.parametrize("qvel", [1e12, np.nan, 1e6], ids=["huge", "nan", "tunnelling"])
@pytest.mark.parametrize("task", suite.ALL_TASKS)
def test_divergence_rolls_back_exactly_as_the_loop_does(task, qvel, sub_steps) -> None:
    fast, slow = pair(task, 6)
    fast.reset(), slow.reset()
    for env in (fast, slow):
        env.physics.data.qvel[:] = qvel
    a, b = fast.step(np.zeros(3)), slow.step(np.zeros(3))
    assert_identical(a, b, f"{task} qvel={qvel}")
    for key, value in physics_state(fast).items():
        np.testing.assert_array_equal(value, physics_state(slow)[key], err_msg=key)
    a, b = fast.step(np.zeros(3)), slow.step(np.zeros(3))
    assert a.first() and b.first()
    assert_identical(a, b, f"{task} after the rollback")


def test_the_sub_step_callback_path_matches_the_rollout() -> None:
    fast, slow = pair("corner_t", 4)
    calls = []
    slow.physics.step = types.MethodType(suite.Physics.step, slow.physics)
    slow.physics.substep_callback = lambda: calls.append(1)
    rng = np.random.default_rng(4)
    fast.reset(), slow.reset()
    for k in range(10):
        action = rng.uniform(fast.action_spec().minimum, fast.action_spec().maximum)
        a, b = fast.step(action), slow.step(action)
        assert_identical(a, b, f"step {k}")
        if a.last():
            fast.reset(), slow.reset()
    assert calls


def test_applied_forces_are_kept_not_reset() -> None:
    fast, slow = pair("docking", 5)
    fast.reset(), slow.reset()
    for env in (fast, slow):
        env.physics.data.qfrc_applied[0] = 5.0
    a, b = fast.step(np.zeros(3)), slow.step(np.zeros(3))
    assert_identical(a, b, "applied force")
    assert fast.physics.data.qfrc_applied[0] == 5.0
    np.testing.assert_array_equal(fast.physics.data.qpos, slow.physics.data.qpos)


def test_the_compiled_loop_refuses_arrays_that_do_not_fit() -> None:
    if not substep_kernel.available():
        pytest.skip(substep_kernel.status())
    env = suite.load("corner_t", {"random": 0})
    env.reset()
    physics = env.physics
    model, data = physics.model.ptr, physics.data.ptr
    ids = physics._ids()
    fixed = dict(
        actuators=ids.actuators,
        dofs=ids.dofs,
        contact=ids.contact_sensor,
        bad_warning=int(mj.mjtWarning.mjWARN_BADQACC),
        speed_limit=DIVERGED_SPEED,
    )
    start, target, blend = data.qpos[:3].copy(), data.qpos[:3] + 0.01, np.linspace(0, 1, 4)
    bad_loops = {
        "actuators": ({"actuators": np.array([0, 1, 99])}, "out of range of ctrl"),
        "dofs": ({"dofs": np.array([0, 1, -1])}, "out of range of qvel"),
        "contact": ({"contact": 10_000}, "out of range"),
    }
    before = data.qpos.copy()
    for change, message in bad_loops.values():
        loop = substep_kernel.Loop(model, data, **{**fixed, **change})
        with pytest.raises(ValueError, match=message):
            loop(blend, start, target, 4)
    loop = substep_kernel.Loop(model, data, **fixed)
    bad_calls = {
        "blend of 3 for 4 sub-steps": ((blend[:3], start, target, 4), "one value per sub-step"),
        "start of 2": ((blend, start[:2], target, 4), "one value per actuator"),
        "float32 target": ((blend, start, target.astype(np.float32), 4), "items of 8 bytes"),
        "negative count": ((None, start, target, -1), "count >= 0"),
    }
    for args, message in bad_calls.values():
        with pytest.raises((ValueError, TypeError), match=message):
            loop(*args)
    np.testing.assert_array_equal(data.qpos, before)  # nothing stepped
    steps, _, too_fast = loop(blend, start, target, 4)
    assert (steps, too_fast) == (4, False) and data.time > 0
    # The last sub-step's set-points, with OffsetCommand.setpoint's arithmetic.
    np.testing.assert_array_equal(data.ctrl[ids.actuators], start + blend[-1] * (target - start))
