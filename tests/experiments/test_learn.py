"""Learning a skill from the suite's own demonstrations and applying it (before refinement)."""

import numpy as np
import pytest

from experiments import cli
from experiments.learn import allowed_sensors, apply_in_suite, learn_from_files
from learning.skill import Skill
from priamos_mj import demos, suite
from priamos_mj.recording import record


@pytest.fixture(scope="module")
def corner_demos(tmp_path_factory):
    path = tmp_path_factory.mktemp("demos") / "corner_t.hdf5"
    list(record("corner_t", 10, 0, path))
    return path


@pytest.fixture(scope="module")
def corner_skill(corner_demos):
    skill, report, _, task = learn_from_files([corner_demos], allowed="auto")
    assert task == "corner_t"
    return skill, report


def test_preprocessing_keeps_most_samples(corner_skill):
    _, report = corner_skill
    total = sum(r.samples for r in report.demos)
    assert 350 <= total <= 550  # ten demonstrations of 40-52 samples, as in the paper
    assert 0.7 * total <= report.kept < total  # null actions go, most samples stay
    assert report.control_units >= 10 and report.critic_units >= 2


def test_skill_drives_up_the_corridor_before_refinement(corner_skill, tmp_path):
    skill, _ = corner_skill
    path = tmp_path / "corner.safetensors"
    skill.save(path)
    loaded = Skill.load(path)
    results = apply_in_suite(loaded, "corner_t", range(100, 106))
    env = suite.load("corner_t", {"random": 100})
    env.reset()
    start = np.linalg.norm(suite.privileged(env)["pose"][:2] - suite.privileged(env)["goal"][:2])
    progress = [start - r["final_distance"] for r in results]
    # The demonstrated strategy carries the robot most of the way: at least 2 m of the ~5.5 m.
    assert np.mean(progress) > 2.0, results
    assert all(r["outcome"] in {"goal", "error", "episode_end", "step_limit"} for r in results)


def test_allowed_sensors_choices(corner_demos):
    demo_set = demos.load(corner_demos)
    assert allowed_sensors([demo_set], "all")[0] == list(range(24))
    assert allowed_sensors([demo_set], "0,3,5")[0] == [0, 3, 5]
    detected, line = allowed_sensors([demo_set], "auto")
    assert "ground truth" in line and len(detected) < 24
    with pytest.raises(ValueError, match="--allowed"):
        allowed_sensors([demo_set], "north")
    with pytest.raises(ValueError, match=r"0\.\.23"):
        allowed_sensors([demo_set], "0,24")


def test_learn_command_writes_a_skill_and_refuses_bad_files(corner_demos, tmp_path, capsys):
    out = tmp_path / "skill.safetensors"
    with pytest.raises(SystemExit) as ok:
        cli.main(["learn", str(corner_demos), "--out", str(out)])
    assert ok.value.code == 0
    printed = capsys.readouterr().out
    assert "C_S:" in printed and "relevant actions" in printed
    assert Skill.load(out).n_sensors == 24
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n truncated")
    with pytest.raises(SystemExit) as failed:
        cli.main(["learn", str(bad), "--out", str(tmp_path / "other.safetensors")])
    assert failed.value.code == 1
    assert str(bad) in capsys.readouterr().err
    assert not (tmp_path / "other.safetensors").exists()
