"""Learning a skill from the suite's own demonstrations and applying it (before refinement)."""

import numpy as np
import pytest
import torch

from priamos.cli import main as cli
from priamos.data import demos
from priamos.experiments.suite_skills import allowed_sensors, apply_in_suite, learn_from_files
from priamos.learning.skill import Skill
from priamos.sim import suite
from priamos.sim.demo_recording import record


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
    # Ten demonstrations of the paper's 40-52 samples each, within a factor 1.5 either way:
    # the teacher's speeds are ours, not the paper's operator's.
    assert len(report.demos) == 10
    assert all(40 / 1.5 <= r.samples <= 52 * 1.5 for r in report.demos)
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
    seeds = range(100, 112)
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
    # in three of four runs (a robot that stands still or turns into a wall makes no such
    # progress; the unrefined skill is not free of collisions, so not in every run).
    assert np.mean(np.asarray(progress) > 2.0) >= 0.75, (progress, results)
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
    from priamos.experiments.suite_refinement import refine_in_suite
    from priamos.learning.refine import STEP_LIMIT, RefineConfig
    from priamos.sim.users import TerminalUser

    skill, _ = corner_skill
    answers = iter(["maybe", "n", "two", "0.5"])  # a wrong answer is asked again
    said = []
    user = TerminalUser(ask=lambda q: (said.append(q), next(answers))[1], say=said.append)
    config = RefineConfig(max_steps=3, explore=False)
    _, (result,) = refine_in_suite(skill, "corner_t", 1, 0, user, config)
    assert result.outcome == STEP_LIMIT and result.steps == 3 and result.evaluation == 0.5
    assert any("[g]oal state" in s for s in said) and any("-1 (bad)" in s for s in said)
    assert sum("step" in s for s in said) == 3  # the text trace, one line per step
    # Ctrl-C stops the robot: the next question is an abort.
    user.interrupt()
    assert user.abort(0, np.zeros(3)) and user.reason == "person"


class _Policy:
    """One person's answers, abstractly: shown to the window as keys, to the terminal as text.

    In a new situation: forward at the first, keep the cloned action after, and stop the robot
    at the third; the first criterion is wrong (a step sideways corrects it, then go on), later
    ones right; a stop is "neither"; the evaluation +0.5."""

    def __init__(self) -> None:
        self.new = self.criteria = 0

    def answer(self, kind: str) -> str:
        if kind == "new":
            self.new += 1
            return "forward" if self.new == 1 else "keep+stop" if self.new == 3 else "keep"
        if kind == "criterion":
            self.criteria += 1
            return "no" if self.criteria == 1 else "yes"
        return {"correction": "left", "resume": "yes", "label": "neither", "evaluation": "+0.5"}[
            kind
        ]


def _kind(text: str) -> str:
    for start, kind in (
        ("new situation", "new"),
        ("show me a corrective", "correction"),
        ("the skill stopped", "criterion"),
        ("go on", "resume"),
        ("you stopped", "label"),
        ("how well", "evaluation"),
    ):
        if text.startswith(start):
            return kind
    raise AssertionError(f"unexpected question {text!r}")


def _window_person(policy: _Policy):
    import contextlib

    from priamos.sim.users.window_user import WindowConfig, WindowUser
    from priamos.sim.window import teleop, viewer

    keys = {
        "forward": [teleop.KEY_UP],
        "keep": [teleop.KEY_ENTER],
        "keep+stop": [teleop.KEY_ENTER, teleop.KEY_DELETE],
        "left": [teleop.KEY_LEFT],
        "yes": [teleop.KEY_ENTER],
        "no": [teleop.KEY_RIGHT, teleop.KEY_ENTER],
        "neither": [teleop.KEY_RIGHT, teleop.KEY_RIGHT, teleop.KEY_ENTER],
        "+0.5": [teleop.KEY_RIGHT, teleop.KEY_RIGHT, teleop.KEY_ENTER],
    }

    class Handle:
        cam = None

        def __init__(self, model):
            import mujoco

            self.cam, self.user_scn = mujoco.MjvCamera(), mujoco.MjvScene(model, 1000)

        def is_running(self):
            return True

        def lock(self):
            return contextlib.nullcontext()

        def set_texts(self, texts):
            pass

        def sync(self):
            pass

    @contextlib.contextmanager
    def window(env, key_callback=None):
        shown = viewer.TaskViewer(env.physics, "follow", viewer.FollowCamera())
        shown.handle = Handle(env.physics.model.ptr)
        yield shown

    def say(line: str) -> None:
        prefix, _, text = line.partition(": ")
        if prefix in ("question", "evaluation", "drive"):
            for key in keys[policy.answer(_kind(text))]:
                user.on_key(key)

    user = WindowUser(WindowConfig(pace=0.0, frame=0.01), say=say, open_window=window)
    return user


def _terminal_person(policy: _Policy):
    from priamos.sim.users import TerminalUser

    typed = {"forward": "f", "keep": "", "left": "l", "yes": "y", "no": "n", "neither": "n"}

    def ask(prompt: str) -> str:
        answer = policy.answer(_kind(prompt))
        if answer == "keep+stop":
            user.interrupt()  # Ctrl-C
            answer = "keep"
        return typed.get(answer, answer)

    user = TerminalUser(ask=ask, say=lambda line: None)
    return user


@pytest.fixture(scope="module")
def tight_corner_skill(corner_demos):
    """The corner skill with e_S's earlier fixed margin of 0.1 m: in corner_l its e_S fires
    within a few steps, so that one short trial asks every kind of question."""
    from priamos.learning.pipeline import LearnConfig

    skill, *_ = learn_from_files([corner_demos], "auto", LearnConfig(error_margin=0.1))
    return skill


def test_window_and_terminal_share_one_protocol(tight_corner_skill):
    """The same answers, given by keys in the window or typed at the terminal, refine the skill
    the same way and are recorded the same way: only where they come from differs."""
    from priamos.experiments.suite_refinement import person_record, refine_in_suite
    from priamos.learning.refine import RefineConfig

    skill = tight_corner_skill

    def trial(make, seed):
        # The grown known interval: after e_S is called wrong the run goes on to a new
        # situation (with the paper's cube e_S fires again a step later, before any new one).
        config = RefineConfig(seed=seed, ask_user_action=True, known_region="grow")
        user = make(_Policy())
        refined, (result,) = refine_in_suite(skill, "corner_l", 1, seed, user, config)
        getattr(user, "close", lambda: None)()
        return refined, result, person_record(user)

    def asks_everything(said) -> bool:
        # e_S fires twice (called wrong, then right) and a new situation comes.
        questions = [a["question"] for a in said["answers"]]
        return questions.count("error_correct") == 2 and "new_situation" in questions

    # The first start (from 26 on) whose trial asks every kind of question: which one does
    # depends on the physics, not on the protocol under test.
    seed = next(s for s in range(26, 46) if asks_everything(trial(_terminal_person, s)[2]))
    runs = {
        name: trial(make, seed)
        for name, make in (("window", _window_person), ("terminal", _terminal_person))
    }
    (w_skill, w_result, w_said), (t_skill, t_result, t_said) = runs["window"], runs["terminal"]
    assert w_said["who"] == "person in the window" and t_said["who"] == "person at the terminal"

    def answers(said):
        return [(a["step"], a["question"], a["answer"]) for a in said["answers"]]

    assert answers(w_said) == answers(t_said)
    assert w_said["actions"] == t_said["actions"]
    assert w_result.row() == t_result.row()
    assert torch.equal(w_skill.control.weights, t_skill.control.weights)
    # What this person said in corner_l: e_S wrong once (then a sideways step and on), a
    # forward step for the first new situation, e_S right.
    questions = [q for _, q, _ in answers(w_said)]
    assert questions.count("error_correct") == 2 and "correction" in questions
    assert "new_situation" in questions
    assert [0.1, 0.0, 0.0] in [a["action"] for a in w_said["actions"]]
    # The corrective step is the next action executed, at the step it was given.
    step = next(a["step"] for a in w_said["actions"] if a["action"] == [0.0, 0.1, 0.0])
    np.testing.assert_allclose(w_result.record.actions[step], [0.0, 0.1, 0.0])
    events = [e["kind"] for e in w_result.record.events]
    assert events.index("error_corrected") < events.index("correction")


def test_a_corrective_step_moves_the_control_function_toward_it_at_that_state(corner_skill):
    import copy

    from priamos.learning import refine
    from priamos.learning.refine import RefineConfig, TrialRecord

    skill, _ = corner_skill
    skill = copy.deepcopy(skill)
    env = suite.load("corner_l", {"random": 0})
    y = np.asarray(env.reset().observation["sonar"])
    x = skill.state([y])
    greedy = skill.act(x)
    wanted = np.clip(greedy + np.array([0.0, 0.08, 0.0]), skill.action_lo, skill.action_hi)

    class Corrects:
        def correction(self, criterion):
            return wanted

    rec = TrialRecord()
    config = RefineConfig()
    out = refine._corrective_step(skill, Corrects(), "error", x, greedy, config, rec)
    np.testing.assert_array_equal(out, wanted)
    after = skill.act(x)
    assert np.linalg.norm(after - wanted) < np.linalg.norm(greedy - wanted)
    assert rec.events == [{"step": 0, "kind": "correction", "action": list(wanted)}]
    # A user without the method is asked nothing and nothing changes.
    assert refine._corrective_step(skill, object(), "error", x, after, config, rec) is None
    np.testing.assert_array_equal(skill.act(x), after)


def test_interactive_means_the_window_where_there_is_a_display(monkeypatch):
    from priamos.cli.commands.refine import _person
    from priamos.sim.users import TerminalUser
    from priamos.sim.users.window_user import WindowUser

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert type(_person(None)) is TerminalUser
    monkeypatch.setenv("DISPLAY", ":99")
    user = _person(0.5)
    assert isinstance(user, WindowUser) and user.window.pace == 0.5


def test_refine_writes_each_trial_to_rerun_and_refuses_to_replace_one(
    corner_skill, tmp_path, capsys
):
    skill, _ = corner_skill
    path = tmp_path / "corner.safetensors"
    skill.save(path)
    rerun = tmp_path / "run.rrd"
    argv = ["refine", str(path), "--task", "corner_t", "--trials", "1", "--rerun", str(rerun)]
    with pytest.raises(SystemExit) as ok:
        cli.main([*argv, "--out", str(tmp_path / "a.safetensors")])
    assert ok.value.code == 0
    assert (tmp_path / "run_trial_1.rrd").stat().st_size > 0
    assert f"wrote {tmp_path / 'run_trial_1.rrd'}" in capsys.readouterr().out
    for extra, named in (
        ([], "run_trial_1.rrd exists"),
        (["--rerun", str(tmp_path / "run.txt")], "ending in .rrd"),
        (["--pace", "-1", "--rerun", str(tmp_path / "other.rrd")], "--pace"),
    ):
        with pytest.raises(SystemExit) as failed:
            cli.main([*argv, *extra, "--out", str(tmp_path / "b.safetensors")])
        assert failed.value.code == 1 and named in capsys.readouterr().err
        assert not (tmp_path / "b.safetensors").exists()
