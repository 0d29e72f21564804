"""The scripted teacher: reaches the goal, drives like a person, within the paper's lengths."""

import numpy as np
import pytest

from priamos.sim import suite
from priamos.sim.demo_recording import TeacherPolicy, record_episode, teacher_env
from priamos.sim.teacher import TEACHERS, TeacherConfig, bang_bang

SEEDS = range(6)
# The paper's demonstrations: corners 40-52 samples, docking 75 and 84.
LENGTHS = {"corner_t": (35, 60), "corner_l": (33, 60), "docking": (55, 100)}


@pytest.fixture(scope="module", params=suite.ALL_TASKS)
def demonstrations(request):
    task = request.param
    episodes = []
    for seed in SEEDS:
        env = teacher_env(task, seed, TEACHERS[task], None, None)
        episodes.append(record_episode(env, TeacherPolicy(TEACHERS[task], seed)))
    return task, episodes


def test_teacher_reaches_goal_in_most_episodes(demonstrations):
    task, episodes = demonstrations
    rate = np.mean([e.success for e in episodes])
    assert rate >= 5 / 6, f"{task}: teacher success rate {rate:.2f}"


def test_a_demonstration_ends_where_the_teacher_aimed(demonstrations):
    """Within one smallest key step of the goal's centre and heading, inside the goal region."""
    task, episodes = demonstrations
    config = TEACHERS[task]
    env = teacher_env(task, 0, config, None, None)
    goal = env.physics.site_pose("goal_region")
    for e in episodes:
        if not e.success:
            continue
        x, y, yaw = e.poses[-1]
        assert np.hypot(x - goal[0], y - goal[1]) <= min(config.translation_steps) + 1e-9
        heading = abs((yaw - goal[2] + np.pi) % (2 * np.pi) - np.pi)
        assert heading <= np.deg2rad(min(config.rotation_steps_deg)) + 1e-9
        assert not e.actions[-1].any()  # y(T) with the null action


def test_demonstration_lengths_like_the_paper(demonstrations):
    task, episodes = demonstrations
    lo, hi = LENGTHS[task]
    lengths = [e.num_samples for e in episodes]
    assert lo <= np.mean(lengths) <= hi, f"{task}: lengths {lengths}"


def test_actions_are_bang_bang_with_hesitations(demonstrations):
    task, episodes = demonstrations
    config = TEACHERS[task]
    allowed_t = {0.0, *config.translation_steps}
    actions = np.concatenate([e.actions for e in episodes])
    # Every translational command is one of a few key steps (or a wrong move's undo).
    magnitudes = set(np.round(np.abs(actions[:, :2]).ravel(), 6))
    assert magnitudes <= {round(m, 6) for m in allowed_t}, magnitudes
    null = np.all(actions == 0, axis=1)
    assert null[:-1].mean() > 0.02, "a person hesitates now and then"


def test_wrong_moves_are_undone_in_the_next_sample(demonstrations):
    _, episodes = demonstrations
    undone = 0
    for e in episodes:
        a = e.actions
        for t in range(len(a) - 1):
            if np.any(a[t]) and np.allclose(a[t + 1], -a[t]):
                undone += 1
    assert undone >= 1


def test_operator_impairs_some_sensors(demonstrations):
    _, episodes = demonstrations
    assert all(1 <= len(e.operator_sensors) <= 6 for e in episodes)


def test_bang_bang_picks_largest_fitting_step():
    steps = np.array([0.05, 0.1, 0.2])
    assert bang_bang(0.5, steps, 0.03) == 0.2
    assert bang_bang(-0.15, steps, 0.03) == -0.1
    assert bang_bang(0.04, steps, 0.03) == 0.05
    assert bang_bang(0.01, steps, 0.03) == 0.0


@pytest.mark.parametrize(
    "kwargs", [{"translation_steps": ()}, {"hesitation_probability": 1.5}, {"reaction_time": -1}]
)
def test_teacher_config_rejects_bad_settings(kwargs):
    with pytest.raises(ValueError, match="TeacherConfig"):
        TeacherConfig(**kwargs)
