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

A real person is the user through `priamos_mj.users.person.PersonUser`: the same questions, put
to them in words, their answers recorded with the step.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from priamos_mj import suite
from priamos_mj.run_end import succeeded
from priamos_mj.teacher import TEACHERS, ScriptedTeacher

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
        return succeeded(outcome, self._in_goal(), self._collided())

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
