"""`priamos refine --interactive --user-actions` as a person meets it: the window on a virtual X
display, every answer a key sent with xdotool when the window asks for it, then the refined
skill, the report and the rerun recordings checked."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _window import App, screenshot, until

from priamos.experiments.suite_skills import learn_from_files
from priamos.learning.pipeline import LearnConfig
from priamos.learning.skill import Skill
from priamos.sim.demo_recording import record

pytestmark = pytest.mark.slow

FORWARD = [0.1, 0.0, 0.0]  # Up at the initial step size
LEFT = [0.0, 0.1, 0.0]  # Left at the initial step size


@pytest.fixture(scope="module")
def corner_skill(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("skill")
    demos = folder / "corner_t.hdf5"
    list(record("corner_t", 10, 0, demos))
    # e_S's earlier fixed margin of 0.1 m, so that e_S fires within trial 1's first steps in
    # corner_l and the person meets every kind of question in two short trials.
    skill, _, _, _ = learn_from_files([demos], "auto", LearnConfig(error_margin=0.1))
    path = folder / "corner_t.safetensors"
    skill.save(path)
    return path


def _question_box(image: np.ndarray) -> bool:
    """The question in the top right corner: big light text on the overlay's dark box, many
    light-dark edges where the scene there (walls, floor) has few."""
    grey = image[5:90, 700:-5].mean(axis=2)
    light, dark = grey > 220, grey < 160
    edges = (light[:, 3:] & dark[:, :-3]) | (light[:, :-3] & dark[:, 3:])
    return bool(edges.mean() > 0.03)


class ScriptedPerson:
    """Answers whatever the window asks, by key, and notes what it answered."""

    def __init__(self, app: App, shots: Path) -> None:
        self.app, self.shots = app, shots
        self.trial = 0
        self.said: dict[int, list[tuple[str, object]]] = {}
        self.prompts = 0  # new situations so far
        self.criteria = 0
        self.question_shot: Path | None = None
        self.trial_seconds: list[float] = []

    def note(self, question: str, answer: object) -> None:
        self.said.setdefault(self.trial, []).append((question, answer))

    def choose(self, options: list[str], wanted: str) -> None:
        self.app.press(*["Right"] * options.index(wanted), "Return")

    def react(self, line: str) -> bool:
        """React to one printed line; False once the command is done."""
        if m := re.match(r"trial (\d+): Delete in the window stops the robot", line):
            if self.trial:
                self.trial_seconds.append(time.monotonic() - self._started)
            self._started = time.monotonic()
            self.trial = int(m[1])
            if self.trial == 2:
                self.app.press("Delete")  # stop at once: trial 2 shows one step and ends
        elif line.startswith("stopped: "):
            self.note("stop", "stop the robot")
        elif line.startswith("drive: new situation: show me"):
            self.prompts += 1
            if self.trial == 2 or self.prompts == 1:
                self.app.press("Up")
                self.note("new_situation", FORWARD)
            else:
                # Keep the cloned action; by the third new situation, enough: stop the robot.
                self.app.press("Return", *(["Delete"] if self.prompts >= 3 else []))
                self.note("new_situation", None)
        elif line.startswith("drive: show me a corrective step"):
            self.app.press("Left")
            self.note("correction", LEFT)
        elif m := re.match(r"question: (.*) \[(.*)\]$", line):
            question, options = m[1], m[2].split(" | ")
            if self.question_shot is None:
                self.question_shot = self.shots / "question.png"

                def asked():
                    image = screenshot(self.app.display, self.app.window, self.question_shot)
                    return True if _question_box(image) else None

                until(asked, "the question in the window's top right corner")
            if question.startswith("the skill stopped"):
                criterion = "goal" if "reached the goal" in question else "error"
                self.criteria += 1
                right = self.criteria > 1  # the first criterion: wrong, then a correction
                self.choose(options, "yes" if right else "no")
                self.note(f"{criterion}_correct", right)
            elif question.startswith("go on"):
                self.choose(options, "yes")
                self.note("resume", True)
            else:
                assert question.startswith("you stopped the robot"), line
                self.choose(options, "neither")
                self.note("abort_label", None)
        elif line.startswith("evaluation: "):
            keys, value = (["Right", "Right"], 0.5) if self.trial == 1 else (["Left"], -0.25)
            self.app.press(*keys, "Return")
            self.note("evaluation", value)
        elif line.startswith("wrote ") and line.endswith(".json"):
            self.trial_seconds.append(time.monotonic() - self._started)
            return False
        return True


def test_a_person_refines_a_skill_from_the_window(display, tmp_path, corner_skill):
    out, report, rerun = (tmp_path / n for n in ("refined.safetensors", "report.json", "run.rrd"))
    app = App(
        display,
        *("refine", str(corner_skill), "--task", "corner_l", "--trials", "2", "--seed", "14"),
        # The scenario below was chosen on the exact base, on which the skill was learned too.
        *("--base.slip", "0"),
        *("--interactive", "--user-actions", "--pace", "0.2"),
        *("--out", str(out), "--report", str(report), "--rerun", str(rerun)),
    )
    person = ScriptedPerson(app, tmp_path)
    try:
        app.wait_for(r"^trial 1: Delete in the window stops the robot")
        app.find_window()
        person.react(app.lines[-1])
        while person.react(app.wait_for(r".").string):
            pass
        output = app.finish()
    finally:
        app.kill()
    assert app.process.returncode == 0, output
    print(f"seconds per trial with the scripted person: {person.trial_seconds}")

    data = json.loads(report.read_text())
    # Seed 14 meets both rules: in trial 1 e_S fires (called wrong, corrected by a step, then
    # right), trial 2 starts in a new situation and is stopped there (rule 1).
    assert person.criteria >= 2, "no criterion fired in trial 1: choose another seed"
    assert data["trials"][1]["outcome"] == "aborted"
    for k, trial in enumerate(data["trials"], start=1):
        user = trial["user"]
        assert user["who"] == "person in the window"
        assert all(a["how"] in ("key", "stopped") for a in user["answers"]), user["answers"]
        assert [(a["question"], a["answer"]) for a in user["answers"]] == person.said[k]
        shown = [a["action"] for a in user["actions"]]
        assert shown == [a for q, a in person.said[k] if q in ("new_situation", "correction") and a]
    assert data["trials"][1]["steps"] == 0 and data["trials"][1]["C_S"] == 1
    assert data["trials"][1]["user"]["actions"] == [{"step": 0, "action": FORWARD}]
    assert person.question_shot is not None
    assert sum(q == "evaluation" for q, _ in person.said[1] + person.said[2]) == 2

    # Trial 2 stopped before its first action, so nothing adapted the unit it inserted: its
    # action is the key's offset exactly (no cloned unit's fitted weights are).
    skill, refined = Skill.load(corner_skill), Skill.load(out)
    added = refined.control.weights.detach().numpy()[skill.control.n_units :]
    assert len(added) == sum(t["C_S"] for t in data["trials"])
    np.testing.assert_array_equal(added[-1], FORWARD)
    assert not np.any(np.all(skill.control.weights.detach().numpy() == FORWARD, axis=1))

    rerun_exe = Path(sys.executable).with_name("rerun")
    for k in (1, 2):
        path = tmp_path / f"run_trial_{k}.rrd"
        assert path.exists(), output
        events = subprocess.run(
            [str(rerun_exe), "rrd", "print", "-vvv", "--entity", "/learner/events", str(path)],
            capture_output=True,
            text=True,
            check=True,
            timeout=60,
        ).stdout
        # Every answer of the trial among its events, the evaluation with them.
        answers = data["trials"][k - 1]["user"]["answers"]
        assert events.count("answer (question=") == len(answers)
        assert "answer (question=evaluation" in events


def test_sigterm_during_a_question_ends_with_one_line_and_writes_nothing(
    display, tmp_path, corner_skill
):
    out, report = tmp_path / "refined.safetensors", tmp_path / "report.json"
    app = App(
        display,
        *("refine", str(corner_skill), "--task", "corner_l", "--trials", "2", "--seed", "8"),
        *("--base.slip", "0"),  # the exact base, on which the skill was learned
        *("--interactive", "--user-actions", "--out", str(out), "--report", str(report)),
    )
    try:
        # The robot waits for the person: a new situation or a question.
        app.wait_for(r"^(drive: new situation: show me|question: )")
        app.process.terminate()
        output = app.finish()
    finally:
        app.kill()
    assert app.process.returncode == 130, output
    assert "Traceback" not in output
    assert output.strip().splitlines()[-1].startswith("interrupted: nothing was written")
    assert not out.exists() and not report.exists()
