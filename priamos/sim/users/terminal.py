"""A person as the refinement user at the terminal: the run as a text trace, answers typed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from priamos.sim.users.person import YES_NO, Option, PersonUser
from priamos.sim.window.teleop import describe_action, key_offset

# Typed movements at the terminal, as the window's movement keys: letters and unit directions.
TYPED_MOVES = {
    "f": (1, 0, 0),
    "b": (-1, 0, 0),
    "l": (0, 1, 0),
    "r": (0, -1, 0),
    "tl": (0, 0, 1),
    "tr": (0, 0, -1),
    "w": (0, 0, 0),
}


class TerminalUser(PersonUser):
    """A person as the user at the terminal: the run as a text trace, the questions typed.

    The same protocol and code path as the window's person (`PersonUser`); only the answers
    come from `ask` (`input` by default, so that tests can script them). Ctrl-C during a run
    aborts it, as the stop button would. A movement is typed as a letter (f, b, l, r, tl, tr,
    w) with an optional step size 1 to 3 (f3: the largest forward step).
    """

    who = "person at the terminal"

    def __init__(self, ask=input, say=print, keys: Any = None) -> None:
        super().__init__(keys)
        self._ask, self._say = ask, say
        self._expected: float | None = None

    def begin(self, env: Any) -> None:
        super().begin(env)
        self._say(f"trial {self.trial}: press Ctrl-C to stop the robot")

    def follow(self, step: int, action: np.ndarray, expected: float) -> None:
        self._expected = float(expected)

    def abort(self, step: int, action: np.ndarray) -> bool:
        x, y, yaw = self._privileged()["pose"]
        expects = "" if self._expected is None else f"; r_S expects {self._expected:+.2f}"
        self._say(
            f"  step {step:3d}: robot at ({x:+.2f}, {y:+.2f}) m, heading {math.degrees(yaw):+.0f} "
            f"deg, {self._distance():.2f} m from the goal; next action {np.round(action, 3)}"
            f"{expects}"
        )
        return super().abort(step, action)

    def choose(self, question: str, options: tuple[Option, ...]) -> tuple[Any, str]:
        if options == YES_NO:
            prompt = f"{question} [y/n] "
        else:
            words = [o.label.replace(o.letter, f"[{o.letter}]", 1) for o in options]
            prompt = f"{question} {', '.join(words[:-1])}, or {words[-1]}? "
        letters = ", ".join(o.letter for o in options)
        while True:
            answer = self._ask(prompt).strip().lower()
            for o in options:
                if answer in (o.letter, o.label, o.label.removeprefix("a ").removeprefix("an ")):
                    return o.value, "typed"
            self._say(f"please answer {letters}")

    def scale(self, question: str) -> tuple[float, str]:
        while True:
            try:
                value = float(self._ask(f"{question} "))
            except ValueError:
                value = math.nan
            if math.isfinite(value) and -1.0 <= value <= 1.0:
                return value, "typed"
            self._say("please give a number between -1 and 1")

    def drive(self, question: str, kept: np.ndarray | None) -> tuple[np.ndarray | None, str]:
        keep = "nothing" if kept is None else describe_action(kept)
        prompt = (
            f"{question}: f(orward), b(ack), l(eft), r(ight), tl/tr (turn), w(ait), with a size "
            f"1-3 (f3), or Enter to keep {keep}: "
        )
        while True:
            answer = self._ask(prompt).strip().lower()
            if not answer:
                return None, "kept"
            move, size = answer.rstrip("123"), answer[len(answer.rstrip("123")) :]
            n = len(self.keys.translation_steps)
            speed = int(size) - 1 if size else self.keys.initial_speed
            if move in TYPED_MOVES and len(size) <= 1 and 0 <= speed < n:
                return key_offset(TYPED_MOVES[move], self.keys, speed), "typed"
            self._say(f"please type one of {', '.join(TYPED_MOVES)} (a size 1-{n} may follow)")
