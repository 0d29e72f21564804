"""The driving window's camera, beams and text, on a stand-in for MuJoCo's viewer handle."""

import contextlib

import mujoco
import numpy as np
import pytest

from priamos.sim import suite
from priamos.sim.pose import set_pose
from priamos.sim.sonar import NUM_SENSORS
from priamos.sim.window import viewer


class FakeHandle:
    """What TaskViewer uses of mujoco.viewer.Handle, without a window."""

    def __init__(self, model):
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, 1000)
        self.texts = None
        self.syncs = 0

    def is_running(self):
        return True

    def lock(self):
        return contextlib.nullcontext()

    def set_texts(self, texts):
        self.texts = texts

    def sync(self):
        self.syncs += 1


@pytest.fixture
def task_viewer():
    env = suite.load("corner_t", {"random": 0})
    env.reset()
    shown = viewer.TaskViewer(env.physics, "follow", viewer.FollowCamera())
    shown.handle = FakeHandle(env.physics.model.ptr)
    return shown


def test_follow_camera_tracks_the_robot_from_behind(task_viewer):
    set_pose(task_viewer.physics, 0.0, 1.0, np.deg2rad(30))
    task_viewer.sync()
    cam = task_viewer.handle.cam
    assert cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING
    model = task_viewer.physics.model.ptr
    assert cam.trackbodyid == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "priamos")
    assert cam.azimuth == pytest.approx(30)  # looking along the heading
    assert cam.elevation == pytest.approx(viewer.FollowCamera().elevation_deg)
    set_pose(task_viewer.physics, 0.0, 1.0, np.deg2rad(-90))
    task_viewer.sync()
    assert cam.azimuth == pytest.approx(-90)


def test_the_view_key_switches_to_the_top_camera_and_back(task_viewer):
    assert task_viewer.next_view() == "top"
    task_viewer.sync()
    cam = task_viewer.handle.cam
    model = task_viewer.physics.model.ptr
    assert cam.type == mujoco.mjtCamera.mjCAMERA_FIXED
    assert cam.fixedcamid == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top")
    assert task_viewer.next_view() == "follow"
    task_viewer.sync()
    assert cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING


def test_beams_and_text_reach_the_viewer(task_viewer):
    readings = np.full(NUM_SENSORS, 5.0)
    readings[:3] = (1.0, 0.1, 2.0)  # valid, blind zone, valid
    task_viewer.set_readings(readings)
    task_viewer.set_overlay([viewer.OverlayText("top left", "Keys", "drive")])
    task_viewer.sync()
    handle = task_viewer.handle
    assert handle.user_scn.ngeom == NUM_SENSORS
    assert handle.texts == [
        (mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT, "Keys", "drive")
    ]
    task_viewer.set_readings(None)
    task_viewer.sync()  # beams cleared; the text stays shown without being sent again
    assert handle.user_scn.ngeom == 0 and handle.syncs == 2


def test_bad_view_and_camera_settings_are_refused(task_viewer):
    with pytest.raises(ValueError, match="view must be one of"):
        viewer.TaskViewer(task_viewer.physics, "side", viewer.FollowCamera())
    with pytest.raises(ValueError, match="elevation_deg"):
        viewer.FollowCamera(elevation_deg=10)
    with pytest.raises(ValueError, match="corner"):
        viewer.OverlayText("middle", "x")
