"""`priamos demo teleop` as a person meets it: a real window on a virtual X display (Xvfb),
keys sent with xdotool, then the recorded file and screenshots checked."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from priamos_mj import demos

pytestmark = pytest.mark.slow

_MISSING = [tool for tool in ("Xvfb", "xdotool") if shutil.which(tool) is None]
_SCREEN = (1280, 900)  # smaller than MIN_WINDOW's height allows at MuJoCo's two thirds


@pytest.fixture
def display():
    """A fresh virtual display (its number chosen by Xvfb); yields ":N"."""
    if _MISSING:
        pytest.skip(
            f"the window test needs {' and '.join(_MISSING)} "
            "(Debian: apt-get install xvfb xdotool; .ci/run installs them)"
        )
    read, write = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", f"{_SCREEN[0]}x{_SCREEN[1]}x24"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        server.kill()
        pytest.fail("Xvfb did not start")
    yield f":{number}"
    server.terminate()
    server.wait(timeout=10)


def _xdotool(display: str, *args: str) -> str:
    result = subprocess.run(
        ["xdotool", *args],
        env={**os.environ, "DISPLAY": display},
        capture_output=True,
        text=True,
        timeout=30,
    )
    return result.stdout.strip()


def _screenshot(display: str, window: str, path) -> np.ndarray:
    """The window's pixels (height, width, 3) as the X server shows them, also saved to `path`."""
    from PIL import ImageGrab

    geometry = dict(
        line.split("=")
        for line in _xdotool(display, "getwindowgeometry", "--shell", window).split()
    )
    x, y, w, h = (int(geometry[k]) for k in ("X", "Y", "WIDTH", "HEIGHT"))
    image = ImageGrab.grab(bbox=(x, y, x + w, y + h), xdisplay=display)
    image.save(path)
    return np.asarray(image.convert("RGB"))


def _robot_pixels(image: np.ndarray) -> tuple[int, int]:
    """Pixels of the robot's dark blue-grey top and of its red heading marker."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    top = (b - r > 25) & (b - r < 80) & (b < 190) & (g > 60)  # the operator's blue is deeper
    marker = (r > 180) & (g < 90) & (b < 80)
    return int(top.sum()), int(marker.sum())


def _centre(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return image[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3]


def _teleop(display: str, out, *extra: str) -> subprocess.Popen:
    """`priamos demo teleop --task corner_t` on the virtual display, as on a person's desktop."""
    env = {**os.environ, "DISPLAY": display}
    env.pop("MUJOCO_GL", None)  # a desktop has a GL of its own
    command = ["demo", "teleop", "--task", "corner_t", *extra, "--out", str(out)]
    return subprocess.Popen(
        [sys.executable, "-m", "experiments.cli", *command],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def test_a_person_drives_and_records_in_the_window(display, tmp_path):
    out = tmp_path / "keys.hdf5"
    app = _teleop(display, out, "--seed", "0")
    try:
        window = _xdotool(display, "search", "--sync", "--name", "MuJoCo")
        assert window, "no MuJoCo window appeared"
        window = window.split()[0]

        def press(key: str, wait: float = 2.5) -> None:
            # Well over a sample period (1 s) apart, so that no key replaces another even when
            # a busy machine makes the viewer lag.
            _xdotool(display, "key", "--window", window, key)
            time.sleep(wait)

        time.sleep(4.0)  # the person getting ready: nothing may be recorded meanwhile
        start = _screenshot(display, window, tmp_path / "start.png")
        height, width = start.shape[:2]
        assert (width, height) == (1280, 800), "the window grows to 1280 x 800 on this screen"
        # Side panels hidden: the left and right quarters show the scene, not MuJoCo's dark UI.
        for side in (start[300:600, :250], start[300:600, -250:]):
            assert np.mean(side) > 110, "the scene, not a panel, fills the sides"
        top, marker = _robot_pixels(_centre(start))
        assert top > 1500 and marker > 100, f"robot in the centre: {top} top, {marker} marker px"
        # The overlay: a dark box with light text in the top left corner.
        corner = start[10:230, 10:300].mean(axis=2)
        assert np.median(corner) < 150 and np.mean(corner > 200) > 0.03

        for key in ("Up", "Up", "Up", "Home", "KP_8"):
            press(key)
        driving = _screenshot(display, window, tmp_path / "driving.png")
        follow_top, marker = _robot_pixels(_centre(driving))
        assert follow_top > 1500 and marker > 100, "the camera follows the robot"
        press("period", 1.0)
        overview = _screenshot(display, window, tmp_path / "overview.png")
        top, _ = _robot_pixels(overview)  # the top camera's light washes the marker out
        assert 1000 < top < 0.75 * follow_top, "the top view: all of the scene, a smaller robot"
        assert np.mean(np.abs(overview.astype(int) - driving.astype(int))) > 20
        press("Return", 3.0)  # keep; the next run waits for its first key
        for key in ("Right", "Down"):
            press(key)
        press("Return")
        press("Escape", 0.5)
        output, _ = app.communicate(timeout=30)
    finally:
        if app.poll() is None:
            app.kill()
            app.wait()
    assert app.returncode == 0, output
    assert "kept 2 runs, discarded 0" in output

    recorded = demos.load(out)
    first, second = recorded.episodes
    step, turn = 0.1, np.deg2rad(10)
    moves = [a for a in first.actions if np.any(a)]
    np.testing.assert_allclose(moves, [[step, 0, 0]] * 3 + [[0, 0, turn], [step, 0, 0]], atol=1e-9)
    np.testing.assert_allclose(first.actions[0], [step, 0, 0])  # no waiting samples before it
    np.testing.assert_allclose(second.actions[0], [0, -step, 0])
    assert [a for a in second.actions if np.any(a)][1] == pytest.approx([-step, 0, 0])
    for episode in (first, second):
        np.testing.assert_allclose(np.diff(episode.timestamps), 1.0)
    # The poses follow the keys: 0.4 m along the heading, turned by 10 degrees.
    x0, y0, yaw0 = first.poses[0]
    x1, y1, yaw1 = first.poses[-1]
    assert yaw1 - yaw0 == pytest.approx(turn, abs=0.02)
    travelled = np.hypot(x1 - x0, y1 - y0)
    assert travelled == pytest.approx(4 * step, abs=0.03)


def test_sigterm_ends_the_session_with_one_line_and_status_130(display, tmp_path):
    out = tmp_path / "keys.hdf5"
    app = _teleop(display, out)
    try:
        window = _xdotool(display, "search", "--sync", "--name", "MuJoCo").split()[0]
        _xdotool(display, "key", "--window", window, "Up")  # a run under way
        time.sleep(2.0)
        app.terminate()
        output, _ = app.communicate(timeout=30)
    finally:
        if app.poll() is None:
            app.kill()
            app.wait()
    assert app.returncode == 130, output
    assert "Traceback" not in output
    assert output.strip().splitlines()[-1].startswith("interrupted: kept 0 runs")
    assert not out.exists()  # nothing was kept, so no file
