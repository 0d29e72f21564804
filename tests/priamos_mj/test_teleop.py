"""Keyboard driving, tested headlessly with scripted key sequences."""

import numpy as np
import pytest

from priamos_mj import demos, teleop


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
    session.handle_key(teleop.KEY_PERIOD)
    np.testing.assert_allclose(session.action(), [0, 0, -np.deg2rad(5)])
    session.handle_key(teleop.KEY_KP_7)
    np.testing.assert_allclose(session.action(), [0, 0, np.deg2rad(5)])
    session.handle_key(teleop.KEY_KP_5)
    np.testing.assert_allclose(session.action(), [0, 0, 0])


def test_driving_keys_avoid_the_viewers_own_bindings():
    # Space pauses, Backspace and Delete reset, Page Up/Down load keyframes, letters and digits
    # toggle visual flags and geom groups in MuJoCo's viewer.
    taken = {32, 259, 261, 266, 267, *range(ord("A"), ord("Z") + 1), *range(ord("0"), ord("9") + 1)}
    ours = {*teleop.MOVES, *teleop.FASTER, *teleop.SLOWER, *teleop.KEEP, *teleop.DISCARD}
    assert not ours & taken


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


def test_kept_and_discarded_runs(session, tmp_path):
    for _ in range(4):
        session.handle_key(teleop.KEY_UP)
        session.tick()
    session.handle_key(teleop.KEY_ENTER)
    session.tick()
    session.handle_key(teleop.KEY_UP)
    session.tick()
    session.handle_key(teleop.KEY_INSERT)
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
    assert not (tmp_path / "keys.hdf5").exists()
    session.handle_key(teleop.KEY_UP)
    session.tick()  # the run goes on
    assert len(session.buffer.actions) == 1


def test_substep_callback_sees_the_motion_within_a_period(session):
    physics = session.env.physics
    seen = []
    physics.substep_callback = lambda: seen.append(physics.pose()[:2].copy())
    physics.substep_callback_every = 20
    session.handle_key(teleop.KEY_UP)
    session.tick()
    physics.substep_callback = None
    assert len(seen) == 10  # 200 sub-steps, every 20th
    progress = np.linalg.norm(np.array(seen) - seen[0], axis=1)
    assert np.all(np.diff(progress) > 0), "the robot moves on between the frames"
    assert 0.05 < progress[-1] < 0.1  # most of the 0.1 m step, shown before its end


def test_escape_stops_and_key_config_is_checked(session):
    session.handle_key(teleop.KEY_ESCAPE)
    assert session.stopped
    with pytest.raises(ValueError, match="initial_speed"):
        teleop.KeyConfig(initial_speed=3)
