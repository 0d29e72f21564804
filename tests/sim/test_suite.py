"""dm_control suite_test-style checks of every PRIAMOS task."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest
from dm_control.rl import control

import priamos.sim.physics as physics_module
from priamos import get_pose, set_pose
from priamos.sim import base, sonar, suite
from priamos.sim.operator import OperatorConfig

TASKS = suite.ALL_TASKS
ROLLOUT_STEPS = 100


def random_actions(env: control.Environment, seed: int):
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    while True:
        yield rng.uniform(spec.minimum, spec.maximum)


def rollout(env: control.Environment, steps: int, seed: int = 0) -> list[dm_env.TimeStep]:
    """A random rollout of `steps` steps; an episode that ends is reset and continued."""
    actions = random_actions(env, seed)
    timesteps = [env.reset()]
    for _ in range(steps):
        timestep = env.step(next(actions))
        timesteps.append(timestep)
        if timestep.last():
            timesteps.append(env.reset())
    return timesteps


@pytest.fixture(scope="module", params=TASKS)
def task_rollout(request):
    env = suite.load(request.param, task_kwargs={"random": 11})
    return env, rollout(env, ROLLOUT_STEPS, seed=3)


def test_all_tasks_are_registered() -> None:
    assert {"corner_t", "corner_l", "docking"} <= set(TASKS)
    for name in TASKS:
        assert isinstance(suite.load(name), control.Environment)


@pytest.mark.parametrize("name", ["", "corner", "Corner_T", "walker"])
def test_unknown_task_names_the_choices(name) -> None:
    with pytest.raises(ValueError, match=f"unknown task {name!r}") as info:
        suite.load(name)
    for task in TASKS:
        assert task in str(info.value)


def test_observations_match_the_spec_and_are_finite(task_rollout) -> None:
    env, timesteps = task_rollout
    spec = env.observation_spec()
    assert "sonar" in spec and spec["sonar"].shape == (sonar.NUM_SENSORS,)
    for timestep in timesteps:
        obs = timestep.observation
        assert list(obs) == list(spec)
        for key, value in obs.items():
            assert isinstance(value, np.ndarray), key
            assert value.shape == spec[key].shape and value.dtype == spec[key].dtype, key
            spec[key].validate(value)
            assert np.all(np.isfinite(value)), key


def test_observations_do_not_share_memory_between_steps(task_rollout) -> None:
    env, _ = task_rollout
    previous = env.reset().observation
    for action in [np.zeros(3)] * 3:
        current = env.step(action).observation
        for key in current:
            assert not np.shares_memory(previous[key], current[key]), key
        # Writing into a returned observation changes nothing the environment keeps.
        kept = {k: v.copy() for k, v in current.items()}
        for value in current.values():
            value[...] = -1.0
        np.testing.assert_array_equal(env.task.get_observation(env.physics)["sonar"], kept["sonar"])
        previous = kept


def test_no_observation_element_is_constant(task_rollout) -> None:
    _, timesteps = task_rollout
    for key in timesteps[0].observation:
        stacked = np.stack([t.observation[key] for t in timesteps])
        constant = np.flatnonzero(np.all(stacked == stacked[0], axis=0))
        assert constant.size == 0, f"{key}[{constant.tolist()}] never changes"


def test_reward_and_discount(task_rollout) -> None:
    _, timesteps = task_rollout
    assert sum(t.last() for t in timesteps) >= 1
    for timestep in timesteps:
        if timestep.first():
            assert timestep.reward is None and timestep.discount is None
            continue
        assert isinstance(timestep.reward, float) and 0.0 <= timestep.reward <= 1.0
        assert isinstance(timestep.discount, float) and 0.0 <= timestep.discount <= 1.0
        if timestep.mid():
            assert timestep.discount == 1.0


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_same_actions_same_trajectory(task) -> None:
    trajectories = []
    for _ in range(2):
        env = suite.load(task, task_kwargs={"random": 42})
        steps = rollout(env, 25, seed=9)
        poses = suite.privileged(env)["pose"]
        trajectories.append((steps, poses))
    (a, pose_a), (b, pose_b) = trajectories
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.step_type == y.step_type and x.reward == y.reward and x.discount == y.discount
        for key in x.observation:
            np.testing.assert_array_equal(x.observation[key], y.observation[key])
    np.testing.assert_array_equal(pose_a, pose_b)
    other = rollout(suite.load(task, task_kwargs={"random": 43}), 3, seed=9)
    assert not np.array_equal(other[0].observation["sonar"], a[0].observation["sonar"])


@pytest.mark.parametrize("task", TASKS)
def test_resets_start_in_different_places_never_in_collision(task) -> None:
    env = suite.load(task, task_kwargs={"random": 0})
    starts = []
    for _ in range(30):
        first = env.reset()
        assert first.first()
        assert not env.physics.collided()
        assert env.physics.in_region("start_region")
        np.testing.assert_array_equal(first.observation["odometry"], 0.0)
        starts.append(suite.privileged(env)["pose"])
    starts = np.array(starts)
    assert len({tuple(p) for p in starts}) == len(starts)
    assert np.all(np.ptp(starts, axis=0) > 0.05)


@pytest.mark.parametrize("task", TASKS)
def test_collision_ends_with_discount_zero(task) -> None:
    env = suite.load(task, task_kwargs={"random": 1})
    env.reset()
    backwards = -np.array([env.action_spec().maximum[0], 0.0, 0.0])
    for _ in range(20):
        timestep = env.step(backwards)
        if timestep.last():
            break
    assert timestep.last() and timestep.discount == 0.0
    info = suite.privileged(env)
    assert info["collision"] and not info["success"]
    assert env.step(np.zeros(3)).first()


def test_a_transient_collision_within_a_period_ends_the_episode() -> None:
    # The hull's front-left corner sweeps into the corridor's east wall halfway through a
    # 30 degree turn and is clear of it again at the end.
    env = suite.load("corner_t", task_kwargs={"random": 0})
    env.reset()
    face = 0.9  # inner face of wall_corridor_east
    set_pose(env.physics, face - 0.455, 2.0, np.deg2rad(-55.6))
    assert not env.physics.collided()
    timestep = env.step(np.array([0.0, 0.0, np.deg2rad(30.0)]))
    assert timestep.last() and timestep.discount == 0.0
    assert suite.privileged(env)["collision"]


@pytest.mark.parametrize("task", TASKS)
def test_success_ends_with_discount_zero_and_full_reward(task) -> None:
    env = suite.load(task, task_kwargs={"random": 2})
    env.reset()
    goal = env.physics.site_pose("goal_region")
    set_pose(env.physics, *goal)
    timestep = env.step(np.zeros(3))
    assert timestep.last() and timestep.discount == 0.0 and timestep.reward == 1.0
    info = suite.privileged(env)
    assert info["success"] and not info["collision"]
    np.testing.assert_allclose(info["pose"], goal, atol=1e-3)
    # Facing the wrong way in the goal region is not a success.
    env.reset()
    set_pose(env.physics, goal[0], goal[1], goal[2] + np.pi)
    timestep = env.step(np.zeros(3))
    assert timestep.reward < 1.0 and not suite.privileged(env)["success"]


@pytest.mark.parametrize("task", TASKS)
def test_end_at_goal_false_leaves_the_ending_to_the_skill(task) -> None:
    env = suite.load(task, task_kwargs={"random": 2, "end_at_goal": False})
    env.reset()
    set_pose(env.physics, *env.physics.site_pose("goal_region"))
    for _ in range(3):  # in the goal, sample after sample, and the episode goes on
        timestep = env.step(np.zeros(3))
        assert timestep.mid() and timestep.reward == 1.0 and suite.privileged(env)["success"]
    with pytest.raises(ValueError, match="end_at_goal"):
        suite.load(task, task_kwargs={"end_at_goal": "no"})


@pytest.mark.parametrize("task", TASKS)
def test_time_limit_ends_with_discount_one(task) -> None:
    env = suite.load(task, task_kwargs={"random": 3}, environment_kwargs={"time_limit": 3})
    assert env.reset().first()
    steps = [env.step(np.zeros(3)) for _ in range(3)]
    assert [s.step_type for s in steps] == [dm_env.StepType.MID] * 2 + [dm_env.StepType.LAST]
    assert steps[-1].discount == 1.0
    assert env.physics.data.time == pytest.approx(3.0)


@pytest.mark.parametrize("task", TASKS)
def test_action_spec_is_the_base_speed_limit(task) -> None:
    env = suite.load(task)
    spec = env.action_spec()
    assert spec.shape == (3,) and spec.dtype == np.float64
    np.testing.assert_allclose(spec.maximum, base.offset_bounds(env.task.sample_period))
    np.testing.assert_allclose(spec.minimum, -spec.maximum)
    assert env.control_timestep() == env.task.sample_period == 1.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("task", TASKS)
def test_non_finite_action_is_refused(task, bad) -> None:
    env = suite.load(task, task_kwargs={"random": 4})
    env.reset()
    state = env.physics.get_state().copy()
    for index in range(3):
        action = np.zeros(3)
        action[index] = bad
        with pytest.raises(ValueError, match=r"action.*finite"):
            env.step(action)
    with pytest.raises(ValueError, match="3 elements"):
        env.step(np.zeros(2))
    np.testing.assert_array_equal(env.physics.get_state(), state)
    assert env.step(np.zeros(3)).mid()


def test_odometry_reports_the_executed_offset() -> None:
    env = suite.load("docking", task_kwargs={"random": 5})
    env.reset()
    action = np.array([0.3, -0.2, np.deg2rad(20)])
    odometry = env.step(action).observation["odometry"]
    np.testing.assert_allclose(odometry, action, atol=0.01)


@pytest.mark.parametrize("qvel", [1e12, np.nan, 1e6], ids=["huge", "nan", "tunnelling"])
@pytest.mark.parametrize("task", TASKS)
def test_unstable_physics_ends_the_episode_cleanly(task, qvel) -> None:
    env = suite.load(task, task_kwargs={"random": 6})
    env.reset()
    env.physics.data.qvel[:] = qvel
    timestep = env.step(np.zeros(3))
    assert timestep.last() and timestep.discount == 0.0
    for value in timestep.observation.values():
        assert np.all(np.isfinite(value))
    assert isinstance(timestep.reward, float) and np.isfinite(timestep.reward)
    assert env.physics.diverged or suite.privileged(env)["collision"]
    # The robot is still inside the scene, and the next episode starts afresh.
    x, y, _ = get_pose(env.physics)
    assert abs(x) < 8 and abs(y) < 8, "rolled back inside the scene, not flung out of it"
    first = env.step(np.zeros(3))
    assert first.first() and not env.physics.diverged
    assert np.all(np.isfinite(first.observation["sonar"]))
    assert env.step(np.zeros(3)).mid()


@pytest.mark.parametrize("task", TASKS)
def test_privileged_pose_is_not_observed(task) -> None:
    env = suite.load(task, task_kwargs={"random": 7})
    timestep = env.reset()
    info = suite.privileged(env)
    assert {"pose", "goal", "success", "collision", "operator_sensors"} <= set(info)
    np.testing.assert_array_equal(info["pose"], get_pose(env.physics))
    assert set(timestep.observation) == {"sonar", "odometry"}
    flat = np.concatenate([v.ravel() for v in timestep.observation.values()])
    for coordinate in info["pose"]:
        assert not np.any(np.isclose(flat, coordinate, atol=1e-9))
    np.testing.assert_array_equal(timestep.observation["sonar"], env.task._scan.readings)


@pytest.mark.parametrize("task", TASKS)
def test_the_operator_is_seen_by_the_sensors_facing_it(task) -> None:
    env = suite.load(task, task_kwargs={"random": 8, "operator": OperatorConfig(side="left")})
    env.reset()
    impaired = []
    for _ in range(3):
        env.step(np.zeros(3))
        impaired.append(suite.privileged(env)["operator_sensors"])
    impaired = np.any(impaired, axis=0)
    assert impaired.any()
    assert set(np.flatnonzero(impaired).tolist()) <= set(range(5, 14))
    clean = suite.load(task, task_kwargs={"random": 8})
    clean.reset()
    clean.step(np.zeros(3))
    assert not suite.privileged(clean)["operator_sensors"].any()


@pytest.mark.parametrize("max_range", [3.0, 8.0])
def test_a_custom_sonar_range_stays_within_the_observation_spec(max_range) -> None:
    config = sonar.SonarConfig(max_range=max_range)
    env = suite.load("corner_t", task_kwargs={"random": 9, "sonar_config": config})
    spec = env.observation_spec()["sonar"]
    assert np.all(spec.maximum == max_range)
    env.reset()
    readings = np.stack([env.step(np.zeros(3)).observation["sonar"] for _ in range(3)])
    for scan in readings:
        spec.validate(scan)
    assert readings.max() == max_range
    if max_range > sonar.MAX_RANGE:
        assert np.any((readings > sonar.MAX_RANGE) & (readings < max_range))


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_long_bang_bang_rollout_stays_sound(task) -> None:
    env = suite.load(task, task_kwargs={"random": 123})
    spec, bounds = env.observation_spec(), env.action_spec().maximum
    rng = np.random.default_rng(0)
    env.reset()
    episodes = 0
    for _ in range(1500):
        timestep = env.step(rng.choice([-1.0, 0.0, 1.0], 3) * bounds)
        assert not env.physics.diverged
        for key, value in timestep.observation.items():
            spec[key].validate(value)
            assert np.all(np.isfinite(value))
        assert 0.0 <= timestep.reward <= 1.0
        if timestep.last():
            assert timestep.discount == 0.0
            assert suite.privileged(env)["collision"] or suite.privileged(env)["success"]
            episodes += 1
            env.reset()
    assert episodes >= 5


def _starts(task: str, n: int, **kwargs) -> np.ndarray:
    poses = []
    for seed in range(n):
        env = suite.load(task, {"random": seed, **kwargs})
        env.reset()
        poses.append(suite.privileged(env)["pose"])
    return np.asarray(poses)


def test_docking_starts_at_the_mark_unless_wide_and_start_scale_scales_the_spread() -> None:
    mark = _starts("docking", 40)
    wide = _starts("docking", 40, wide_start=True)
    # At the mark: 0.5 m across, 0.7 m along, +-10 degrees, as in the corners.
    assert np.ptp(mark[:, 0]) <= 0.5 and np.ptp(mark[:, 1]) <= 0.7
    assert np.abs(mark[:, 2] - np.pi / 2).max() <= np.deg2rad(10.0) + 1e-9
    # Wide: the south half of the room, +-30 degrees.
    assert np.ptp(wide[:, 0]) > 1.0 and np.abs(wide[:, 2] - np.pi / 2).max() > np.deg2rad(10.0)
    half = _starts("corner_t", 40, start_scale=0.5)
    full = _starts("corner_t", 40)
    for k in range(3):  # the same draws, half as far from the region's centre
        centre = 1.2 if k == 1 else (0.0 if k == 0 else np.pi / 2)
        np.testing.assert_allclose(half[:, k] - centre, 0.5 * (full[:, k] - centre), atol=1e-6)
    with pytest.raises(ValueError, match="start_scale"):
        suite.load("corner_t", {"start_scale": 0.0})
    with pytest.raises(ValueError, match="wide_start"):
        suite.load("docking", {"wide_start": "yes"})


def test_positioning_accuracy_is_the_goal_regions_smaller_half_extent() -> None:
    assert suite.positioning_accuracy("docking") == pytest.approx(0.05)
    assert suite.positioning_accuracy("corner_t") == pytest.approx(0.35)
    assert suite.positioning_accuracy("corner_l") == pytest.approx(0.3)


def test_the_gaussian_tolerance_is_dm_controls_bit_for_bit() -> None:
    from dm_control.utils import rewards

    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(-10.0, 10.0, 20000), [0.0, 0.1, 5.0, np.pi, -0.0]])
    for lower, upper, margin in [(0.0, 0.1, 5.0), (0.0, np.deg2rad(35.0), np.pi)]:
        for x in xs.tolist():
            want = rewards.tolerance(
                x, bounds=(lower, upper), margin=margin, sigmoid="gaussian", value_at_margin=0.1
            )
            assert suite.gaussian_tolerance(x, lower, upper, margin) == want, x


def test_the_pose_read_once_per_check_is_get_pose() -> None:
    from priamos import get_pose, set_pose

    env = suite.load("corner_t", {"random": 0})
    env.reset()
    rng = np.random.default_rng(1)
    for _ in range(200):
        set_pose(env.physics, *rng.uniform(-3.0, 3.0, 2), rng.uniform(-20.0, 20.0))
        assert env.physics._xy_yaw() == get_pose(env.physics)
        assert tuple(env.physics.pose().tolist()) == get_pose(env.physics)
        inside, distance, yaw_error = env.physics.goal_terms("goal_region")
        assert inside == env.physics.in_region("goal_region")
        assert distance == env.physics.distance_to("goal_region")
        assert yaw_error == env.physics.yaw_error("goal_region")


def test_the_float_wrap_is_wrap_angle_bit_for_bit() -> None:
    from priamos.data.angles import wrap_angle

    rng = np.random.default_rng(2)
    edges = [k * np.pi for k in range(-6, 7)] + [np.nextafter(np.pi, 0.0), -0.0, 0.0, 1e-300]
    for angle in np.concatenate([rng.uniform(-50.0, 50.0, 100000), edges]).tolist():
        assert wrap_angle(angle) == float(wrap_angle(np.float64(angle))), angle


def _inside_as_numpy(site, x: float, y: float) -> bool:
    """The goal box test as numpy computed it before (frame.T @ offset, against the halves)."""
    local = site.frame.T @ (np.array([x, y, site.centre[2]]) - site.centre)
    return not (abs(local[0]) > site.half[0] or abs(local[1]) > site.half[1])


@pytest.mark.parametrize("task", suite.ALL_TASKS)
def test_the_goal_box_test_on_floats_is_numpys_bit_for_bit(task) -> None:
    physics = suite.load(task).physics
    real = physics._static_site(physics._site_id("goal_region"))
    rng = np.random.default_rng(3)
    sites = [real]
    for yaw in rng.uniform(-np.pi, np.pi, 5):  # the same box, turned
        c, s = np.cos(yaw), np.sin(yaw)
        frame = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        sites.append(physics_module._SiteFrame(real.centre, frame, real.half, float(yaw)))
    near_sides = 0
    for site in sites:
        half = site.half[:2]
        offsets = rng.uniform(-2 * half.max(), 2 * half.max(), (3000, 2)).tolist()
        for _ in range(3000):  # on a side, and a few roundings to either side of it
            axis = rng.integers(2)
            local = np.zeros(3)
            local[axis] = half[axis] * rng.choice([-1, 1])
            local[1 - axis] = rng.uniform(-half[1 - axis], half[1 - axis])
            world = site.frame @ local
            wobble = rng.integers(-4, 5) * np.spacing(max(abs(world[0]), abs(world[1])))
            offsets.append([float(world[0] + wobble), float(world[1] - wobble)])
        cx, cy = site.centre_xy
        for ox, oy in offsets:
            x, y = cx + ox, cy + oy
            dx, dy = x - cx, y - cy  # as goal_terms computes them
            assert site.contains(dx, dy) == _inside_as_numpy(site, x, y), (x, y)
            near = min(
                abs(abs(site.frame[0, i] * dx + site.frame[1, i] * dy) - half[i]) for i in (0, 1)
            )
            near_sides += near <= physics_module._SiteFrame._NEAR_SIDE
    assert near_sides > 1000  # numpy's own arithmetic decided these


def test_the_operator_geom_table_is_isin() -> None:
    from priamos.sim.operator import operator_geoms

    for operator in (OperatorConfig(), OperatorConfig(enabled=False)):
        physics = suite.load("corner_t", {"operator": operator}).physics
        ids = np.arange(-1, physics.model.ngeom)
        assert operator_geoms(physics).size > 0
        want = np.isin(ids, operator_geoms(physics))
        got = physics.is_operator_geom(ids)
        assert got.dtype == want.dtype and np.array_equal(got, want)
