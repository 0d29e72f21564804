"""A person as the refinement user (paper, Section 6): the protocol's questions in words.

`PersonUser` puts the questions of rules 1 and 2 and the evaluation to a person and keeps their
answers with the step; where the answers come from (the terminal, a window) is a subclass's
three primitives. The simulated user (`priamos.sim.users.simulated`) still watches the run, so
that what a person says can be held against the true pose.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from priamos.sim.users.simulated import ERROR, GOAL, SimulatedUser, UserConfig
from priamos.sim.window.teleop import KeyConfig


@dataclasses.dataclass(frozen=True)
class Option:
    """One answer to a question: what the protocol gets, the words shown, the letter typed."""

    value: Any
    label: str
    letter: str


# The questions of rules 1 and 2, the same wherever the person answers them.
ABORT_LABEL = (
    "you stopped the robot: is this",
    (
        Option(GOAL, "a goal state", "g"),
        Option(ERROR, "an error state", "e"),
        Option(None, "neither", "n"),
    ),
)
YES_NO = (Option(True, "yes", "y"), Option(False, "no", "n"))
EVALUATION = "how well did it do, from -1 (bad) to 1 (perfect)?"
NEW_SITUATION = "new situation: show me"
CORRECTION = "show me a corrective step from here"


def criterion_question(criterion: str) -> str:
    what = "it reached the goal" if criterion == GOAL else "something is wrong"
    return f"the skill stopped: it thinks {what}. Is that right?"


class PersonUser(SimulatedUser):
    """A person as the user: the protocol's questions put to a person, their answers kept.

    Where the answers come from is three primitives that a subclass gives: `choose` (one of a
    few options), `scale` (a number in [-1, 1]) and `drive` (a movement key, or none to keep
    what the skill would do). Everything else, the order of the questions, what each answer
    means to refinement and the record of them (`answers`, per trial: every answer and every
    action the person gave, with the step), is shared, so a person at the terminal and one at
    the window meet the same protocol. The true pose is noted for recordings because the person
    sees the robot; nothing of it reaches the learner.
    """

    who = "person"

    def __init__(self, keys: Any = None) -> None:
        super().__init__(UserConfig(look_ahead=False))
        self.keys = keys or KeyConfig()
        self.trial = 0
        self.step = 0  # actions executed so far in this trial
        self.answers: list[dict[str, Any]] = []
        self._interrupted = False

    # -- where the answers come from ----------------------------------------------------------
    def choose(self, question: str, options: tuple[Option, ...]) -> tuple[Any, str]:
        """One of `options`' values, and how it was given."""
        raise NotImplementedError

    def scale(self, question: str) -> tuple[float, str]:
        """A value in [-1, 1], and how it was given."""
        raise NotImplementedError

    def drive(self, question: str, kept: np.ndarray | None) -> tuple[np.ndarray | None, str]:
        """An offset (Dx, Dy, Dalpha) the person shows, or None to keep `kept` (what the skill
        would do; None: do nothing), and how it was given."""
        raise NotImplementedError

    # -- the protocol ---------------------------------------------------------------------------
    def interrupt(self) -> None:
        """Stop the robot: the next `abort` ends the run (Ctrl-C, or the window's stop key)."""
        self._interrupted = True

    def begin(self, env: Any) -> None:
        super().begin(env)
        self.trial += 1
        self.step = 0
        self.answers = []
        self._interrupted = False

    def abort(self, step: int, action: np.ndarray) -> bool:
        self._steps = self.step = step
        self._note_pose(step)
        self._stopped = self._interrupted
        self._interrupted = False
        if self._stopped:
            self.reason = "person"
            self._record("stop", "stop the robot", "stopped")
        else:
            self.step = step + 1  # the action is executed next
        return self._stopped

    def abort_label(self) -> str | None:
        question, options = ABORT_LABEL
        label, how = self.choose(question, options)
        self._record("abort_label", label, how)
        return label

    def criterion_correct(self, criterion: str, action: np.ndarray) -> bool:
        right, how = self.choose(criterion_question(criterion), YES_NO)
        self._record(f"{criterion}_correct", bool(right), how)
        return bool(right)

    def resume(self, criterion: str) -> bool:
        go_on, how = self.choose("go on from here?", YES_NO)
        self._record("resume", bool(go_on), how)
        return bool(go_on)

    def correction(self, criterion: str) -> np.ndarray | None:
        """Rule 2's additional feedback: a corrective step where the criterion was wrong."""
        action, how = self.drive(CORRECTION, None)
        self._record("correction", _listed(action), how, action=action)
        return action

    def new_situation(self, state: np.ndarray, cloned: np.ndarray) -> np.ndarray | None:
        """The action for a new unit: the person's movement, or None for the cloned one."""
        action, how = self.drive(NEW_SITUATION, cloned)
        self._record("new_situation", _listed(action), how, action=action)
        return action

    def action_for(self, state: np.ndarray) -> np.ndarray | None:
        return None  # a person is asked only in a new situation (`new_situation`)

    def evaluate(self) -> float:
        if not self._stopped and self._asked:  # a criterion ended the run after an action
            self._note_pose(len(self.poses))
        value, how = self.scale(EVALUATION)
        self._record("evaluation", float(value), how)
        return float(value)

    def _record(self, question: str, answer: Any, how: str, action: Any = None) -> None:
        entry = {"step": int(self.step), "question": question, "answer": answer, "how": how}
        if action is not None:
            entry["action"] = _listed(action)
        self.answers.append(entry)


def _listed(action: np.ndarray | None) -> list[float] | None:
    return None if action is None else [float(v) for v in np.asarray(action).reshape(-1)]
