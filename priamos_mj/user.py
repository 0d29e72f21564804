"""A simulated user for refinement (paper, Section 6): judges from the true pose, never drives.

The paper's user watches the robot, stops it when something goes wrong, answers the questions of
rules 1 and 2 and gives one scalar evaluation at the end; all the paper assumes of that
evaluation is that it is qualitatively correct. This user does the same from the privileged state
of a suite task (`suite.privileged`), which a learner never sees.

When it aborts:
- collision imminent: the action about to be executed would bring the robot into contact within
  the next sample (a look-ahead on a copy of the physics state). Not a clearance threshold: the
  teacher itself passes walls at 0.16-0.35 m, and a user aborting there would condemn what was
  demonstrated;
- leaving the workspace: the robot is `leave_margin` farther from the goal than it started;
- at the goal while t_S stays silent: the robot's true pose is in the goal region and the next
  action would take it no nearer the goal's centre (`wait_at_goal`; otherwise at once);
- taking too long: after `patience` actions.
Its answers: an abort at the goal labels the state a goal state, an abort for an imminent
collision or for leaving the workspace an error state, an abort for impatience neither. t_S fired
correctly iff the robot is in the goal region; e_S fired correctly iff going on with C_S's next
action would collide within a sample or the robot is leaving the workspace.

The evaluation, in [-1, 1]:
- success (t_S stopped the robot in the goal region): 1 - 0.25 * miss - 0.25 * time, where miss is
  the distance to the goal's centre over the goal region's half-diagonal (0 to 1) and time the
  actions used over the patience (0 to 1): how precisely and how quickly;
- reached the goal region but t_S did not stop there (the user had to): 0.25;
- otherwise -1 + progress, progress = 1 - distance left / distance at the start, in [0, 1]: a
  run that got nearly there is less bad than one that went nowhere;
- any collision: -1.
`noise` adds N(0, noise) (clipped to [-1, 1]) for a less consistent person.

A real person is the user through `PersonUser`: the same questions, put to them in words, their
answers recorded with the step; `TerminalUser` asks at the terminal, and
`priamos_mj.window_user.WindowUser` in MuJoCo's viewer window.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from priamos_mj import suite

# The words of the protocol (learning.refine's User), as plain strings: priamos_mj never imports
# learning.
GOAL = "goal"
ERROR = "error"


@dataclasses.dataclass(frozen=True)
class UserConfig:
    """Settings of the simulated user. patience None: the task's time limit in samples."""

    patience: int | None = None
    leave_margin: float = 1.0  # m farther from the goal than at the start
    look_ahead: bool = True
    noise: float = 0.0
    # At the goal while t_S stays silent, wait while the robot still closes in on the goal's
    # centre and stop it where it would next move away (the closest it comes), as a person
    # watching for t_S does; False stops it at the first sample inside the goal region (its
    # edge), the earlier set-up, whose rule-1 goal regions then lie at the region's edge.
    wait_at_goal: bool = True
    # Answer `action_for` (an action for a new situation) with this task's teacher, driving as an
    # expert would (no hesitation, no wrong key, no reaction time). None: the user never drives.
    teacher: str | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if self.patience is not None and (
            isinstance(self.patience, bool)
            or not isinstance(self.patience, int)
            or self.patience < 1
        ):
            raise ValueError(f"patience: expected None or an integer >= 1, got {self.patience!r}")
        if not _known_teacher(self.teacher):
            raise ValueError(f"teacher: expected None or a task name, got {self.teacher!r}")
        for name in ("leave_margin", "noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: expected a finite value >= 0, got {v!r}")


def _known_teacher(name: str | None) -> bool:
    from priamos_mj.teacher import TEACHERS

    return name is None or name in TEACHERS


class SimulatedUser:
    """Implements `learning.refine.User` from a suite task's true state."""

    def __init__(self, config: UserConfig | None = None) -> None:
        self.config = config or UserConfig()
        self._rng = np.random.default_rng(self.config.seed)
        self.env: Any = None
        self.reason: str | None = None
        self._reached = False
        # The true pose before each action and at the end: for recordings and pictures only.
        self.poses: list[np.ndarray] = []
        self._stopped = False

    # -- the protocol ------------------------------------------------------------------------
    def begin(self, env: Any) -> None:
        self.env = env
        self.reason = None
        self._reached = self._in_goal()
        self._start_distance = self._distance()
        limit = env._time_limit if math.isfinite(getattr(env, "_time_limit", math.inf)) else 200
        self._patience = self.config.patience or max(1, int(limit / env.control_timestep()) - 1)
        self._steps = 0
        self.poses = [self._privileged()["pose"]]
        self._stopped = False
        self._asked = False
        self._teacher = None
        if self.config.teacher is not None:
            from priamos_mj.teacher import TEACHERS, ScriptedTeacher

            expert = dataclasses.replace(
                TEACHERS[self.config.teacher],
                hesitation_probability=0.0,
                wrong_move_probability=0.0,
                reaction_time=0,
            )
            self._teacher = ScriptedTeacher(expert, np.random.default_rng(self.config.seed))
            self._teacher.reset(env)

    def abort(self, step: int, action: np.ndarray) -> bool:
        self._steps = step
        info = self._privileged()  # one look at the state decides (the look-ahead restores it)
        self._note_pose(step, info)
        self._stopped = self._should_abort(step, action, info)
        return self._stopped

    def _note_pose(self, step: int, info: dict[str, Any] | None = None) -> None:
        self._asked = True
        pose = (info or self._privileged())["pose"]
        if step < len(self.poses):
            self.poses[step] = pose
        else:
            self.poses.append(pose)

    def _should_abort(
        self, step: int, action: np.ndarray, info: dict[str, Any] | None = None
    ) -> bool:
        info = info or self._privileged()
        in_goal = bool(info["success"])
        self._reached |= in_goal
        if in_goal and (not self.config.wait_at_goal or self._moving_away(action, info)):
            self.reason = "at_goal"
        elif self.config.look_ahead and self.would_collide(action):
            self.reason = "collision_imminent"
        elif self._distance(info) > self._start_distance + self.config.leave_margin:
            self.reason = "leaving_workspace"
        elif step >= self._patience:
            self.reason = "too_long"
        else:
            return False
        return True

    def abort_label(self) -> str | None:
        if self._in_goal():
            return GOAL
        if self.reason in ("collision_imminent", "leaving_workspace") or self._collided():
            return ERROR
        return None

    def criterion_correct(self, criterion: str, action: np.ndarray) -> bool:
        self._reached |= self._in_goal()
        if criterion == GOAL:
            return self._in_goal()
        leaving = self._distance() > self._start_distance + self.config.leave_margin
        return leaving or self._collided() or self.would_collide(action)

    def resume(self, criterion: str) -> bool:
        return True

    def evaluate(self) -> float:
        if not self._stopped and self._asked:  # a criterion ended the run after an action
            self._note_pose(len(self.poses))
        value = self._evaluation()
        if self.config.noise > 0:
            value += float(self._rng.normal(0.0, self.config.noise))
        return float(np.clip(value, -1.0, 1.0))

    def reached(self) -> bool:
        return bool(self._reached or self._in_goal())

    def succeeded(self, outcome: str) -> bool:
        return outcome == GOAL and self._in_goal() and not self._collided()

    def action_for(self, state: np.ndarray) -> np.ndarray | None:
        if self._teacher is None:
            return None  # it judges; it never drives
        return self._teacher.act(self.env, self.env.action_spec().maximum)

    # -- what it sees ------------------------------------------------------------------------
    def _privileged(self) -> dict[str, Any]:
        return suite.privileged(self.env)

    def _in_goal(self) -> bool:
        return bool(self._privileged()["success"])

    def _collided(self) -> bool:
        return bool(self._privileged()["collision"])

    def _distance(self, info: dict[str, Any] | None = None) -> float:
        info = info or self._privileged()
        return float(np.linalg.norm(info["pose"][:2] - info["goal"][:2]))

    def _evaluation(self) -> float:
        if self._collided():
            return -1.0
        outcome_goal = self._in_goal()
        if outcome_goal and self.reason != "at_goal":
            physics = self.env.physics
            half = physics.model.site_size[physics.model.name2id("goal_region", "site")][:2]
            miss = min(1.0, self._distance() / float(np.linalg.norm(half)))
            time = min(1.0, self._steps / self._patience)
            return 1.0 - 0.25 * miss - 0.25 * time
        if self.reached():
            return 0.25
        progress = 1.0 - self._distance() / max(self._start_distance, 1e-9)
        return -1.0 + float(np.clip(progress, 0.0, 1.0))

    def _moving_away(self, action: np.ndarray, info: dict[str, Any] | None = None) -> bool:
        """Whether `action` would take the robot no nearer the goal's centre: it has come as
        close as it will (or stops), so a person waiting for t_S stops it here."""
        info = info or self._privileged()
        x, y, yaw = info["pose"]
        goal = info["goal"][:2]
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = float(action[0]), float(action[1])
        after = np.array([x + c * dx - s * dy, y + s * dx + c * dy])
        return bool(np.linalg.norm(after - goal) >= np.linalg.norm(np.array([x, y]) - goal))

    def would_collide(self, action: np.ndarray) -> bool:
        """Whether executing `action` for one sample period would touch anything."""
        physics = self.env.physics
        model, data = physics.model.ptr, physics.data.ptr
        # The whole integration state (time, servo set-points, warm start included), so that
        # the real step that follows is exactly the one it would have been without the look.
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        saved = {k: getattr(physics, k) for k in ("_command", "_touched", "diverged")}
        period = self.env.control_timestep()
        try:
            bounds = self.env.action_spec().maximum
            physics.command_offset(np.clip(np.asarray(action, float), -bounds, bounds), period)
            physics.step(round(period / physics.timestep()))
            hit = physics.collided() or physics.diverged
        finally:
            mujoco.mj_setState(model, data, state, spec)
            mujoco.mj_forward(model, data)
            for k, v in saved.items():
                setattr(physics, k, v)
        return bool(hit)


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
        from priamos_mj.teleop import KeyConfig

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
        from priamos_mj.teleop import describe_action, key_offset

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
