"""The base's slip as a replication, sweep, comparison and command-line setting (docs/slip.md):
where it reaches, how a folder names it, and that a folder of one base is not resumed with
another (an exact-base folder, as every earlier one, resumes with `--base slip=0`)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from priamos.data import demos
from priamos.experiments.comparison import CompareConfig
from priamos.experiments.replication import ReplicateConfig, fingerprint, task_kwargs
from priamos.experiments.sweeps import parse_spec
from priamos.sim import slip, suite
from priamos.sim.demo_recording import record

PRIAMOS = [sys.executable, "-c", "from priamos.cli.main import main; main()"]
TINY = ["--tables", "3", "--trials", "1", "--starts", "1", "--no-rerun", "--workers", "1"]


def test_the_replication_drives_the_slipping_base_and_names_every_setting():
    config = ReplicateConfig()
    assert config.base == slip.MECANUM
    expected = {"base": dict(slip.MECANUM.__dict__)}
    assert {t: task_kwargs(t, config)["base"] for t in ("docking", "corner_t")} == {
        "docking": expected["base"],
        "corner_t": expected["base"],
    }
    assert fingerprint(config)["base"] == expected["base"]
    # The exact base names none: every folder written before the model resumes at it.
    exact = ReplicateConfig(base={"slip": 0.0})
    assert "base" not in fingerprint(exact) and "base" not in task_kwargs("docking", exact)
    doubled = ReplicateConfig(base={"slip": 2.0})
    assert fingerprint(doubled)["base"]["slip"] == 2.0


def test_a_sweep_takes_dotted_base_names():
    spec = parse_spec('seeds = 1\n[axes]\n"base.slip" = [0, 0.5, 1, 2]\n')
    assert [p.config.base.slip for p in spec.points] == [0.0, 0.5, 1.0, 2.0]
    with pytest.raises(ValueError, match=r"spec:3: base.lateral = -1.0: .*base.lateral: expected"):
        parse_spec('seeds = 1\n[axes]\n"base.lateral" = [-1]\n')


def test_the_comparison_loads_every_environment_on_its_base():
    assert CompareConfig().task_kwargs == {"base": dict(slip.MECANUM.__dict__)}
    assert CompareConfig(base={"slip": 0.0}).task_kwargs == {}


def test_a_demonstration_file_says_which_base_its_teacher_drove(tmp_path):
    path = tmp_path / "d.hdf5"
    list(record("corner_t", 1, 3, path, task_kwargs=slip.task_settings(slip.MECANUM)))
    loaded = demos.load(path)
    assert loaded.env_kwargs["base"]["slip"] == 1.0
    # The file's settings make the same task again (what diagnosis and review re-create).
    env = suite.load("corner_t", {**loaded.env_kwargs, "random": 0})
    assert env.task.base_config == slip.MECANUM


def test_a_folder_of_one_base_is_not_resumed_with_another(tmp_path, priamos_cli):
    out = tmp_path / "R"
    first = [*PRIAMOS, "replicate", "--out", str(out), "--seed-list", "0", *TINY]
    subprocess.run([*first, "--base", "slip=0"], check=True, capture_output=True)
    settings = json.loads((out / "run.json").read_text())["settings"]
    assert "base" not in settings  # the exact base: as every folder before the model
    status, _, err = priamos_cli(*first[3:])  # the default base slips
    assert status == 1 and "Traceback" not in err
    assert "base" in err and "--overwrite" in err
    status, text, _ = priamos_cli(*first[3:], "--base", "slip=0.0")
    assert status == 0 and "resumed: seeds [0]" in text
    for bad, expected in [
        ("slip", "expected NAME=VALUE"),
        ("grip=3", r"--base.grip: unknown setting 'grip' of base; expected one of"),
        ("slip=4", r"base.slip: 4 x lateral_loss 0.15 = 0.6; expected below 0.5"),
    ]:
        status, _, err = priamos_cli(*first[3:], "--base", bad)
        assert status in (1, 2) and "Traceback" not in err
        assert re.search(expected, err.strip().splitlines()[-1]), err


def test_diagnose_takes_a_files_base_from_the_file_and_refuses_another(priamos_cli):
    status, _, err = priamos_cli(
        "diagnose",
        "tests/fixtures/v0.1.0/skill.safetensors",
        "--task",
        "docking",
        "--from-demos",
        "tests/fixtures/v0.1.0/demo.hdf5",
        "--base",
        "slip=0",
    )
    assert status in (1, 2) and "Traceback" not in err
    assert "give no --wide-start, --docking-bay or --base.* setting with it" in err
