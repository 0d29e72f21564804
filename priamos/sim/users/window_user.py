"""A person teaching in MuJoCo's viewer window: the run plays there, the questions take keys.

The paper's user is someone "not at all familiar with computers or robots": they watch the
robot, stop it, answer a question or two and say how well it did. `WindowUser` asks all of that
in the window of `priamos.sim.window.viewer` (the following camera, the sonar beams, text
overlaid), with the protocol and the record of `priamos.sim.users.person.PersonUser`: only where
the answers come from differs from the terminal's.

Keys (GLFW codes; clear of MuJoCo's own bindings, as teleop's are):
  Delete or keypad *        stop the robot (the run ends before its next action)
  Left / Right, Enter       choose an answer / give it (the questions of rules 1 and 2)
  Left / Right, Enter       move along the evaluation's scale from -1 to +1 / confirm it
  movement keys, = / -      in a new situation, or after a wrong criterion: show the robot a
                            step (teleop's keys and step sizes); Enter keeps what the skill
                            would do (the cloned action) or gives no corrective step
  . (period)                switch the view: following the robot / the scene's top camera
A new situation waits `answer_timeout` seconds for a key, then keeps the cloned action and says
so in the window. Each prompt and each step is also printed as one line (the terminal's trace),
so that a log shows what the window showed.

One window serves every trial: trial k's physics state is copied, frame by frame, into the
window's own copy of the first trial's physics (the trials of one task share one model).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import queue
import time
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, ExitStack
from typing import Any

import mujoco
import numpy as np

from priamos.sim import sonar
from priamos.sim.lookup import raw
from priamos.sim.users.person import Option, PersonUser
from priamos.sim.window.teleop import (
    FASTER,
    KEEP,
    KEY_DELETE,
    KEY_KP_4,
    KEY_KP_6,
    KEY_KP_MULTIPLY,
    KEY_LEFT,
    KEY_RIGHT,
    MOVES,
    SLOWER,
    KeyConfig,
    columns,
    describe_action,
    key_offset,
    step_size,
)
from priamos.sim.window.viewer import OverlayText, TaskViewer, open_viewer

KEY_STOP = (KEY_DELETE, KEY_KP_MULTIPLY)
_MAX_FRAME_GAP = 0.25  # s: a run behind its pace still shows a frame this often
PREVIOUS = (KEY_LEFT, KEY_KP_4)
NEXT = (KEY_RIGHT, KEY_KP_6)

# The keys as the window lists them in each mode (the keypad's are in the docstring and
# docs/teaching.md).
RUN_KEYS = (
    ("Delete", "stop the robot"),
    (". (period)", "switch view"),
    ("Tab, Shift+Tab", "MuJoCo's panels"),
)
CHOOSE_KEYS = (("Left / Right", "choose"), ("Enter", "answer"))
SCALE_KEYS = (("Left / Right", "move along the scale"), ("Enter", "confirm"))
DRIVE_KEYS = (
    ("Up / Down", "forward / backward"),
    ("Left / Right", "sideways"),
    ("Home / End", "turn left / right"),
    ("keypad 5", "wait (a null action)"),
    ("= / -", "larger / smaller steps"),
)


class WindowClosed(KeyboardInterrupt):
    """The person closed the window: the refinement stops as on Ctrl-C (nothing is written)."""


@dataclasses.dataclass(frozen=True)
class WindowConfig:
    """How the window plays a run and waits for the person.

    pace: wall-clock seconds the window takes to show one sample period of the run; None: the
        sample period itself (real time, as the robot would move).
    answer_timeout: seconds a new situation waits for a key before it keeps the cloned action.
    scale_steps: points on the evaluation's scale from -1 to +1 (odd, so 0 is one of them).
    frame: seconds between two frames while the window waits for a key.
    """

    pace: float | None = None
    answer_timeout: float = 20.0
    scale_steps: int = 9
    frame: float = 0.05

    def __post_init__(self) -> None:
        if self.pace is not None and not (math.isfinite(self.pace) and self.pace >= 0):
            raise ValueError(f"pace: expected None or seconds >= 0, got {self.pace!r}")
        for name in ("answer_timeout", "frame"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected seconds > 0, got {v!r}")
        n = self.scale_steps
        if isinstance(n, bool) or not isinstance(n, int) or n < 3 or n % 2 == 0:
            raise ValueError(f"scale_steps: expected an odd integer >= 3, got {n!r}")


def scale_values(steps: int) -> np.ndarray:
    """The evaluation's scale: `steps` values evenly from -1 to +1."""
    return np.linspace(-1.0, 1.0, steps)


def scale_line(values: Sequence[float], index: int) -> str:
    """The scale as the window draws it, the chosen value in brackets."""
    cells = [f"[{v:+.2f}]" if k == index else f" {v:+.2f} " for k, v in enumerate(values)]
    return "bad " + " ".join(cells) + " perfect"


def choice_line(options: Sequence[Option], index: int) -> str:
    """The options as the window draws them, the chosen one in brackets."""
    return "   ".join(f"[ {o.label} ]" if k == index else o.label for k, o in enumerate(options))


class WindowUser(PersonUser):
    """Implements `priamos.learning.refine.User` for a person at MuJoCo's viewer window (see the
    module
    docstring). `open_window(env, key_callback=...)` opens the window (`open_viewer` by default;
    tests give a stand-in); `say` prints the trace; `close()` closes the window."""

    who = "person in the window"

    def __init__(
        self,
        config: WindowConfig | None = None,
        keys: KeyConfig | None = None,
        *,
        say: Callable[[str], None] | None = None,
        open_window: Callable[..., AbstractContextManager[TaskViewer]] = open_viewer,
    ) -> None:
        super().__init__(keys)
        self.window = config or WindowConfig()
        self.speed = self.keys.initial_speed
        self._say = say or functools.partial(print, flush=True)
        self._open_window = open_window
        self._keys: queue.SimpleQueue[int] = queue.SimpleQueue()
        self._stack: ExitStack | None = None
        self.viewer: TaskViewer | None = None
        self._display: Any = None  # the window's own physics
        # What the window shows: the prompt (mode, question, its lines), the run's state.
        self.mode = "run"
        self.question = ""
        self.lines: tuple[str, ...] = ()
        self.message = ""
        self._next: np.ndarray | None = None
        self._expected: float | None = None
        self._pace_from = (0.0, 0.0)  # (wall clock, simulated time) where the current step began
        self._last_frame = 0.0
        self._readings: np.ndarray | None = None
        self._readings_at: float | None = None  # the simulated time they were read at

    # -- the window -----------------------------------------------------------------------------
    def on_key(self, keycode: int) -> None:
        """The window's key callback (the viewer's thread): the stop key acts at once, every
        other key waits for the prompt that reads it."""
        if keycode in KEY_STOP:
            self.interrupt()
        else:
            self._keys.put(keycode)

    def _show(self, env: Any) -> None:
        """Open the window on the first trial; later trials of the same model reuse it."""
        model, _ = raw(env.physics)
        if self._display is not None:
            shown, _ = raw(self._display)
            if (shown.nq, shown.ngeom, shown.nbody) != (model.nq, model.ngeom, model.nbody):
                self.close()  # another scene: another window
        if self._display is None:
            self._display = env.physics.copy(share_model=False)
            self._display.substep_callback = None
            self._stack = ExitStack()
            self.viewer = self._stack.enter_context(
                self._open_window(_Shown(self._display), key_callback=self.on_key)
            )
        physics = env.physics
        physics.substep_callback = self._frame
        physics.substep_callback_every = max(1, round(0.05 / physics.timestep()))

    def close(self) -> None:
        """Close the window (the end of the refinement)."""
        if self.env is not None:
            self.env.physics.substep_callback = None
        if self._stack is not None:
            self._stack.close()
        self._stack = self.viewer = self._display = None

    def _copy_state(self) -> None:
        _, src = raw(self.env.physics)
        model, data = raw(self._display)
        if src is data:
            return
        data.time = src.time
        data.qpos[:], data.qvel[:] = src.qpos, src.qvel
        if model.nmocap:
            data.mocap_pos[:], data.mocap_quat[:] = src.mocap_pos, src.mocap_quat
        mujoco.mj_forward(model, data)

    def _refresh(self) -> None:
        """Show the trial's current state with the overlay of the current mode."""
        if self.viewer is None:
            return
        if not self.viewer.is_running():
            raise WindowClosed("the window was closed")
        self._copy_state()
        physics = self.env.physics
        if self._readings_at != physics.data.time:  # the beams where the robot is now
            self._readings, self._readings_at = sonar.read(physics), physics.data.time
        self.viewer.set_readings(self._readings)
        self.viewer.set_overlay(self.overlay())
        self.viewer.sync()

    def _frame(self) -> None:
        """The physics' sub-step callback: one frame of the moving robot, at the run's pace."""
        period = self.env.control_timestep()
        pace = period if self.window.pace is None else self.window.pace
        wall0, sim0 = self._pace_from
        now = time.monotonic()
        delay = wall0 + (self.env.physics.data.time - sim0) * pace / period - now
        if delay > 0:
            time.sleep(delay)
        elif now - self._last_frame < _MAX_FRAME_GAP:
            return  # behind the pace (a slow display): drop this frame, not the pace
        self._refresh()
        self._last_frame = time.monotonic()

    def _wait_key(self, deadline: float | None = None) -> int | None:
        """The next key pressed in the window (None at the deadline), the window kept live."""
        while True:
            try:
                return self._keys.get_nowait()
            except queue.Empty:
                pass
            if deadline is not None and time.monotonic() >= deadline:
                return None
            self._refresh()
            time.sleep(self.window.frame)

    def _prompt(self, mode: str, question: str) -> None:
        self.mode, self.question = mode, question
        while True:  # keys pressed before the question was shown do not answer it
            try:
                self._keys.get_nowait()
            except queue.Empty:
                break

    def _answered(self, text: str) -> None:
        self.mode, self.question, self.lines = "run", "", ()
        self.message = f"you answered: {text}"
        self._say(f"answer: {text}")
        if self.viewer is not None:
            self._refresh()

    def overlay(self) -> list[OverlayText]:
        """What the window shows now: the keys of the mode, the state, the question."""
        keys = {"run": RUN_KEYS, "choose": CHOOSE_KEYS, "scale": SCALE_KEYS}.get(self.mode)
        if keys is None:  # driving: the movement keys, and what Enter does here
            enter = "no corrective step" if self.question.startswith("show me a") else "keep it"
            keys = (*DRIVE_KEYS, ("Enter", enter))
        nxt = "-" if self._next is None else describe_action(self._next)
        expected = "-" if self._expected is None else f"{self._expected:+.2f}"
        status = [
            ("trial", str(self.trial)),
            ("step", str(self.step)),
            ("C_S does next", nxt),
            ("r_S expects", f"{expected} (of -1 bad to +1 perfect)"),
        ]
        if self.mode == "drive":
            status.append(("step size", step_size(self.keys, self.speed)))
        if self.message:
            status.append(("", self.message))
        texts = [
            OverlayText("top left", *columns(keys)),
            OverlayText("bottom left", *columns(status)),
        ]
        if self.question:
            texts.append(
                OverlayText("top right", "\n".join((self.question, *self.lines)), big=True)
            )
        return texts

    # -- the protocol, where the window adds to it ----------------------------------------------
    def begin(self, env: Any) -> None:
        super().begin(env)
        self._next = self._expected = None
        self.message = ""
        self._show(env)
        self._pace_from = (time.monotonic(), env.physics.data.time)
        self._say(f"trial {self.trial}: Delete in the window stops the robot")
        self._refresh()

    def follow(self, step: int, action: np.ndarray, expected: float) -> None:
        self._next, self._expected = np.asarray(action, dtype=float), float(expected)
        self._say(
            f"trial {self.trial} step {step}: C_S does next {describe_action(self._next)}; "
            f"r_S expects {self._expected:+.2f}"
        )

    def abort(self, step: int, action: np.ndarray) -> bool:
        stopped = super().abort(step, action)
        if stopped:
            self._next = None
            self.message = f"stopped at step {step}"
            self._say(f"stopped: trial {self.trial} step {step}")
        self._pace_from = (time.monotonic(), self.env.physics.data.time)
        self._refresh()
        return stopped

    def criterion_correct(self, criterion: str, action: np.ndarray) -> bool:
        self._next = np.asarray(action, dtype=float)  # what C_S would do if it went on
        return super().criterion_correct(criterion, action)

    def evaluate(self) -> float:
        value = super().evaluate()
        self.env.physics.substep_callback = None
        return value

    # -- where the answers come from: keys ------------------------------------------------------
    def choose(self, question: str, options: tuple[Option, ...]) -> tuple[Any, str]:
        self._prompt("choose", question)
        index = 0
        self._say(f"question: {question} [{' | '.join(o.label for o in options)}]")
        index = self._select(index, len(options), lambda k: choice_line(options, k))
        self._answered(options[index].label)
        return options[index].value, "key"

    def scale(self, question: str) -> tuple[float, str]:
        self._prompt("scale", question)
        values = scale_values(self.window.scale_steps)
        index = len(values) // 2
        self._say(f"evaluation: {question} [{' | '.join(f'{v:+.2f}' for v in values)}]")
        index = self._select(index, len(values), lambda k: scale_line(values, k))
        self._answered(f"evaluation {values[index]:+.2f}")
        return float(values[index]), "key"

    def _select(self, index: int, count: int, line: Any) -> int:
        """Left/Right move along `count` answers, shown by `line(index)`; Enter gives one."""
        while True:
            self.lines = (line(index),)
            key = self._wait_key()
            if key in PREVIOUS:
                index = max(index - 1, 0)
            elif key in NEXT:
                index = min(index + 1, count - 1)
            elif key in KEEP:
                return index

    def drive(self, question: str, kept: np.ndarray | None) -> tuple[np.ndarray | None, str]:
        self._prompt("drive", question)
        timeout = self.window.answer_timeout if kept is not None else None
        deadline = None if timeout is None else time.monotonic() + timeout
        what = "no corrective step" if kept is None else f"the skill's {describe_action(kept)}"
        self._say(f"drive: {question} (Enter: {what})")
        while True:
            left = "" if deadline is None else f"; {deadline - time.monotonic():.0f} s left"
            self.lines = (f"a movement key, or Enter: {what}{left}",)
            key = self._wait_key(None if deadline is None else min(deadline, time.monotonic() + 1))
            if key is None:
                if deadline is not None and time.monotonic() >= deadline:
                    self._answered(f"no key in {timeout:.0f} s: kept {what}")
                    return None, "timeout"
            elif key in MOVES:
                action = key_offset(MOVES[key], self.keys, self.speed)
                self._answered(f"shown: {describe_action(action)}")
                return action, "key"
            elif key in FASTER:
                self.speed = min(self.speed + 1, len(self.keys.translation_steps) - 1)
            elif key in SLOWER:
                self.speed = max(self.speed - 1, 0)
            elif key in KEEP:
                self._answered(f"kept {what}")
                return None, "key"


class _Shown:
    """The window's physics as `open_viewer` takes it: an object with a `physics`."""

    def __init__(self, physics: Any) -> None:
        self.physics = physics
