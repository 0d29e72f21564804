"""Recording demonstrations: files on disk, replay, and the paper's demonstration sets."""

import numpy as np
import pytest

from priamos.data import demos
from priamos.sim import suite
from priamos.sim.demo_recording import episode_seeds, record
from priamos.sim.operator import OperatorConfig


@pytest.fixture(scope="module")
def corner_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "corner_t.hdf5"
    episodes = list(record("corner_t", 3, 7, path))
    return path, episodes


def test_record_writes_every_episode(corner_file):
    path, episodes = corner_file
    loaded = demos.load(path)
    assert loaded.task == "corner_t" and loaded.seed == 7 and loaded.sample_period == 1.0
    assert len(loaded.episodes) == 3
    for got, want in zip(loaded.episodes, episodes, strict=True):
        np.testing.assert_array_equal(got.sonar, want.sonar)
        np.testing.assert_array_equal(got.actions, want.actions)
        assert got.dones[-1] and not got.dones[:-1].any()
        np.testing.assert_allclose(np.diff(got.timestamps), 1.0)
        assert np.all(got.actions[-1] == 0), "the final state y(T) has a null action"


def test_replaying_actions_reproduces_observations(corner_file):
    path, _ = corner_file
    loaded = demos.load(path)
    episode = loaded.episodes[0]
    # The teacher ends a demonstration where it aimed, so the task does not end it at the goal.
    assert loaded.env_kwargs["end_at_goal"] is False
    env = suite.load(
        "corner_t",
        {
            "random": episode_seeds(loaded.seed, 0)[0],
            "operator": OperatorConfig(),
            "end_at_goal": False,
        },
    )
    timestep = env.reset()
    np.testing.assert_array_equal(timestep.observation["sonar"], episode.sonar[0])
    for t, action in enumerate(episode.actions[:-1]):
        timestep = env.step(action)
        np.testing.assert_array_equal(timestep.observation["sonar"], episode.sonar[t + 1])
        np.testing.assert_allclose(suite.privileged(env)["pose"], episode.poses[t + 1])
    # The last state is where the teacher stopped: in the goal region, within one smallest key
    # step (6 cm, 5 degrees) of its centre and heading.
    info = suite.privileged(env)
    assert info["success"] and not timestep.last()
    assert np.linalg.norm(info["pose"][:2] - info["goal"][:2]) <= 0.06 + 1e-9


def test_record_refuses_to_overwrite(corner_file):
    path, _ = corner_file
    before = path.read_bytes()
    with pytest.raises(FileExistsError):
        list(record("corner_t", 1, 0, path))
    assert path.read_bytes() == before


def test_record_rejects_unknown_task(tmp_path):
    with pytest.raises(ValueError, match="unknown task"):
        list(record("kitchen", 1, 0, tmp_path / "x.hdf5"))


def test_recordings_with_different_seeds_share_no_episode(corner_file, tmp_path):
    _, episodes = corner_file
    other = list(record("corner_t", 2, 8, tmp_path / "other.hdf5"))
    starts = {tuple(e.poses[0]) for e in episodes}
    assert not starts & {tuple(e.poses[0]) for e in other}
