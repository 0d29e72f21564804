"""The simulated user: it judges from the true pose, looks ahead without changing the run."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.sim import suite
from priamos.sim.pose import set_pose
from priamos.sim.users.simulated import ERROR, GOAL, SimulatedUser, UserConfig


def env_at(task="corner_t", seed=0):
    env = suite.load(task, {"random": seed, "end_at_goal": False})
    env.reset()
    return env


def test_look_ahead_sees_a_wall_coming_and_leaves_the_run_untouched():
    a, b = env_at(), env_at()
    user = SimulatedUser()
    user.begin(a)
    assert not user.would_collide(np.array([0.2, 0.0, 0.0]))  # up the corridor: free
    # The corridor is 1.8 m wide, the robot 0.6 m: 0.4 m sideways twice reaches a wall.
    ts_a = a.step([0.0, 0.4, 0.0])
    ts_b = b.step([0.0, 0.4, 0.0])
    assert user.would_collide(np.array([0.0, 0.4, 0.0]))
    assert not suite.privileged(a)["collision"]
    ts_a = a.step([0.1, 0.0, 0.0])
    ts_b = b.step([0.1, 0.0, 0.0])
    np.testing.assert_array_equal(ts_a.observation["sonar"], ts_b.observation["sonar"])
    np.testing.assert_array_equal(a.physics.data.qpos, b.physics.data.qpos)
    assert a.physics.data.time == b.physics.data.time


def test_aborts_and_labels_from_the_true_pose():
    env = env_at()
    user = SimulatedUser(UserConfig(patience=5))
    user.begin(env)
    assert not user.abort(0, np.array([0.1, 0.0, 0.0]))
    assert user.abort(5, np.zeros(3)) and user.reason == "too_long"
    assert user.abort_label() is None  # impatience says nothing about the state
    set_pose(env.physics, *env.physics.site_pose("goal_region"))
    assert user.abort(2, np.zeros(3)) and user.reason == "at_goal"
    assert user.abort_label() == GOAL and user.reached()
    assert user.criterion_correct(GOAL, np.zeros(3))
    assert user.succeeded(GOAL) and not user.succeeded(ERROR)


def test_evaluation_orders_what_happened():
    values = {}
    for name in ("success", "reached", "halfway", "start"):
        env = env_at(seed=1)
        user = SimulatedUser()
        user.begin(env)
        start, goal = suite.privileged(env)["pose"], env.physics.site_pose("goal_region")
        if name == "halfway":  # 2 m up the corridor, toward the junction
            set_pose(env.physics, start[0], start[1] + 2.0, start[2])
        if name in ("success", "reached"):
            set_pose(env.physics, *goal)
            user.abort(10, np.zeros(3)) if name == "reached" else None
        values[name] = user.evaluate()
    assert values["success"] > values["reached"] > values["halfway"] > values["start"]
    assert values["start"] == pytest.approx(-1.0, abs=0.05) and values["success"] <= 1.0
    with pytest.raises(ValueError, match="patience"):
        UserConfig(patience=0)


def test_it_drives_only_when_asked_to():
    env = env_at()
    user = SimulatedUser()
    user.begin(env)
    assert user.action_for(np.zeros(5)) is None
    expert = SimulatedUser(UserConfig(teacher="corner_t"))
    expert.begin(env)
    action = expert.action_for(np.zeros(5))
    bounds = env.action_spec().maximum
    assert action.shape == (3,) and (np.abs(action) <= bounds + 1e-12).all()
    assert action[0] > 0  # at the start of the corridor the expert drives up it
    with pytest.raises(ValueError, match="teacher"):
        UserConfig(teacher="moon")


def test_at_the_goal_it_waits_while_the_robot_closes_in_and_stops_it_at_its_closest():
    env = env_at()
    gx, gy, gyaw = env.physics.site_pose("goal_region")
    set_pose(env.physics, gx - 0.3, gy, gyaw)  # inside the region, 0.3 m short of its centre
    user = SimulatedUser()
    user.begin(env)
    assert not user.abort(0, np.array([0.2, 0.0, 0.0]))  # on toward the centre: wait
    assert user.reason is None and user.reached()
    assert user.abort(1, np.array([-0.1, 0.0, 0.0])) and user.reason == "at_goal"  # away
    set_pose(env.physics, gx, gy, gyaw)
    user.begin(env)
    assert user.abort(0, np.zeros(3)) and user.reason == "at_goal"  # it stops at the centre
    # The earlier set-up: stopped at the first sample inside the region.
    set_pose(env.physics, gx - 0.3, gy, gyaw)
    eager = SimulatedUser(UserConfig(wait_at_goal=False))
    eager.begin(env)
    assert eager.abort(0, np.array([0.2, 0.0, 0.0])) and eager.reason == "at_goal"
