"""The watching user: e_S judged over the skill's next samples, the run left as it was."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from priamos.experiments.suite_skills import learn_from_files
from priamos.learning.pipeline import LearnConfig
from priamos.learning.refine import RefineConfig, refine_trial
from priamos.sim import suite
from priamos.sim.demo_recording import record
from priamos.sim.pose import set_pose
from priamos.sim.users.simulated import ERROR, WATCHING_HORIZON, SimulatedUser, UserConfig

# Corner T's corridor runs north between walls whose faces are at x = -0.9 and 0.9; the robot
# is 0.6 m wide, so from the middle 0.6 m of room lies on either side.
MIDDLE = (0.0, 2.0, math.pi / 2)
LEFT = np.array([0.0, 0.25, 0.0])  # 0.25, 0.5, 0.75 m to the west: the wall at sample 3


def env_at(task: str = "corner_t", seed: int = 0, pose: tuple | None = None):
    env = suite.load(task, {"random": seed, "end_at_goal": False})
    ts = env.reset()
    if pose is not None:
        set_pose(env.physics, *pose)
        env.task.after_step(env.physics)  # the scan at the placed pose
    return env, ts


def user_of(env, horizon: int, policy=None) -> SimulatedUser:
    user = SimulatedUser(UserConfig(horizon=horizon))
    user.begin(env)
    if policy is not None:
        user.watch(policy)
    return user


def state_of(env) -> dict:
    """Everything a step depends on or reports, to compare runs bit for bit."""
    physics, task = env.physics, env.task
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(physics.model.ptr, spec))
    mujoco.mj_getState(physics.model.ptr, physics.data.ptr, state, spec)
    random = task.random.get_state()
    return {
        "state": state,
        "mocap": physics.data.mocap_pos.copy(),
        "xpos": physics.data.xpos.copy(),
        "sensordata": physics.data.sensordata.copy(),
        "flags": (physics._touched, physics.diverged, physics._command),
        "random": (random[1].copy(), random[2:]),
        "scan": task._scan.readings.copy(),
        "echo_geoms": task._scan.echo_geoms.copy(),
        "odometry": task._odometry.copy(),
        "before": (list(task._pose_before), task._heading_before),
        "env_steps": env._step_count,
        "reset_next": env._reset_next_step,
    }


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if key == "flags":
            assert a[key][:2] == b[key][:2]
            ca, cb = a[key][2], b[key][2]
            assert (ca is None) == (cb is None)
            if ca is not None:
                assert ca.t0 == cb.t0 and ca.duration == cb.duration
                np.testing.assert_array_equal(ca.start, cb.start)
                np.testing.assert_array_equal(ca.target, cb.target)
        elif key in ("random", "before"):
            np.testing.assert_array_equal(a[key][0], b[key][0])
            assert a[key][1] == b[key][1], key
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_horizon_1_gives_the_old_verdicts_bit_for_bit():
    """The default user is the first one: the same verdicts as the one-sample rule, the
    policy never asked, and the same run after."""
    actions = [np.array(a) for a in ([0.2, 0, 0], [0, 0.4, 0], [0, -0.4, 0.3], [0.4, 0.4, -0.5])]
    assert UserConfig().horizon == 1
    seen = set()
    for seed in range(3):
        a, _ = env_at(seed=seed)
        b, _ = env_at(seed=seed)

        def never(scans):
            raise AssertionError("horizon 1 asked the policy")

        old, new = SimulatedUser(), user_of(a, 1, never)
        old.begin(a)
        for _ in range(4):
            for u in actions:
                verdict = new.criterion_correct(ERROR, u)
                assert verdict == old.criterion_correct(ERROR, u)
                assert verdict == (old._collided() or old.would_collide(u))
                seen.add(verdict)
            drive = np.array([0.1, 0.2 * (-1) ** seed, 0.0])
            a.step(drive)
            b.step(drive)
            assert_same(state_of(a), state_of(b))
    assert seen == {True, False}  # both verdicts were met


def test_a_wall_three_samples_ahead_is_right_with_horizon_5_wrong_with_1():
    env, _ = env_at(pose=MIDDLE)
    asked = []

    def left(scans):
        asked.append([s.copy() for s in scans])
        return LEFT

    assert not user_of(env, 1).criterion_correct(ERROR, LEFT)  # no contact in one sample
    assert not user_of(env, 2, left).criterion_correct(ERROR, LEFT)
    assert user_of(env, 3, left).criterion_correct(ERROR, LEFT)
    asked.clear()
    assert user_of(env, 5, left).criterion_correct(ERROR, LEFT)
    assert [len(s) for s in asked] == [1, 2]  # the drive stops at the contact, sample 3

    # The real run meets the wall at sample 3, and its scans are the ones the look saw.
    for k in range(3):
        assert not suite.privileged(env)["collision"]
        ts = env.step(LEFT)
        if k < 2:
            np.testing.assert_array_equal(ts.observation["sonar"], asked[-1][k])
    assert suite.privileged(env)["collision"]


def test_the_look_ahead_leaves_the_real_run_bit_identical():
    """A run with looks (some meeting a wall, some not) goes on exactly as one without."""
    for seed in (0, 1):
        a, ts_a = env_at(seed=seed)
        b, ts_b = env_at(seed=seed)
        user = user_of(a, WATCHING_HORIZON, lambda scans: LEFT if len(scans) % 2 else -LEFT)
        drive = [np.array([0.3, 0.05, 0.02]), np.array([0.2, -0.1, -0.05])]
        verdicts = set()
        for k in range(8):
            assert_same(state_of(a), state_of(b))
            verdicts.add(user.criterion_correct(ERROR, np.array([0.0, 0.4, 0.0])))
            verdicts.add(user.criterion_correct(ERROR, np.array([0.4, 0.0, 0.0])))
            assert_same(state_of(a), state_of(b))
            assert not user.abort(k, drive[k % 2])
            ts_a, ts_b = a.step(drive[k % 2]), b.step(drive[k % 2])
            assert ts_a.step_type == ts_b.step_type
            assert ts_a.reward == ts_b.reward and ts_a.discount == ts_b.discount
            for key in ts_a.observation:
                np.testing.assert_array_equal(ts_a.observation[key], ts_b.observation[key])
        assert verdicts == {True, False}


def test_the_drive_ends_harmlessly_in_the_goal_region():
    """In front of corner T's goal, driving east: the goal at sample 2, the end wall later."""
    east = np.array([0.4, 0.0, 0.0])
    env, _ = env_at(pose=(2.0, 5.9, 0.0))
    assert not user_of(env, 8, lambda scans: east).criterion_correct(ERROR, east)
    seen = []
    for _ in range(8):  # driven on, it passes the goal and hits the wall within the 8 samples
        ts = env.step(east)
        seen.append((suite.privileged(env)["success"], suite.privileged(env)["collision"]))
        if ts.last():
            break
    assert seen[1] == (True, False) and seen[-1][1]


def test_a_longer_horizon_needs_the_skills_policy():
    env, _ = env_at()
    with pytest.raises(RuntimeError, match="watch"):
        user_of(env, 3).criterion_correct(ERROR, np.zeros(3))


@pytest.mark.parametrize("bad", [0, -2, True, False, 2.0, "4", None])
def test_bad_horizons_are_refused_naming_the_field(bad):
    with pytest.raises(ValueError, match="horizon"):
        UserConfig(horizon=bad)


class Judging(SimulatedUser):
    """The watching user, keeping what it was handed and asked (to check the hand-over)."""

    def __init__(self, skill) -> None:
        super().__init__(UserConfig(horizon=WATCHING_HORIZON))
        self.skill, self.asked = skill, []

    def criterion_correct(self, criterion: str, action: np.ndarray) -> bool:
        scans = [self.env.task.get_observation(self.env.physics)["sonar"] for _ in range(2)]
        # x(t + 2) = y(t + 1) for d = 1, p = 0: the first of the two scans, the skill as it is
        # now (the trial adapts it once it ends).
        expected = self.skill.act(self.skill.perception(scans[0]))
        self.asked.append((action.copy(), self._policy([]), self._policy(scans), expected))
        return super().criterion_correct(criterion, action)


def test_refinement_hands_the_user_the_skills_own_policy(tmp_path):
    """In a trial, `watch` gets C_S's action as applying the skill computes it: with no scan
    the action refinement proposes, after scans the state its reaction time d builds."""
    demos = tmp_path / "corner_t.hdf5"
    list(record("corner_t", 3, 0, demos))
    # e_S's fixed margin of 0.1 m, so that e_S fires within the first steps in corner_l.
    skill, _, _, _ = learn_from_files([demos], "auto", LearnConfig(error_margin=0.1))
    assert (skill.d, skill.p) == (1, 0)
    user = Judging(skill)
    env = suite.load("corner_l", {"random": 3, "end_at_goal": False})
    refine_trial(skill, env, user, RefineConfig(seed=3, max_resumes=2), np.random.default_rng(3))
    assert user.asked
    for action, now, later, expected in user.asked:
        np.testing.assert_array_equal(now, action)
        np.testing.assert_array_equal(later, expected)
