"""The Gymnasium view of every task, through shimmy's dm-control compatibility wrapper."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from shimmy import DmControlCompatibilityV0

from priamos.sim import suite


def make(task: str) -> DmControlCompatibilityV0:
    return DmControlCompatibilityV0(suite.load(task, task_kwargs={"random": 0}))


@pytest.mark.parametrize("task", suite.ALL_TASKS)
def test_passes_the_gymnasium_env_checker(task) -> None:
    env = make(task)
    with warnings.catch_warnings():
        # The odometry is unbounded by design; the checker warns about infinite Box bounds.
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("task", suite.ALL_TASKS)
def test_spaces_mirror_the_dm_control_specs(task) -> None:
    env = make(task)
    spec = env._env.action_spec()
    assert isinstance(env.action_space, gymnasium.spaces.Box)
    np.testing.assert_array_equal(env.action_space.low, spec.minimum)
    np.testing.assert_array_equal(env.action_space.high, spec.maximum)
    assert set(env.observation_space.spaces) == {"sonar", "odometry"}
    sonar_space = env.observation_space["sonar"]
    assert sonar_space.shape == (24,) and sonar_space.high.max() == 5.0
    obs, _ = env.reset(seed=5)
    again, _ = env.reset(seed=5)
    np.testing.assert_array_equal(obs["sonar"], again["sonar"])
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, _ = env.step(np.zeros(3))
    assert env.observation_space.contains(obs)
    assert 0.0 <= reward <= 1.0 and not terminated and not truncated
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(3, np.nan))
    env.close()


def test_collision_terminates_and_time_limit_truncates() -> None:
    env = DmControlCompatibilityV0(
        suite.load("corner_t", task_kwargs={"random": 1}, environment_kwargs={"time_limit": 5})
    )
    env.reset(seed=1)
    for _ in range(5):
        _, _, terminated, truncated, _ = env.step(np.zeros(3))
    assert truncated and not terminated
    env.reset(seed=1)
    back = np.array([-0.4, 0.0, 0.0])
    for _ in range(5):  # the corridor's end wall is at most 1.8 m behind the start
        _, _, terminated, truncated, _ = env.step(back)
        if terminated or truncated:
            break
    assert terminated and not truncated
    env.close()


@pytest.mark.parametrize("task", suite.ALL_TASKS)
def test_gymnasium_make_by_id_passes_the_env_checker(task) -> None:
    import priamos  # noqa: F401  (registers the IDs)
    from priamos.sim.gym import IDS

    env = gymnasium.make(IDS[task])
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert set(obs) == {"sonar", "odometry"}
    _, reward, terminated, truncated, _ = env.step(np.zeros(3))
    assert 0.0 <= reward <= 1.0 and not terminated and not truncated
    env.close()


def test_gymnasium_ids_take_task_kwargs() -> None:
    env = gymnasium.make("PRIAMOS/CornerT-v0", end_at_goal=False)
    assert env.unwrapped._env.task.end_at_goal is False
    env.close()


def test_a_demonstration_files_env_args_make_its_environment(tmp_path) -> None:
    """robomimic creates a Gym environment as gym.make(env_name, **env_kwargs)."""
    import json

    import h5py

    from priamos.sim.demo_recording import record

    path = tmp_path / "d.hdf5"
    for _ in record("corner_t", 1, 0, path):
        pass
    with h5py.File(path, "r") as f:
        env_meta = json.loads(f["data"].attrs["env_args"])
    env = gymnasium.make(env_meta["env_name"], **env_meta["env_kwargs"])
    assert env.unwrapped._env.task.operator.enabled
    env.close()


@pytest.mark.parametrize(
    "action", [["0.1", "0", "0"], [True, False, False], "abc", np.array([1, 0, 0], bool)]
)
def test_actions_must_be_numbers(action) -> None:
    env = suite.load("corner_t", task_kwargs={"random": 0})
    env.reset()
    with pytest.raises(ValueError, match=r"action \(Dx, Dy, Dalpha\): expected 3 numbers"):
        env.step(action)


def test_a_seed_of_64_bits_seeds_the_task_and_repeats() -> None:
    """minari's DataCollector draws 64-bit seeds; dm_control's RandomState takes 32-bit ones."""
    env = gymnasium.make("PRIAMOS/CornerT-v0")
    big = 2**63 + 12345
    first, _ = env.reset(seed=big)
    again, _ = env.reset(seed=big)
    other, _ = env.reset(seed=big + 1)
    np.testing.assert_array_equal(first["sonar"], again["sonar"])
    assert not np.array_equal(first["sonar"], other["sonar"])
    # A 32-bit seed starts where suite.load does with it, as before.
    small, _ = env.reset(seed=5)
    np.testing.assert_array_equal(
        small["sonar"], suite.load("corner_t", {"random": 5}).reset().observation["sonar"]
    )
    with pytest.raises(gymnasium.error.Error, match="greater or equal to zero"):
        env.reset(seed=-1)
    env.close()
