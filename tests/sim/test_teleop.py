"""Keyboard driving, tested headlessly with scripted key sequences."""

import mujoco
import numpy as np
import pytest

from priamos.data import demos
from priamos.sim.window import teleop, viewer


@pytest.fixture
def session(tmp_path):
    return teleop.TeleopSession("corner_t", 3, tmp_path / "keys.hdf5")


def test_keys_map_to_bang_bang_commands(session):
    session.handle_key(teleop.KEY_UP)
    np.testing.assert_allclose(session.action(), [0.1, 0, 0])
    session.handle_key(teleop.KEY_EQUAL)
    session.handle_key(teleop.KEY_KP_ADD)  # already the largest step: stays there
    session.handle_key(teleop.KEY_LEFT)
    np.testing.assert_allclose(session.action(), [0, 0.2, 0])
    session.handle_key(teleop.KEY_MINUS)
    session.handle_key(teleop.KEY_KP_SUBTRACT)
    session.handle_key(teleop.KEY_END)
    np.testing.assert_allclose(session.action(), [0, 0, -np.deg2rad(5)])
    session.handle_key(teleop.KEY_HOME)
    np.testing.assert_allclose(session.action(), [0, 0, np.deg2rad(5)])
    session.handle_key(teleop.KEY_KP_5)
    np.testing.assert_allclose(session.action(), [0, 0, 0])


def _viewer_bindings() -> set[int]:
    """GLFW codes of the keys MuJoCo's viewer acts on by itself."""
    # Shortcuts of the visual and rendering flags (letters and punctuation: ',' shows actuator
    # activations), the geom and site groups (digits), Space, Backspace (reset), Tab (panels),
    # Page Up (select parent), [ and ] (cameras), F1 to F7, and Escape (free camera: the key
    # that ends driving anyway).
    flags = {ord(s[2]) for s in (*mujoco.mjVISSTRING, *mujoco.mjRNDSTRING) if s[2]}
    letters_digits = {*range(ord("A"), ord("Z") + 1), *range(ord("0"), ord("9") + 1)}
    keys = {32, 259, 258, 266, ord("["), ord("]"), *range(290, 297)}
    return flags | letters_digits | keys


def test_driving_keys_avoid_the_viewers_own_bindings():
    ours = {*teleop.MOVES, *teleop.FASTER, *teleop.SLOWER, *teleop.KEEP, *teleop.DISCARD}
    ours.add(viewer.KEY_VIEW)
    assert ord(",") in _viewer_bindings()
    assert not ours & _viewer_bindings()


def test_each_tick_executes_the_last_key_once(session):
    start = session.buffer.poses[0].copy()
    session.handle_key(teleop.KEY_DOWN)
    session.handle_key(teleop.KEY_UP)  # the last key of the period wins
    session.tick()
    session.tick()  # nothing pressed: a null action
    assert len(session.buffer.actions) == 2
    np.testing.assert_allclose(session.buffer.actions[0], [0.1, 0, 0])
    np.testing.assert_allclose(session.buffer.actions[1], [0, 0, 0])
    moved = session.buffer.poses[-1][:2] - start[:2]
    heading = np.array([np.cos(start[2]), np.sin(start[2])])
    assert moved @ heading == pytest.approx(0.1, abs=0.01)


def test_recording_starts_at_the_first_movement_key(session):
    time0 = session.env.physics.data.time
    for _ in range(13):  # the person getting ready: no key, then an explicit wait key
        assert not session.due()
        assert not session.tick()
    session.handle_key(teleop.KEY_KP_5)
    assert not session.due()
    session.tick()
    assert not session.recording and session.samples == 0
    assert session.buffer.actions == [] and session.env.physics.data.time == time0
    session.handle_key(teleop.KEY_HOME)
    assert session.due()
    assert session.tick()
    assert session.recording and session.samples == 2
    session.tick()  # from now on a period without a key is a null sample
    assert len(session.buffer.actions) == 2
    np.testing.assert_allclose(session.buffer.actions[0], [0, 0, np.deg2rad(10)])


def test_the_next_run_after_enter_waits_for_its_first_key_too(session, tmp_path):
    session.handle_key(teleop.KEY_UP)
    session.tick()
    session.handle_key(teleop.KEY_ENTER)
    session.tick()
    assert session.runs == 2 and not session.recording
    for _ in range(5):
        session.tick()
    session.handle_key(teleop.KEY_RIGHT)
    session.tick()
    session.handle_key(teleop.KEY_ENTER)
    session.tick()
    loaded = demos.load(tmp_path / "keys.hdf5")
    assert [e.num_samples for e in loaded.episodes] == [2, 2]
    np.testing.assert_allclose(loaded.episodes[1].actions[0], [0, -0.1, 0])
    for episode in loaded.episodes:
        assert episode.timestamps[0] == 0.0
        np.testing.assert_allclose(np.diff(episode.timestamps), 1.0)


def test_kept_and_discarded_runs(session, tmp_path):
    for _ in range(4):
        session.handle_key(teleop.KEY_UP)
        session.tick()
    session.handle_key(teleop.KEY_ENTER)
    session.tick()
    session.handle_key(teleop.KEY_UP)
    session.tick()
    session.handle_key(teleop.KEY_DELETE)
    session.tick()
    assert len(session.kept) == 1 and session.discarded == 1 and session.runs == 3
    loaded = demos.load(tmp_path / "keys.hdf5")
    assert len(loaded.episodes) == 1
    episode = loaded.episodes[0]
    assert episode.num_samples == 5
    np.testing.assert_allclose(episode.actions[:4, 0], 0.1)
    np.testing.assert_allclose(np.diff(episode.timestamps), 1.0)
    assert loaded.extra_attrs["teacher"] == "keyboard"


def test_a_run_without_driving_is_not_kept(session, tmp_path):
    session.handle_key(teleop.KEY_ENTER)
    session.tick()
    assert session.kept == [] and session.runs == 1
    assert "drive first" in session.message
    assert not (tmp_path / "keys.hdf5").exists()
    session.handle_key(teleop.KEY_UP)
    session.tick()  # the run goes on
    assert len(session.buffer.actions) == 1


def test_overlay_shows_keys_step_samples_recording_and_last_action(session):
    def text(corner):
        block = next(t for t in session.overlay("follow") if t.corner == corner)
        return block.left + "\n" + block.right

    keys, status = text("top left"), text("bottom left")
    for shown in ("Up / Down", "Home / End", "Enter", "Delete", "period", "Escape", "Tab"):
        assert shown in keys
    assert "not recording" in status and "0.10 m, 10 deg" in status and "none yet" in status
    session.handle_key(teleop.KEY_EQUAL)
    session.handle_key(teleop.KEY_UP)
    session.tick()
    status = text("bottom left")
    assert "RECORDING run 1: 2 samples" in status
    assert "0.20 m, 20 deg (size 3 of 3)" in status
    assert "forward 0.20 m" in status and "follow" in status


def test_describe_action():
    assert teleop.describe_action(np.zeros(3)) == "wait (null action)"
    assert teleop.describe_action([0, -0.06, 0]) == "right 0.06 m"
    assert teleop.describe_action([0, 0, np.deg2rad(-20)]) == "turn right 20 deg"


def test_substep_callback_sees_the_motion_within_a_period(session):
    physics = session.env.physics
    seen = []
    physics.substep_callback = lambda: seen.append(physics.pose()[:2].copy())
    physics.substep_callback_every = 20
    session.handle_key(teleop.KEY_UP)
    session.tick()
    physics.substep_callback = None
    sub_steps = round(session.env.control_timestep() / physics.timestep())
    assert len(seen) == -(-sub_steps // 20)  # every 20th of the period's sub-steps (10 of 200)
    progress = np.linalg.norm(np.array(seen) - seen[0], axis=1)
    assert np.all(np.diff(progress) > 0), "the robot moves on between the frames"
    assert 0.05 < progress[-1] < 0.1  # most of the 0.1 m step, shown before its end


def test_escape_stops_and_key_config_is_checked(session):
    session.handle_key(teleop.KEY_ESCAPE)
    assert session.stopped
    with pytest.raises(ValueError, match="initial_speed"):
        teleop.KeyConfig(initial_speed=3)
