"""A scripted teacher that drives like a person at a keyboard, using the privileged pose.

A person demonstrating a skill does not produce smooth control: they press keys that command a
few fixed step sizes (bang-bang), react to what they saw one sample ago, hesitate now and then
(null actions), and sometimes press the wrong key and undo it in the next sample. This teacher
does all of that, with every habit a setting, so that its demonstrations carry the
suboptimalities that the paper's preprocessing (Section 4.3) exists to remove.

It follows the scene's named sites `waypoint_1`, `waypoint_2`, ... and then `goal_region`,
each a target position with the site's x axis as the target heading.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from priamos.data.angles import wrap_angle


@dataclasses.dataclass(frozen=True)
class TeacherConfig:
    """Habits of the scripted teacher. Step sizes in m (translation) and degrees (rotation)."""

    # The smallest key step is a deliberate motion, above the paper's null-action threshold
    # delta_R = 0.05 (a step of exactly delta_R would be removed as "no contribution").
    translation_steps: tuple[float, ...] = (0.06, 0.1, 0.2)
    rotation_steps_deg: tuple[float, ...] = (5.0, 10.0, 20.0)
    # The largest step the person dares in the last stretch before the goal.
    final_translation_step: float = 0.2
    final_rotation_step_deg: float = 20.0
    final_approach_distance: float = 0.8  # m from the goal
    # People nudge sideways with small steps only: they cannot judge the clearance well.
    max_sideways_step: float = 0.1  # m
    translation_deadband: float = 0.03  # m: errors below this are left alone
    rotation_deadband_deg: float = 2.0
    waypoint_radius: float = 0.3  # m: a waypoint counts as passed this close
    waypoint_heading_tolerance_deg: float = 15.0
    # Far from a target a person faces where they drive; they turn to its heading this close.
    turn_distance: float = 1.0  # m
    hesitation_probability: float = 0.08
    wrong_move_probability: float = 0.05
    reaction_time: int = 1  # samples between seeing the pose and acting on it
    # Whether the person allows for the keys pressed since what they saw (an expert does).
    anticipates: bool = False
    # Where a demonstration ends: "aimed" when the person, at the goal they aim for (the goal
    # region's centre and heading), would press no key any more (every error within its
    # deadband), as a person stops where they meant to; "region" at the first sample inside the
    # task's goal region (the environment ending the episode), the earlier set-up, which leaves
    # the demonstrated goal states at the region's edge.
    stop: str = "aimed"

    def __post_init__(self) -> None:
        for name in ("translation_steps", "rotation_steps_deg"):
            steps = getattr(self, name)
            if not steps or any(not (np.isfinite(s) and s > 0) for s in steps):
                raise ValueError(f"TeacherConfig.{name} must be positive step sizes, got {steps}")
        for name in ("hesitation_probability", "wrong_move_probability"):
            p = getattr(self, name)
            if not 0.0 <= p < 1.0:
                raise ValueError(f"TeacherConfig.{name} must be in [0, 1), got {p}")
        if self.reaction_time < 0:
            raise ValueError(f"TeacherConfig.reaction_time must be >= 0, got {self.reaction_time}")
        if self.stop not in STOPS:
            raise ValueError(f"TeacherConfig.stop must be one of {STOPS}, got {self.stop!r}")


STOPS = ("aimed", "region")


# Docking is slow and careful: people creep the last metres into a tight bay, with the same
# smallest key step as in the corner.
DOCKING_TEACHER = TeacherConfig(
    translation_steps=(0.06, 0.08),
    rotation_steps_deg=(2.0, 5.0, 10.0),
    final_translation_step=0.06,
    final_rotation_step_deg=5.0,
    final_approach_distance=1.5,
    translation_deadband=0.03,
    rotation_deadband_deg=1.5,
    hesitation_probability=0.18,
)
CORNER_TEACHER = TeacherConfig()
TEACHERS = {"corner_t": CORNER_TEACHER, "corner_l": CORNER_TEACHER, "docking": DOCKING_TEACHER}


def bang_bang(error: float, steps: np.ndarray, deadband: float) -> float:
    """The key a person presses for an error: the largest step not beyond it, signed."""
    magnitude = abs(error)
    if magnitude < deadband:
        return 0.0
    fitting = steps[steps <= magnitude]
    step = fitting.max() if fitting.size else steps.min()
    return float(np.sign(error) * step)


def _capped(steps: np.ndarray, cap: float) -> np.ndarray:
    """The steps not above `cap` (the smallest one if none is)."""
    kept = steps[steps <= cap + 1e-12]
    return kept if kept.size else steps[:1]


class ScriptedTeacher:
    """Drives a suite environment to its goal through the scene's waypoints."""

    def __init__(self, config: TeacherConfig = CORNER_TEACHER, random: Any = None) -> None:
        self.config = config
        self.random = random if random is not None else np.random.default_rng(0)
        self._targets: list[np.ndarray] = []
        self._target_index = 0
        self._seen: list[np.ndarray] = []
        self._pending: list[np.ndarray] = []
        self._undo: np.ndarray | None = None
        # At the final target with nothing left to correct (set by `act`): the person is done.
        self.satisfied = False

    def reset(self, env: Any) -> None:
        """Read the waypoints of the environment's scene; call after `env.reset()`."""
        physics = env.physics
        names = []
        k = 1
        while f"waypoint_{k}" in physics.named.data.site_xpos.axes.row.names:
            names.append(f"waypoint_{k}")
            k += 1
        names.append("goal_region")
        self._targets = [physics.site_pose(n) for n in names]
        self._target_index = 0
        self._seen = []
        self._pending = []
        self._undo = None
        self.satisfied = False

    def act(self, env: Any, action_bounds: np.ndarray | None = None) -> np.ndarray:
        """The next offset (Dx, Dy, Dalpha) for the environment's current state."""
        cfg = self.config
        pose = env.task.privileged(env.physics)["pose"]
        self._seen.append(pose)
        # React to what was seen `reaction_time` samples ago, remembering the keys pressed since.
        lag = min(cfg.reaction_time, len(self._seen) - 1)
        seen = self._seen[-1 - lag]
        pending = self._pending[len(self._pending) - lag :] if lag and cfg.anticipates else []
        action = self._choose(seen, pending)
        self.satisfied = self._at_final_target(pose)
        if action_bounds is not None:
            action = np.clip(action, -action_bounds, action_bounds)
        self._pending.append(action)
        return action

    def _choose(self, seen: np.ndarray, pending: list[np.ndarray]) -> np.ndarray:
        cfg = self.config
        if self._undo is not None:
            action, self._undo = self._undo, None
            return action
        target = self._current_target(seen)
        error = self._body_error(seen, target)
        for past in pending:  # the person knows the robot is still executing these
            error = error - past
        final = self._target_index == len(self._targets) - 1
        near = final and np.linalg.norm(error[:2]) < cfg.final_approach_distance
        t_steps = np.asarray(cfg.translation_steps, dtype=float)
        r_steps = np.deg2rad(np.asarray(cfg.rotation_steps_deg, dtype=float))
        if near:
            t_steps = _capped(t_steps, cfg.final_translation_step)
            r_steps = _capped(r_steps, np.deg2rad(cfg.final_rotation_step_deg))
        action = np.array(
            [
                bang_bang(error[0], t_steps, cfg.translation_deadband),
                bang_bang(
                    error[1], _capped(t_steps, cfg.max_sideways_step), cfg.translation_deadband
                ),
                bang_bang(error[2], r_steps, np.deg2rad(cfg.rotation_deadband_deg)),
            ]
        )
        roll = self.random.uniform()
        if roll < cfg.hesitation_probability:
            return np.zeros(3)
        if roll < cfg.hesitation_probability + cfg.wrong_move_probability and np.any(action):
            # The wrong key: the main motion reversed, undone exactly in the next sample.
            wrong = action.copy()
            scale = np.r_[t_steps.max(), t_steps.max(), r_steps.max()]
            component = int(np.argmax(np.abs(action) / scale))
            wrong[component] = -wrong[component]
            self._undo = -wrong
            return wrong
        return action

    def _at_final_target(self, pose: np.ndarray) -> bool:
        """Whether the robot, as it stands now, is where the person aims: at the final target
        within one smallest key step (translation and heading). A person steering on a
        sample-old view knows where the robot is only to within one key press; asked for more,
        they dither about the goal until the time runs out. They stop on what they see when the
        robot stands there."""
        if self._target_index != len(self._targets) - 1:
            return False
        cfg = self.config
        error = np.abs(self._body_error(pose, self._targets[-1]))
        return bool(
            np.hypot(error[0], error[1]) <= min(cfg.translation_steps)
            and error[2] <= np.deg2rad(min(cfg.rotation_steps_deg))
        )

    def _current_target(self, seen: np.ndarray) -> np.ndarray:
        cfg = self.config
        while self._target_index < len(self._targets) - 1:
            target = self._targets[self._target_index]
            close = np.linalg.norm(target[:2] - seen[:2]) < cfg.waypoint_radius
            aligned = abs(wrap_angle(target[2] - seen[2])) < np.deg2rad(
                cfg.waypoint_heading_tolerance_deg
            )
            if not (close and aligned):
                break
            self._target_index += 1
        return self._targets[self._target_index]

    def _body_error(self, pose: np.ndarray, target: np.ndarray) -> np.ndarray:
        c, s = np.cos(pose[2]), np.sin(pose[2])
        dx, dy = target[:2] - pose[:2]
        heading = target[2]
        if np.hypot(dx, dy) > self.config.turn_distance:
            heading = np.arctan2(dy, dx)
        return np.array([c * dx + s * dy, -s * dx + c * dy, float(wrap_angle(heading - pose[2]))])
