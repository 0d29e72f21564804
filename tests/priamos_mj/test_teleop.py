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
    session.handle_key(teleop.KEY_3)
    session.handle_key(teleop.KEY_LEFT)
    np.testing.assert_allclose(session.action(), [0, 0.2, 0])
    session.handle_key(teleop.KEY_1)
    session.handle_key(teleop.KEY_E)
    np.testing.assert_allclose(session.action(), [0, 0, -np.deg2rad(5)])
    session.handle_key(teleop.KEY_SPACE)
    np.testing.assert_allclose(session.action(), [0, 0, 0])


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
    session.handle_key(teleop.KEY_BACKSPACE)
    session.tick()
    assert len(session.kept) == 1 and session.discarded == 1 and session.runs == 3
    loaded = demos.load(tmp_path / "keys.hdf5")
    assert len(loaded.episodes) == 1
    episode = loaded.episodes[0]
    assert episode.num_samples == 5
    np.testing.assert_allclose(episode.actions[:4, 0], 0.1)
    assert loaded.extra_attrs["teacher"] == "keyboard"


def test_escape_stops(session):
    session.handle_key(teleop.KEY_ESCAPE)
    assert session.stopped
