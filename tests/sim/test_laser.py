"""The laser scanner beside the sonar: its sector reduction (shared with the bag import), its
ranges against the scene's geometry, the task's sensor setting and the files that keep it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from priamos import set_pose
from priamos.cli import main as cli
from priamos.data import demos
from priamos.data.rosbag import importing
from priamos.data.sectors import beam_sectors, scan_sectors
from priamos.data.sensors import SENSORS, sensor_spec
from priamos.experiments.suite_skills import (
    check_skill_sensor,
    learn_from_files,
    with_sensor_bounds,
)
from priamos.learning.pipeline import LearnConfig
from priamos.learning.skill import sensor_of
from priamos.sim import laser, suite
from priamos.sim.demo_recording import record
from priamos.sim.users import SimulatedUser, UserConfig

LOST = SENSORS["laser"].lost


# -- the reduction -------------------------------------------------------------------------
def test_each_sector_reads_its_nearest_return_and_lost_where_none():
    angles = np.radians(np.arange(-90.0, 91.0))
    ranges = np.full(angles.size, 3.0)
    ranges[90] = 1.25  # straight ahead: sector 0
    ranges[90 + 45] = 0.5  # 45 degrees left: sector 3
    ranges[0] = np.inf  # -90 degrees: no return
    out = scan_sectors(ranges, angles[0], math.radians(1.0), 0.0, LOST, lost=LOST)
    assert out[0] == 1.25 and out[3] == 0.5
    # The rear half (sectors 7..17) has no beam of a front scanner: lost.
    assert np.all(out[7:18] == LOST)
    # Sector 18 (-90 degrees, -97.5..-82.5) keeps the beams -82..-89 that returned.
    assert out[18] == 3.0


def test_a_backward_scanner_lands_in_the_rear_sectors():
    out = scan_sectors([2.0], 0.0, 0.0, 0.0, LOST, lost=LOST, mount_yaw=math.pi)
    assert out[12] == 2.0 and np.sum(out < LOST) == 1


def test_a_beam_on_a_boundary_belongs_to_the_sector_counter_clockwise_of_it():
    assert beam_sectors(np.radians([7.5, -7.5, 352.5, 22.4, 180.0])).tolist() == [1, 0, 0, 1, 12]


def test_the_bag_import_reduces_a_laser_scan_with_the_same_function():
    assert importing.scan_sectors is scan_sectors
    # The bag import's default keeps the sonar's lost value (its readings stand for a ring's).
    out = scan_sectors([6.0, 1.0], 0.0, math.radians(15), 0.05, 30.0)
    assert out[0] == 5.0 and out[1] == 1.0


# -- the scanner in a scene ------------------------------------------------------------------
def test_the_front_sector_reads_the_distance_from_the_scanner_to_a_facing_wall():
    env = suite.load("docking", {"random": 0})
    physics = env.physics
    set_pose(physics, 0.0, 0.0, -math.pi / 2)  # facing the south wall, its face at y = -3.0
    ids = physics.model.name2id("laser_front", "site")
    scanner_y = float(physics.data.site_xpos[ids][1])
    readings = laser.read(physics)  # noiseless
    assert readings[0] == pytest.approx(3.0 + scanner_y, abs=1e-9)
    assert np.all(readings < LOST)  # a closed room: every sector sees a wall
    # The robot never sees itself: no sector reads less than the hull's half-width.
    assert readings.min() > 0.25


def test_noise_has_the_datasheet_spread_and_its_own_stream():
    env = suite.load("docking", {"random": 0})
    physics = env.physics
    set_pose(physics, 0.0, 0.0, -math.pi / 2)
    clean = laser.scan(physics).ranges["laser_front"]
    rng = laser.episode_noise(np.random.RandomState(3))
    noisy = np.stack([laser.scan(physics, rng).ranges["laser_front"] for _ in range(40)])
    spread = float(np.std(noisy - clean))
    assert 0.004 < spread < 0.006  # LMS200: 5 mm (1 sigma)
    state = np.random.RandomState(3)
    before = state.get_state()[1].copy()
    laser.episode_noise(state)
    assert np.array_equal(state.get_state()[1], before)  # seeded without drawing


def test_a_bad_laser_config_is_refused_by_name():
    with pytest.raises(ValueError, match=r"LaserConfig\.scanners"):
        laser.LaserConfig(scanners=("laser_left",))
    with pytest.raises(ValueError, match=r"LaserConfig\.max_range"):
        laser.LaserConfig(max_range=80.0)
    assert laser.LaserConfig().beams == 181
    assert laser.LaserConfig(step_deg=0.5).beams == 361


def test_an_unknown_sensor_is_refused_naming_the_known_ones():
    with pytest.raises(
        ValueError, match=r"sensor: expected one of \['laser', 'laser_front', 'sonar'\]"
    ):
        suite.load("corner_t", {"sensor": "radar"})
    with pytest.raises(ValueError, match="sensor"):
        sensor_spec("lidar")


# -- the task ---------------------------------------------------------------------------------
def _run(task_kwargs: dict, steps: int = 4) -> list:
    env = suite.load("corner_t", {"random": 5, **task_kwargs})
    ts = env.reset()
    out = [ts.observation]
    for _ in range(steps):
        ts = env.step(np.array([0.2, 0.0, 0.05]))
        out.append(ts.observation)
    return out


def test_the_laser_task_observes_both_and_its_sonar_and_starts_are_the_sonar_runs():
    with_laser = _run({"sensor": "laser"})
    sonar_only = _run({})
    assert "laser" not in sonar_only[0]
    for a, b in zip(with_laser, sonar_only, strict=True):
        assert np.array_equal(a["sonar"], b["sonar"])
        assert np.array_equal(a["odometry"], b["odometry"])
        assert a["laser"].shape == (24,) and np.all((a["laser"] > 0) & (a["laser"] <= LOST))
    again = _run({"sensor": "laser"})
    assert all(
        np.array_equal(a["laser"], b["laser"]) for a, b in zip(with_laser, again, strict=True)
    )
    spec = suite.load("corner_t", {"sensor": "laser"}).observation_spec()["laser"]
    assert spec.shape == (24,) and float(spec.maximum.max()) == LOST


def test_the_users_look_ahead_leaves_the_laser_noise_where_it_was():
    def run(look: bool) -> np.ndarray:
        env = suite.load("corner_t", {"random": 2, "sensor": "laser", "end_at_goal": False})
        env.reset()
        user = SimulatedUser(UserConfig(horizon=3))
        user.begin(env)
        user.watch(lambda scans: np.array([0.2, 0.0, 0.0]))
        if look:
            user.heads_into_wall(np.array([0.2, 0.0, 0.0]), 3)
        return env.step(np.array([0.2, 0.0, 0.0])).observation["laser"]

    assert np.array_equal(run(True), run(False))


# -- files and skills ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def laser_demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("laser") / "docking.hdf5"
    list(record("docking", 2, 0, path, task_kwargs={"sensor": "laser"}))
    return path


def test_a_laser_recording_keeps_both_sensors_and_names_the_laser(laser_demos):
    loaded = demos.load(laser_demos)
    assert loaded.env_kwargs["sensor"] == "laser"
    assert "also recorded: laser (learn with --sensor laser)" in demos.summarize(loaded)
    for e in loaded.episodes:
        assert e.laser.shape == e.sonar.shape
        assert np.array_equal(e.readings("laser"), e.laser)
    # The same episodes recorded without the laser: the sonar and the path do not move.
    sonar_path = laser_demos.with_name("docking_sonar.hdf5")
    list(record("docking", 2, 0, sonar_path))
    for a, b in zip(loaded.episodes, demos.load(sonar_path).episodes, strict=True):
        assert b.laser is None
        assert np.array_equal(a.sonar, b.sonar) and np.array_equal(a.poses, b.poses)
    with pytest.raises(ValueError, match="no laser readings"):
        demos.load(sonar_path).episodes[0].readings("laser")
    with pytest.raises(ValueError, match=r"docking_sonar.hdf5: holds no laser readings"):
        learn_from_files([sonar_path], sensor="laser")


def test_a_laser_skill_names_its_sensor_and_runs_only_on_it(laser_demos, tmp_path, capsys):
    skill, _, _, _ = learn_from_files([laser_demos], "auto", sensor="laser")
    assert sensor_of(skill) == "laser"
    cfg = with_sensor_bounds(LearnConfig(), "laser")
    assert (cfg.valid_lo, cfg.valid_hi, cfg.sensor_resolution) == (0.0, 8.0, 0.01)
    assert with_sensor_bounds(LearnConfig(), "sonar") == LearnConfig()
    path = tmp_path / "laser.safetensors"
    skill.save(path)
    assert check_skill_sensor(skill, None) == "laser"
    base = ["apply", str(path), "--task", "docking", "--starts", "1", "--max-steps", "5"]
    with pytest.raises(SystemExit) as refused:
        cli.main([*base, "--sensor", "sonar"])
    err = capsys.readouterr().err
    assert refused.value.code == 1 and "learned from the laser's readings" in err
    assert err.count("\n") == 1  # one line
    out = tmp_path / "runs.json"
    with pytest.raises(SystemExit) as ok:
        cli.main([*base, "--out", str(out)])
    assert ok.value.code == 0 and '"sensor": "laser"' in out.read_text()


def test_the_front_scanner_alone_sees_ahead_and_loses_the_rear(laser_demos):
    env = suite.load("docking", {"random": 0, "sensor": "laser_front"})
    obs = env.reset().observation
    assert "laser" not in obs
    front = obs["laser_front"]
    assert np.all(front[7:18] == LOST)  # no beam of a front scanner reaches them
    assert np.all(front[[0, 1, 2, 3, 4, 5, 6, 18, 19, 20, 21, 22, 23]] < LOST)
    # Both-scanner recordings are not the front scanner's: refused, naming both.
    with pytest.raises(ValueError, match="the laser's readings, not the laser_front's"):
        learn_from_files([laser_demos], sensor="laser_front")
