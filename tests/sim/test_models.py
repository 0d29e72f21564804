"""Menagerie-style checks of priamos/models/*.xml: compile, stay warning-free, named, and move as
told."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from priamos import get_pose, set_pose
from priamos.sim import base
from priamos.sim.lookup import ACTUATORS, JOINTS, ROBOT_BODY
from priamos.sim.mjcf import MODELS_DIR, ROBOT_XML
from priamos.sim.sonar import NUM_SENSORS, SENSOR_SITES
from tests.conftest import RawPhysics

SCENE_FILES = sorted(MODELS_DIR.glob("scene*.xml"))
ALL_FILES = [ROBOT_XML, *SCENE_FILES]
NAMED = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
    "camera": mujoco.mjtObj.mjOBJ_CAMERA,
}
COUNTS = {
    "body": "nbody",
    "joint": "njnt",
    "geom": "ngeom",
    "site": "nsite",
    "actuator": "nu",
    "sensor": "nsensor",
    "camera": "ncam",
}


def load(path) -> RawPhysics:
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return RawPhysics(model, data)


def site_pose(physics: RawPhysics, name: str) -> tuple[float, float, float]:
    sid = mujoco.mj_name2id(physics.model, mujoco.mjtObj.mjOBJ_SITE, name)
    assert sid >= 0, f"no site {name!r}"
    xmat = physics.data.site_xmat[sid].reshape(3, 3)
    x, y = physics.data.site_xpos[sid][:2]
    return float(x), float(y), float(np.arctan2(xmat[1, 0], xmat[0, 0]))


def warning_counts(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(mujoco.mjtWarning.mjNWARNING.value)
    }


def test_there_are_three_scenes() -> None:
    names = {p.name for p in SCENE_FILES}
    assert {"scene_t_corner.xml", "scene_l_corner.xml", "scene_docking.xml"} <= names


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: p.name)
def test_compiles_with_robot_and_no_warnings(path) -> None:
    physics = load(path)
    model = physics.model
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY) >= 0
    for joint in JOINTS:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint) >= 0, joint
    for act in ACTUATORS:
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, act) >= 0, act
    assert warning_counts(physics.data) == dict.fromkeys(warning_counts(physics.data), 0)


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.name)
def test_one_second_of_random_commands_gives_no_warnings(path) -> None:
    physics = load(path)
    model, data = physics.model, physics.data
    set_pose(physics, *site_pose(physics, "start_region"))
    rng = np.random.default_rng(20240601)
    start = np.array(get_pose(physics))
    # 0.4 s of raw servo set-points drawn around the current pose, within what the
    # base can reach in half a sample period.
    reach = base.offset_bounds(0.5)
    burst = max(1, round(0.04 / model.opt.timestep))  # 40 ms per set-point, whatever the step
    while data.time < 0.4 - 1e-9:
        data.ctrl[:] = np.array(get_pose(physics)) + rng.uniform(-reach, reach)
        for _ in range(burst):
            mujoco.mj_step(model, data)
    # 0.6 s of body-frame offsets over their whole range, through the base planner.
    period = 0.2
    bounds = base.offset_bounds(period)
    while data.time < 1.0 - 1e-9:
        base.execute_offset(physics, rng.uniform(-bounds, bounds), period)
    assert data.time == pytest.approx(1.0)
    counts = warning_counts(data)
    assert all(n == 0 for n in counts.values()), counts
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert not np.allclose(get_pose(physics), start), "the random commands did not move the robot"


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: p.name)
def test_every_element_is_named(path) -> None:
    model = load(path).model
    unnamed = []
    for kind, obj in NAMED.items():
        first = 1 if kind == "body" else 0  # the world body
        for i in range(first, getattr(model, COUNTS[kind])):
            if not mujoco.mj_id2name(model, obj, i):
                unnamed.append(f"{kind} {i}")
    assert not unnamed, f"unnamed elements in {path.name}: {unnamed}"


def test_24_horizontal_sonar_sites_15_degrees_apart_on_the_hull() -> None:
    model = load(ROBOT_XML).model
    sonar_sites = [
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i)
        for i in range(model.nsite)
        if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i) or "").startswith("sonar")
    ]
    assert sorted(sonar_sites) == list(SENSOR_SITES) and NUM_SENSORS == 24
    hull = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "priamos_hull_collision")
    half, centre = model.geom_size[hull], model.geom_pos[hull]
    headings = []
    for k, name in enumerate(SENSOR_SITES):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, model.site_quat[sid])
        axis = mat.reshape(3, 3)[:, 2]
        assert abs(axis[2]) < 1e-6, f"{name} beam is not horizontal: {axis}"
        headings.append(np.arctan2(axis[1], axis[0]))
        assert np.rad2deg(headings[-1]) == pytest.approx(
            ((15.0 * k + 180) % 360) - 180, abs=0.05
        ), name
        # On the hull's outer surface, within its height, beam pointing outwards.
        pos = model.site_pos[sid] - centre
        assert np.max(np.abs(pos[:2]) / half[:2]) == pytest.approx(1.0, abs=0.01), name
        assert abs(pos[2]) < half[2], name
        assert axis[:2] @ pos[:2] > 0, f"{name} points into the robot"
    gaps = np.diff(np.unwrap(headings))
    np.testing.assert_allclose(np.rad2deg(gaps), 15.0, atol=0.05)


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: p.name)
def test_home_keyframe(path) -> None:
    physics = load(path)
    model, data = physics.model, physics.data
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    assert key >= 0, "no keyframe named 'home'"
    data.qpos[:] = 1.0
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    assert get_pose(physics) == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(data.ctrl, 0.0)


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.name)
def test_cameras_include_a_top_down_view_and_render(path) -> None:
    physics = load(path)
    model, data = physics.model, physics.data
    robot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
    scene_cams = [i for i in range(model.ncam) if model.cam_bodyid[i] != robot]
    assert len(scene_cams) >= 2, "a scene needs at least two cameras of its own"
    # A camera looks along its -z axis: top-down means its z axis points up.
    looking_down = [i for i in range(model.ncam) if data.cam_xmat[i].reshape(3, 3)[2, 2] > 0.99]
    assert looking_down, "no top-down camera"
    with mujoco.Renderer(model, height=48, width=64) as renderer:
        for cam in range(model.ncam):
            renderer.update_scene(data, camera=cam)
            image = renderer.render()
            assert image.shape == (48, 64, 3)
            assert image.std() > 1.0, f"camera {cam} renders a blank image"


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.name)
def test_start_and_goal_regions_are_free_floor(path) -> None:
    physics = load(path)
    for name in ("start_region", "goal_region"):
        sid = mujoco.mj_name2id(physics.model, mujoco.mjtObj.mjOBJ_SITE, name)
        assert sid >= 0, f"no site {name!r}"
        assert physics.model.site_type[sid] == mujoco.mjtGeom.mjGEOM_BOX
        set_pose(physics, *site_pose(physics, name))
        assert physics.data.ncon == 0, f"the robot collides at the centre of {name}"


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.name)
def test_walls_are_thick(path) -> None:
    model = load(path).model
    robot = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
    walls = [
        i
        for i in range(model.ngeom)
        if model.geom_bodyid[i] != robot
        and model.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX
        and (model.geom_contype[i] or model.geom_conaffinity[i])
    ]
    assert len(walls) >= 3
    for i in walls:
        thickness = 2 * float(np.min(model.geom_size[i]))
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i)
        assert thickness >= 0.15, f"{name} is only {thickness:.3f} m thick"


def test_load_model_by_name_and_path():
    from priamos.sim import mjcf as models

    for name in models.SCENES:
        assert models.load_model(name).nu == 3
    assert models.load_model(str(models.SCENES["docking"])).nu == 3
    with pytest.raises(ValueError, match="unknown scene"):
        models.load_model("kitchen")
