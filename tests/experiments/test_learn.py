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
    # The critic's targets take two values, C_S's many: the critic needs fewer units.
    assert report.critic_units < report.control_units <= report.kept
    # Footnote 2 in cm: sideways motion counts, so all three components are relevant.
    assert report.relevant_actions == [0, 1, 2]


def test_skill_drives_up_the_corridor_before_refinement(corner_skill, tmp_path):
    skill, _ = corner_skill
    path = tmp_path / "corner.safetensors"
    skill.save(path)
    loaded = Skill.load(path)
    assert loaded.info["task"] == "corner_t" and loaded.info["sample_period"] == 1.0
    seeds = range(100, 106)
    results = apply_in_suite(loaded, "corner_t", seeds)
    progress = []
    for seed, result in zip(seeds, results, strict=True):
        env = suite.load("corner_t", {"random": seed})
        env.reset()
        start = suite.privileged(env)
        progress.append(
            np.linalg.norm(start["pose"][:2] - start["goal"][:2]) - result["final_distance"]
        )
    # The demonstrated strategy carries the robot up the corridor: at least 2 m of the ~5.5 m
    # in every run (a robot that stands still or turns into a wall makes no such progress).
    assert min(progress) > 2.0, (progress, results)
    # Before refinement the paper's trial 1 fails too; what must hold is that a run counted a
    # success ended by t_S in the goal region, and that a run reaching the goal is counted.
    for r in results:
        if r["success"]:
            assert r["outcome"] == "goal" and r["reached"] and not r["collision"]
        if r["outcome"] == "goal" and not r["reached"]:
            assert not r["success"]  # t_S fired away from the goal: not a success
        assert r["outcome"] in ("goal", "error", "episode_end", "step_limit")


def test_skill_for_another_sample_period_is_refused(corner_skill):
    skill, _ = corner_skill
    skill.info["sample_period"] = 0.5
    try:
        with pytest.raises(ValueError, match="sample period"):
            apply_in_suite(skill, "corner_t", [0])
    finally:
        skill.info["sample_period"] = 1.0


def test_allowed_sensors_choices(corner_demos):
    demo_set = demos.load(corner_demos)
    assert allowed_sensors([demo_set], "all")[0] == list(range(24))
    assert allowed_sensors([demo_set], "0,3,5")[0] == [0, 3, 5]
    allowed, line = allowed_sensors([demo_set], "auto")
    truth = {i for e in demo_set.episodes for i in e.operator_sensors}
    assert truth and set(range(24)) - set(allowed) == truth, line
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


def test_refine_command_writes_the_refined_skill_and_the_report(corner_skill, tmp_path, capsys):
    import json

    skill, _ = corner_skill
    path = tmp_path / "corner.safetensors"
    skill.save(path)
    original = path.read_bytes()
    out, report = tmp_path / "refined.safetensors", tmp_path / "report.json"
    argv = ["refine", str(path), "--task", "corner_l", "--trials", "2", "--seed", "3"]
    argv += ["--out", str(out), "--report", str(report)]
    with pytest.raises(SystemExit) as ok:
        cli.main(argv)
    assert ok.value.code == 0
    printed = capsys.readouterr().out
    assert "trial 1" in printed and "C_S" in printed and "success" in printed
    data = json.loads(report.read_text())
    assert data["task"] == "corner_l" and data["seed"] == 3 and len(data["trials"]) == 2
    refined = Skill.load(out)
    for row in data["trials"]:
        assert {"C_S", "r_S", "t_S", "e_S", "success", "reached", "evaluation", "outcome"} <= set(
            row
        )
        assert isinstance(row["C_S"], int) and isinstance(row["success"], bool)
    added = sum(row["C_S"] for row in data["trials"])
    assert refined.control.n_units == skill.control.n_units + added
    assert path.read_bytes() == original  # the input is never touched
    with pytest.raises(SystemExit) as again:
        cli.main(argv)
    assert again.value.code == 1 and "--overwrite" in capsys.readouterr().err


def test_interactive_user_answers_through_the_same_code_path(corner_skill):
    from experiments.refine import refine_in_suite
    from learning.refine import STEP_LIMIT, RefineConfig
    from priamos_mj.user import TerminalUser

    skill, _ = corner_skill
    answers = iter(["maybe", "n", "two", "0.5"])  # a wrong answer is asked again
    said = []
    user = TerminalUser(
        ask=lambda q: (said.append(q), next(answers))[1], say=said.append, watch=False
    )
    config = RefineConfig(max_steps=3, explore=False)
    _, (result,) = refine_in_suite(skill, "corner_t", 1, 0, user, config)
    assert result.outcome == STEP_LIMIT and result.steps == 3 and result.evaluation == 0.5
    assert any("[g]oal state" in s for s in said) and any("-1 (bad)" in s for s in said)
    assert sum("step" in s for s in said) == 3  # the text trace, one line per step
    # Escape in the window stops the robot as Ctrl-C does: the next question is an abort.
    user.on_key(TerminalUser.KEY_ABORT)
    assert user.abort(0, np.zeros(3)) and user.reason == "person"
