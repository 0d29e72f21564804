"""The omnidirectional base and the pose helpers: commanded motion, limits, bad input."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from priamos import get_pose, set_pose
from priamos.sim import base
from tests.conftest import RawPhysics, build_scene


def wrap(angle: float) -> float:
    return (angle + np.pi) % (2 * np.pi) - np.pi


# -- the omnidirectional base -----------------------------------------------------------------

OFFSETS = {
    "forward": (0.4, 0.0, 0.0),
    "backward": (-0.3, 0.0, 0.0),
    "left": (0.0, 0.4, 0.0),
    "right": (0.0, -0.25, 0.0),
    "turn_left": (0.0, 0.0, np.deg2rad(30)),
    "turn_right": (0.0, 0.0, np.deg2rad(-20)),
    "combined": (0.3, -0.2, np.deg2rad(25)),
    "combined_back": (-0.4, 0.4, np.deg2rad(-30)),
}


@pytest.mark.parametrize("yaw_deg", [0.0, 37.0, 90.0, -135.0, 180.0])
@pytest.mark.parametrize("offset", OFFSETS.values(), ids=OFFSETS.keys())
def test_base_executes_the_body_frame_offset(offset, yaw_deg) -> None:
    physics = build_scene()
    x0, y0, yaw0 = 0.5, -0.3, np.deg2rad(yaw_deg)
    set_pose(physics, x0, y0, yaw0)
    c, s = np.cos(yaw0), np.sin(yaw0)
    want = np.array([c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]])
    # Halfway through the period the robot is on its way, in the commanded direction.
    base.execute_offset(physics, np.asarray(offset) / 2, 0.5)
    x, y, _ = get_pose(physics)
    if np.linalg.norm(want) > 0:
        mid = np.array([x - x0, y - y0])
        assert mid @ want / np.linalg.norm(want) ** 2 == pytest.approx(0.5, abs=0.05)
    set_pose(physics, x0, y0, yaw0)
    physics.data.time = 0.0
    base.execute_offset(physics, offset, 1.0)
    x, y, yaw = get_pose(physics)
    assert np.hypot(x - x0 - want[0], y - y0 - want[1]) < 0.01
    # The servos lag a few millimetres behind the set-point and then settle on the target.
    for _ in range(40):
        mujoco.mj_step(physics.model, physics.data)
    settled = np.array(get_pose(physics)) - (x0 + want[0], y0 + want[1], 0.0)
    assert np.hypot(*settled[:2]) < 1e-3
    assert abs(np.rad2deg(wrap(yaw - yaw0 - offset[2]))) < 0.5
    assert abs(np.rad2deg(wrap(settled[2] - yaw0 - offset[2]))) < 0.05


def test_offset_bounds_are_speed_limits() -> None:
    np.testing.assert_allclose(base.offset_bounds(1.0), [0.4, 0.4, np.deg2rad(30)])
    np.testing.assert_allclose(base.offset_bounds(0.5), base.offset_bounds(1.0) / 2)
    physics = build_scene()
    with pytest.raises(ValueError, match="speed limits"):
        base.plan_offset(physics, (0.41, 0.0, 0.0), 1.0)
    with pytest.raises(ValueError, match="speed limits"):
        base.plan_offset(physics, (0.0, 0.0, np.deg2rad(31)), 1.0)


def test_minimum_jerk_profile_is_smooth() -> None:
    s = np.linspace(0, 1, 101)
    b = base.minimum_jerk(s)
    assert b[0] == 0.0 and b[-1] == 1.0 and np.all(np.diff(b) >= 0)
    assert base.minimum_jerk(-1.0) == 0.0 and base.minimum_jerk(2.0) == 1.0
    assert np.max(np.gradient(b, s)) == pytest.approx(1.875, abs=1e-3)


BAD_NUMBERS = [np.nan, np.inf, -np.inf]


@pytest.mark.parametrize("bad", BAD_NUMBERS)
@pytest.mark.parametrize("index", [0, 1, 2])
def test_non_finite_pose_is_refused_and_nothing_changes(bad, index) -> None:
    physics = build_scene()
    set_pose(physics, 0.1, 0.2, 0.3)
    before = physics.data.qpos.copy(), physics.data.ctrl.copy()
    pose = [1.0, 2.0, 0.5]
    pose[index] = bad
    with pytest.raises(ValueError, match=r"pose.*finite"):
        set_pose(physics, *pose)
    np.testing.assert_array_equal(physics.data.qpos, before[0])
    np.testing.assert_array_equal(physics.data.ctrl, before[1])


@pytest.mark.parametrize("bad", BAD_NUMBERS)
@pytest.mark.parametrize("index", [0, 1, 2])
def test_non_finite_offset_is_refused(bad, index) -> None:
    physics = build_scene()
    offset = [0.1, 0.1, 0.1]
    offset[index] = bad
    for call in (base.plan_offset, base.execute_offset):
        with pytest.raises(ValueError, match=r"offset.*finite"):
            call(physics, offset, 1.0)
    assert physics.data.time == 0.0 and get_pose(physics) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("duration", [np.nan, np.inf, 0.0, -1.0])
def test_bad_duration_is_refused(duration) -> None:
    with pytest.raises(ValueError, match="duration"):
        base.plan_offset(build_scene(), (0.0, 0.0, 0.0), duration)


@pytest.mark.parametrize("value", [(0.1, 0.2), (0.1, 0.2, 0.3, 0.4), [[0.1, 0.2, 0.3]] * 2])
def test_offset_of_wrong_shape_is_refused(value) -> None:
    with pytest.raises(ValueError, match="3 elements"):
        base.plan_offset(build_scene(), value, 1.0)


def test_non_finite_state_is_reported_by_get_pose() -> None:
    physics = build_scene()
    physics.data.qpos[0] = np.nan
    with pytest.raises(FloatingPointError, match="not finite"):
        get_pose(physics)


def test_set_pose_wraps_yaw_and_keeps_the_robot_still() -> None:
    physics = build_scene()
    set_pose(physics, 1.0, -2.0, 3 * np.pi / 2)
    x, y, yaw = get_pose(physics)
    assert (x, y) == (1.0, -2.0) and yaw == pytest.approx(-np.pi / 2)
    for _ in range(200):
        mujoco.mj_step(physics.model, physics.data)
    np.testing.assert_allclose(get_pose(physics), (1.0, -2.0, -np.pi / 2), atol=1e-6)


def test_a_model_without_the_robot_is_refused_clearly() -> None:
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    physics = RawPhysics(model, mujoco.MjData(model))
    with pytest.raises(ValueError, match=r"joint named .joint_x.*priamos\.xml"):
        set_pose(physics, 0, 0, 0)
    with pytest.raises(TypeError, match="MjModel"):
        get_pose(RawPhysics(None, None))
