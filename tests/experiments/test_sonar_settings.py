"""The sonar's settings as task, replication and sweep settings (docs/sonar.md): what each
changes, where it reaches, and that a folder of one sonar is not resumed with another."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

import priamos  # noqa: F401  (registers the Gymnasium IDs)
from priamos.data import demos
from priamos.experiments.replication import ReplicateConfig, fingerprint, learn_config, task_kwargs
from priamos.experiments.sweeps import parse_spec
from priamos.sim import env_pool, suite
from priamos.sim.demo_recording import record
from priamos.sim.sonar import DEFAULT_CONFIG, FIRST_CONFIG, MAX_RANGE, SonarConfig, sonar_config

PRIAMOS = [sys.executable, "-c", "from priamos.cli.main import main; main()"]
TINY = ["--tables", "3", "--trials", "1", "--starts", "1", "--no-rerun", "--workers", "1"]


def lost_echoes(critical_angle: float, seeds: range) -> int:
    """Lost echoes over the first scans of the L corner from `seeds`' starts."""
    lost = 0
    for seed in seeds:
        env = suite.load(
            "corner_l", {"random": seed, "sonar": {"critical_angle_deg": critical_angle}}
        )
        lost += int(np.sum(env.reset().observation["sonar"] >= MAX_RANGE))
    return lost


def test_a_wider_critical_angle_hears_more_walls():
    # A ray is echoed up to the critical angle of incidence: widening it can only add echoes.
    narrow, wide = lost_echoes(10.0, range(5)), lost_echoes(45.0, range(5))
    assert wide < narrow


def test_a_task_setting_reaches_the_scan_and_is_named_when_wrong():
    env = suite.load("docking", {"sonar": {"critical_angle_deg": 30, "rays_per_sensor": 9}})
    assert env.task.sonar_config == SonarConfig(critical_angle_deg=30.0, rays_per_sensor=9)
    assert suite.load("docking").task.sonar_config == DEFAULT_CONFIG
    with pytest.raises(ValueError, match=r"sonar: unknown setting\(s\) \['critical'\]"):
        suite.load("docking", {"sonar": {"critical": 30}})
    with pytest.raises(ValueError, match=r"rays_per_sensor expects an integer, got 2.5"):
        sonar_config({"rays_per_sensor": 2.5})
    with pytest.raises(ValueError, match=r"critical_angle_deg: expected degrees in \(0, 90\]"):
        sonar_config({"critical_angle_deg": 120})
    with pytest.raises(ValueError, match=r"blind_zone: expected metres in \[0, 1\], below max"):
        sonar_config({"blind_zone": 6.0})
    with pytest.raises(ValueError, match=r"blind_zone: expected metres in \[0, 1\], below max"):
        sonar_config({"blind_zone": 0.5, "max_range": 0.4})


def test_gymnasium_and_demonstration_files_carry_the_sonar(tmp_path):
    env = gymnasium.make("PRIAMOS/CornerL-v0", sonar={"critical_angle_deg": 35.0})
    assert env.unwrapped._env.task.sonar_config.critical_angle_deg == 35.0
    path = tmp_path / "d.hdf5"
    list(record("corner_t", 1, 0, path, task_kwargs={"sonar": {"critical_angle_deg": 35.0}}))
    assert demos.load(path).env_kwargs["sonar"] == {"critical_angle_deg": 35.0}


def test_the_pool_keeps_environments_of_each_sonar_apart():
    pool = env_pool.EnvPool()
    for angle in (20.0, 30.0, 20.0, 30.0):
        with pool.lease("corner_t", {"random": 1, "sonar": {"critical_angle_deg": angle}}) as env:
            assert env.task.sonar_config.critical_angle_deg == angle
    assert (pool.loads, pool.reuses) == (2, 2)


def test_the_replication_passes_the_sonar_to_every_task_and_to_the_learners_bounds():
    config = ReplicateConfig(sonar={"critical_angle_deg": 30, "blind_zone": 0.2, "max_range": 4})
    for task in ("corner_t", "corner_l", "docking"):
        assert task_kwargs(task, config)["sonar"] == {
            "critical_angle_deg": 30.0,
            "max_range": 4.0,
            "blind_zone": 0.2,
        }
    learn = learn_config(config)
    assert (learn.valid_lo, learn.valid_hi) == (0.2, 4.0)
    assert learn_config(ReplicateConfig()) == ReplicateConfig().learn
    assert "sonar" not in task_kwargs("docking", ReplicateConfig())


def test_the_fingerprint_names_the_sonar_as_it_differs_from_the_first_model():
    # Every folder written before the sonar's settings existed was computed at FIRST_CONFIG and
    # names none: it resumes at that model only.
    assert "sonar" not in fingerprint(ReplicateConfig(sonar=FIRST_CONFIG))
    assert fingerprint(ReplicateConfig(sonar={"critical_angle_deg": 33}))["sonar"] == {
        "critical_angle_deg": 33.0
    }
    # A setting given at its default is the same setting as none given.
    assert fingerprint(ReplicateConfig(sensor_resolution=0.05)) == fingerprint(ReplicateConfig())
    assert fingerprint(ReplicateConfig(sensor_resolution=0.04))["sensor_resolution"] == 0.04


def test_a_sweep_takes_dotted_sonar_names():
    spec = parse_spec('seeds = 1\n[axes]\n"sonar.beam_half_angle_deg" = [8, 20]\n')
    assert [p.config.sonar.beam_half_angle_deg for p in spec.points] == [8.0, 20.0]
    with pytest.raises(ValueError, match=r"spec:3: sonar.noise_std = -1.0: noise_std: expected"):
        parse_spec('seeds = 1\n[axes]\n"sonar.noise_std" = [-1]\n')


def test_a_folder_of_one_sonar_is_not_resumed_with_another(tmp_path, priamos_cli):
    out = tmp_path / "R"
    first = [*PRIAMOS, "replicate", "--out", str(out), "--seed-list", "0", *TINY]
    subprocess.run([*first, "--sonar", "critical_angle_deg=30"], check=True, capture_output=True)
    record_file = json.loads((out / "run.json").read_text())
    assert record_file["settings"]["sonar"] == {"critical_angle_deg": 30.0}
    status, _, err = priamos_cli(*first[3:], "--sonar", "critical_angle_deg=25")
    assert status == 1 and "Traceback" not in err
    assert "critical_angle_deg" in err and "--overwrite" in err
    status, out_text, _ = priamos_cli(*first[3:], "--sonar", "critical_angle_deg=30.0")
    assert status == 0 and "resumed: seeds [0]" in out_text
    # The sonar's own resolution given explicitly is the same setting as none given.
    again = [*first[3:], "--sonar", "critical_angle_deg=30", "--sensor-resolution", "0.05"]
    status, out_text, _ = priamos_cli(*again)
    assert status == 0 and "resumed: seeds [0]" in out_text
    for bad, expected in [
        ("critical_angle_deg", "expected NAME=VALUE"),
        ("critical=3", r"--sonar.critical: unknown setting 'critical' of sonar"),
        ("noise_std=loud", "--sonar.noise_std: expected a number, got 'loud'"),
    ]:
        status, _, err = priamos_cli(*first[3:], "--sonar", bad)
        assert status in (1, 2) and "Traceback" not in err
        assert re.search(expected, err.strip().splitlines()[-1]), err


def test_settings_added_later_are_named_only_away_from_the_value_every_earlier_run_had():
    from priamos.learning.learn_config import LearnConfig

    learn = fingerprint(ReplicateConfig())["learn"]
    assert "p_max" not in learn and "start_states" not in learn and learn["p"] == 0
    padded = ReplicateConfig(learn=LearnConfig(start_states="padded", p=None))
    assert fingerprint(padded)["learn"]["start_states"] == "padded"
    assert fingerprint(padded)["learn"]["p"] is None


def test_learner_settings_by_their_sweep_names_are_checked_and_applied():
    from priamos.cli.commands.replicate import TREE
    from priamos.experiments.replication import ReplicateConfig

    argv = ["--learn.p", "null", "--learn.start_states", "padded", "--learn.rbf.dist_tol", "0.2"]
    got = TREE.parse(TREE.split(argv)[1], ReplicateConfig()).learn
    assert (got.p, got.start_states, got.rbf.dist_tol) == (None, "padded", 0.2)
    for bad, expected in [
        (["--learn.delta_R", "null"], "--learn.delta_R: expected a number, got 'None'"),
        (["--learn.start_states", "late"], "--learn.start_states: expected one of"),
    ]:
        with pytest.raises(ValueError, match=re.escape(expected)):
            TREE.parse(TREE.split(bad)[1], ReplicateConfig())
    # The seed's own settings are not the tree's: each seed sets them.
    with pytest.raises(ValueError, match=r"--learn\.seed: priamos replicate sets it itself"):
        TREE.split(["--learn.seed", "3"])
