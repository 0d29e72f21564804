"""`priamos demo teleop` as a person meets it: a real window on a virtual X display (Xvfb),
keys sent with xdotool, then the recorded file and screenshots checked."""

from __future__ import annotations

import numpy as np
import pytest
from _window import App, screenshot, until

from priamos.data import demos

pytestmark = pytest.mark.slow


def _robot_pixels(image: np.ndarray) -> tuple[int, int]:
    """Pixels of the robot's dark blue-grey top and of its red heading marker."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    top = (b - r > 25) & (b - r < 80) & (b < 190) & (g > 60)  # the operator's blue is deeper
    marker = (r > 180) & (g < 90) & (b < 80)
    return int(top.sum()), int(marker.sum())


def _centre(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return image[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3]


def _teleop(display: str, out, *extra: str) -> App:
    """`priamos demo teleop --task corner_t` on the virtual display, as on a person's desktop."""
    return App(display, "demo", "teleop", "--task", "corner_t", *extra, "--out", str(out))


def _overlay_shown(image: np.ndarray) -> bool:
    """The overlay: a dark box with light text in the top left corner."""
    corner = image[10:230, 10:300].mean(axis=2)
    return bool(np.median(corner) < 150 and np.mean(corner > 200) > 0.03)


def test_a_person_drives_and_records_in_the_window(display, tmp_path):
    out = tmp_path / "keys.hdf5"
    app = _teleop(display, out, "--seed", "0")
    try:
        window = app.find_window()

        def shot(name: str) -> np.ndarray:
            return screenshot(display, window, tmp_path / name)

        def drive(key: str, run: int, does: str) -> None:
            # The next key only once this one was executed, so that no key replaces another.
            app.press(key)
            app.wait_for(rf"^run {run} sample \d+: {does}$")

        def first_frame() -> np.ndarray | None:
            image = shot("start.png")
            drawn = np.mean(image[-100:, -100:]) > 30  # rendered at the grown size, not black
            sized = image.shape[:2] == (800, 1280)
            top, marker = _robot_pixels(_centre(image))  # the camera has come round behind it
            centred = top > 1500 and marker > 100
            return image if sized and drawn and centred and _overlay_shown(image) else None

        start = until(first_frame, "the window at 1280 x 800, the robot centred, the overlay")
        # Side panels hidden: the left and right quarters show the scene, not MuJoCo's dark UI.
        for side in (start[300:600, :250], start[300:600, -250:]):
            assert np.mean(side) > 110, "the scene, not a panel, fills the sides"

        for key, does in [("Up", "forward 0.10 m")] * 3 + [
            ("Home", "turn left 10 deg"),
            ("KP_8", "forward 0.10 m"),
        ]:
            drive(key, 1, does)
        driving = shot("driving.png")
        follow_top, marker = _robot_pixels(_centre(driving))
        assert follow_top > 1500 and marker > 100, "the camera follows the robot"
        app.press("period")

        def top_view():
            image = shot("overview.png")
            top, _ = _robot_pixels(image)  # the top camera's light washes the marker out
            changed = np.mean(np.abs(image.astype(int) - driving.astype(int))) > 20
            return 1000 < top < 0.75 * follow_top and changed

        until(top_view, "the top view: all of the scene, a smaller robot")
        app.press("Return")  # keep; the next run waits for its first key
        app.wait_for(r"^run 1 kept \(\d+ samples\)$")
        drive("Right", 2, "right 0.10 m")
        drive("Down", 2, "backward 0.10 m")
        app.press("Return")
        app.wait_for(r"^run 2 kept")
        app.press("Escape")
        output = app.finish()
    finally:
        app.kill()
    assert app.process.returncode == 0, output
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
        app.find_window()
        app.press("Up")
        app.wait_for(r"^run 1 sample 1: forward")  # a run under way
        app.process.terminate()
        output = app.finish()
    finally:
        app.kill()
    assert app.process.returncode == 130, output
    assert "Traceback" not in output
    assert output.strip().splitlines()[-1].startswith("interrupted: kept 0 runs")
    assert not out.exists()  # nothing was kept, so no file
