"""The known-policy check of the learner: can it copy a teacher that a skill could copy exactly?

Imitation-learning work checks its learner first against a teacher whose action is a known
function of what the learner sees. Here that teacher is a skill itself: per task and seed,

1. a skill S0 is learned the replication's way, from the scripted teacher's demonstrations;
2. S0 demonstrates the task (its C_S acts on the delayed sonar reading, as any skill does; its
   t_S ends a demonstration, and a run that fails is discarded as a person discards one), as
   many demonstrations as the replication records, from the same starts the scripted teacher's
   came from (the same attempt seeds);
3. S1 is learned from S0's demonstrations with the learner settings under test;
4. reported: S1's per-step action error at the states S0 visited, against S0's action there
   (translation in cm, rotation in degrees), beside the scripted teacher's smallest key step;
   S1 retracing S0's demonstrations from their own starts and seeds; and S0 itself from the same
   starts (the ceiling: what the environment repeats).

A learner that passes copies its teacher; what it then fails to copy of a person's
demonstrations is the teacher's (pauses, undone keys, a policy of what the skill does not see),
not the learner's own losses (preprocessing, delay, clustering, fit).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from priamos.data import demos
from priamos.experiments.replication.config import DEMONSTRATIONS
from priamos.experiments.replication.fresh_starts import apply_in_suite_batch
from priamos.experiments.reproduction import demonstration_seeds, reproduce
from priamos.experiments.runs.scratch import scratch_folder
from priamos.experiments.statistics import mean_interval
from priamos.experiments.suite_skills import learn_from_files
from priamos.learning.learn_config import LearnConfig
from priamos.learning.skill import Skill, sensor_of
from priamos.sim import suite
from priamos.sim.demo_recording import TeacherPolicy, record
from priamos.sim.operator import OperatorConfig
from priamos.sim.slip import BaseConfig, base_config, task_settings
from priamos.sim.teacher import TEACHERS

TASKS = ("corner_t", "docking")  # the tasks a skill is demonstrated in (Tables 1-2 and 3)
# The known teacher's attempts: a skill fails some starts, so it gets more tries than a person.
_ATTEMPTS_PER_DEMONSTRATION = 20
# The targets (issue's benchmark figures, reported hit or missed).
RETRACE_TARGET = 0.98


# Where the known teacher ends a demonstration (`SkillTeacher`).
STOPS = ("aimed", "skill")


@dataclasses.dataclass(frozen=True)
class Disturbance:
    """Gaussian noise added to what the known teacher sends the robot, per sample, while its
    own action is what the demonstration keeps: the teacher is shown off its path and answers
    there (noise injection into the demonstrator, as DART does), so its demonstrations hold the
    way back to the path. `translation` in m per axis, `rotation` in degrees."""

    translation: float = 0.0
    rotation: float = 0.0

    def __post_init__(self) -> None:
        # A push per sample larger than a period's whole reach (the base's speed limits:
        # 0.4 m and 30 degrees in the 1 s period) is no push but another motion.
        for name, most, unit in (("translation", 0.4, "m"), ("rotation", 30.0, "degrees")):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= most):
                raise ValueError(
                    f"disturbance {name}: expected {unit} in [0, {most:g}] per sample (the "
                    f"base's reach in one period), got {value}"
                )

    @property
    def active(self) -> bool:
        return self.translation > 0.0 or self.rotation > 0.0

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One sample's push (x, y in m; yaw in rad)."""
        scale = np.array([self.translation, self.translation, np.radians(self.rotation)])
        return rng.normal(0.0, 1.0, 3) * scale


@dataclasses.dataclass(frozen=True)
class KnownPolicyConfig:
    """Every setting of the known-policy check, the same for every task and seed."""

    # Where S0's demonstrations end (`STOPS`): "aimed", where the scripted teacher watching
    # would say the robot stands where it meant it to; "skill", at S0's own t_S.
    teacher_stop: str = "aimed"
    # The noise S0 demonstrates under (`Disturbance`); none by default.
    disturbance: Disturbance = dataclasses.field(default_factory=Disturbance)
    # The learner of S1 (and of S0, from the scripted teacher).
    learn: LearnConfig = dataclasses.field(default_factory=LearnConfig)
    # The base every driver of the check meets (`priamos.sim.slip.BaseConfig`): the mecanum
    # slip at the sources' middle; `base.slip = 0` the exact base of the earlier checks.
    base: BaseConfig = dataclasses.field(default_factory=BaseConfig)

    def __post_init__(self) -> None:
        if self.teacher_stop not in STOPS:
            raise ValueError(
                f"teacher_stop: expected one of {list(STOPS)}, got {self.teacher_stop!r}"
            )
        object.__setattr__(self, "base", base_config(self.base, "base"))

    def record(self) -> dict[str, Any]:
        """The settings a results folder of the check holds and a resumed run must match."""
        record = {
            "learner": dataclasses.asdict(self.learn),
            "teacher_stop": self.teacher_stop,
            "disturbance": dataclasses.asdict(self.disturbance),
            **task_settings(self.base),
            "physics_step": suite.model_physics_step(),
        }
        return json.loads(json.dumps(record))  # as the files hold it (tuples as lists)


class SkillTeacher:
    """A learned skill as a demonstrating teacher: C_S acts on the delayed reading.

    `stop` says where a demonstration ends. "aimed": where the scripted teacher, watching,
    would say the robot is where it meant it to be (`TeacherConfig.stop` "aimed"), as a person
    ends a demonstration and as every demonstration of the replication ends, so that the
    final states t_S is learned from are of the same kind. "skill": at the skill's own t_S,
    its first reading inside its goal region, which puts the final states at that region's
    edge. Either way its e_S firing ends the demonstration as failed (not kept).

    `disturbance` (with `seed`, the attempt's teacher seed): what the robot is sent differs from
    the skill's action by that noise (`executed`); the skill's own action is the one recorded.
    """

    def __init__(
        self,
        skill: Skill,
        stop: str = "aimed",
        task: str | None = None,
        disturbance: Disturbance | None = None,
        seed: int = 0,
    ) -> None:
        if stop not in STOPS:
            raise ValueError(f"stop: expected one of {STOPS}, got {stop!r}")
        if stop == "aimed" and task is None:
            raise ValueError("stop 'aimed': expected the task, whose teacher judges the goal")
        self.skill = skill
        self.key = sensor_of(skill)
        self.stop = stop
        self._judge = TeacherPolicy(TEACHERS[task], 0) if stop == "aimed" else None
        self.history: list[np.ndarray] = []
        self.done = self._goal = False
        self._lo = self._hi = None
        self.disturbance = disturbance or Disturbance()
        self._rng = np.random.default_rng(seed)
        self.executed: np.ndarray | None = None  # what the robot is sent, where disturbed

    def reset(self, env: Any) -> None:
        self.history, self.done, self._goal = [], False, False
        self.executed = None
        spec = env.action_spec()
        self._lo, self._hi = spec.minimum, spec.maximum
        if self._judge is not None:
            self._judge.reset(env)

    @property
    def succeeded(self) -> bool:
        """Whether the demonstration ended at the goal (not by the skill's e_S)."""
        return self._goal

    def __call__(self, env: Any) -> np.ndarray:
        y = np.asarray(env.task.get_observation(env.physics)[self.key], dtype=np.float64)
        self.history.append(y)
        if self._judge is None:
            self._goal = self.skill.at_goal(y)
        else:
            self._judge(env)  # the watching teacher's judgement only; its key is not pressed
            self._goal = self._judge.done
        self.done = self._goal or self.skill.in_error(y)
        action = np.clip(self.skill.act(self.skill.state(self.history)), self._lo, self._hi)
        if self.disturbance.active:
            pushed = action + self.disturbance.draw(self._rng)
            self.executed = np.clip(pushed, self._lo, self._hi)
        return action


def action_errors(skill: Skill, episodes: Sequence[demos.Episode]) -> dict[str, list[float]]:
    """Per step of `episodes`: how far `skill`'s action at the state it would see there lies from
    the action taken (translation in cm, rotation in degrees)."""
    sensor = sensor_of(skill)
    moved, turned = [], []
    for e in episodes:
        readings = e.readings(sensor)
        for t in range(len(readings) - 1):  # the last sample is the goal state, with no action
            u = skill.act(skill.state(list(readings[: t + 1])))
            moved.append(float(np.linalg.norm(u[:2] - e.actions[t, :2]) * 100.0))
            turned.append(float(np.degrees(abs(u[2] - e.actions[t, 2]))))
    return {"translation_cm": moved, "rotation_deg": turned}


# A retrace has left its demonstration where its pose lies this far (m) from the demonstration's
# at the same sample: a few times the sonar's noise, well below any wall clearance.
DEPARTURE = 0.05


def on_path(
    teacher: Skill,
    learner: Skill,
    episodes: Sequence[demos.Episode],
    task: str,
    seeds: Sequence[int],
    task_kwargs: dict,
) -> dict[str, Any]:
    """The learner retracing each episode from its start and seed: at every state it visits,
    how far its action lies from the teacher's there (the error that compounds, beside the one
    at the teacher's own states), and the first sample its pose is DEPARTURE off the
    demonstration's (None: never). A disturbed demonstration's poses are the pushed path, which
    an undisturbed retrace is not expected to follow."""
    runs = apply_in_suite_batch(
        learner, task, seeds, paths=True, task_kwargs=task_kwargs, readings=True
    )
    moved, turned, departures = [], [], []
    for run, e in zip(runs, episodes, strict=True):
        history = list(run["readings"])
        for t in range(len(history) - 1):
            seen = history[: t + 1]
            u0 = teacher.act(teacher.state(seen))
            u1 = learner.act(learner.state(seen))
            moved.append(float(np.linalg.norm(u1[:2] - u0[:2]) * 100.0))
            turned.append(float(np.degrees(abs(u1[2] - u0[2]))))
        shown = e.poses[:, :2]
        path = np.asarray(run["path"])
        n = min(len(path), len(shown))
        off = np.flatnonzero(np.linalg.norm(path[:n] - shown[:n], axis=1) > DEPARTURE)
        departures.append(int(off[0]) if off.size else None)
    return {"translation_cm": moved, "rotation_deg": turned, "departures": departures}


def _quantiles(values: Sequence[float]) -> dict[str, float]:
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return {"median": float("nan"), "p90": float("nan"), "max": float("nan")}
    return {
        "median": float(np.median(v)),
        "p90": float(np.quantile(v, 0.9)),
        "max": float(v.max()),
    }


def check_seed(
    task: str,
    seed: int,
    learner: LearnConfig,
    teacher_learner: LearnConfig | None = None,
    task_kwargs: dict | None = None,
    operator: bool = False,
    stop: str = "aimed",
    disturbance: Disturbance | None = None,
) -> dict[str, Any]:
    """The known-policy check for one task and seed (JSON-safe; see the module's text).

    `learner`: the settings of S1, the learner under test; `teacher_learner`: S0's (default:
    the replication's, so that every learner under test copies one and the same teacher).
    `operator`: whether the person walks beside the robot while S0 demonstrates (as in every
    demonstration of the replication). Without them (the default) a retrace meets exactly the
    readings of its demonstration, so S0's own retrace is 1 and every loss is the learner's.
    `stop`: where S0's demonstrations end; `disturbance`: the noise S0 is demonstrated under
    (`SkillTeacher`). S0's retrace, the ceiling, runs undisturbed, as S1's does."""
    torch.set_num_threads(1)
    count = DEMONSTRATIONS[task]
    with scratch_folder("known-policy") as tmp:
        first = Path(tmp) / "teacher.hdf5"
        list(record(task, count, seed, first, task_kwargs=task_kwargs))
        s0, _, _, _ = learn_from_files([first], "auto", teacher_learner or LearnConfig())
        known = Path(tmp) / "known.hdf5"
        try:
            shown = list(
                record(
                    task,
                    count,
                    seed,
                    known,
                    max_attempts=_ATTEMPTS_PER_DEMONSTRATION * count,
                    task_kwargs=task_kwargs,
                    operator=None if operator else OperatorConfig(enabled=False),
                    policy=lambda teacher_seed: SkillTeacher(
                        s0, stop, task, disturbance, teacher_seed
                    ),
                )
            )
        except RuntimeError as e:  # S0 cannot demonstrate often enough: say so, do not fake it
            return {"task": task, "seed": int(seed), "demonstrated": False, "why": str(e)}
        s1, report, _, _ = learn_from_files([known], "auto", learner)
        episodes = demos.load(known).episodes
        errors = action_errors(s1, episodes)
    seeds = demonstration_seeds(shown, "the known teacher's demonstrations")
    kwargs = task_kwargs or {}
    own = on_path(s0, s1, episodes, task, seeds, kwargs)
    return {
        "task": task,
        "seed": int(seed),
        "demonstrated": True,
        "samples": [len(e.actions) for e in episodes],
        "p": report.p,
        "p_conflicts": report.p_conflicts,
        "C_S_units": report.control_units,
        "translation_cm": _quantiles(errors["translation_cm"]),
        "rotation_deg": _quantiles(errors["rotation_deg"]),
        "errors": errors,
        "on_path": {
            "translation_cm": _quantiles(own["translation_cm"]),
            "rotation_deg": _quantiles(own["rotation_deg"]),
            "departures": own["departures"],
        },
        "on_path_errors": {k: own[k] for k in ("translation_cm", "rotation_deg")},
        "retrace": _tally(
            reproduce(s1, task, seeds, task_kwargs=kwargs, apply=apply_in_suite_batch)
        ),
        "teacher_retrace": _tally(
            reproduce(s0, task, seeds, task_kwargs=kwargs, apply=apply_in_suite_batch)
        ),
    }


def _tally(result: dict) -> dict[str, Any]:
    keep = ("starts", "success", "collisions", "rate", "ends")
    return {k: result[k] for k in keep}


def summarize(results: Sequence[dict]) -> dict[str, Any]:
    """Per task over the seeds: retrace rates (pooled, and the interval over seeds), the pooled
    per-step errors' median and 90th percentile, and the teacher's smallest key step."""
    out: dict[str, Any] = {}
    for task in sorted({r["task"] for r in results}):
        rows = [r for r in results if r["task"] == task and r["demonstrated"]]
        teacher = TEACHERS[task]
        entry: dict[str, Any] = {
            "seeds": len([r for r in results if r["task"] == task]),
            "demonstrated": len(rows),
            "smallest_key": {
                "translation_cm": 100.0 * min(teacher.translation_steps),
                "rotation_deg": float(min(teacher.rotation_steps_deg)),
            },
        }
        if rows:
            for key in ("retrace", "teacher_retrace"):
                starts = sum(r[key]["starts"] for r in rows)
                entry[key] = {
                    "success": sum(r[key]["success"] for r in rows),
                    "starts": starts,
                    "collisions": sum(r[key]["collisions"] for r in rows),
                    "rate": sum(r[key]["success"] for r in rows) / starts,
                    "over_seeds": mean_interval([r[key]["rate"] for r in rows]),
                }
            for key in ("translation_cm", "rotation_deg"):
                entry[key] = _quantiles([v for r in rows for v in r["errors"][key]])
                entry["on_path_" + key] = _quantiles(
                    [v for r in rows for v in r["on_path_errors"][key]]
                )
            left = [d for r in rows for d in r["on_path"]["departures"]]
            entry["departed"] = {
                "runs": len(left),
                "left": sum(d is not None for d in left),
                "median_sample": float(np.median([d for d in left if d is not None]))
                if any(d is not None for d in left)
                else None,
            }
            entry["p"] = sorted({r["p"] for r in rows})
            entry["verdict"] = _verdict(entry)
        out[task] = entry
    return out


def _verdict(entry: dict) -> dict[str, bool]:
    key = entry["smallest_key"]
    return {
        "retrace_at_least_0.98": entry["retrace"]["rate"] >= RETRACE_TARGET,
        "median_error_below_smallest_key": entry["translation_cm"]["median"] < key["translation_cm"]
        and entry["rotation_deg"]["median"] < key["rotation_deg"],
    }


def markdown(summary: dict, settings: str) -> str:
    """The check's table: a row per task."""
    lines = [
        f"# The known-policy check ({settings})",
        "",
        "| task | seeds | S1 retraces S0's demonstrations | S0 itself (ceiling) | action error "
        "at S0's states, median / p90 | at S1's own states | left the path (5 cm), median "
        "sample | teacher's smallest key | p | targets |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for task, e in summary.items():
        if "retrace" not in e:
            lines.append(f"| {task} | {e['seeds']} | S0 never demonstrated | | | | | | | |")
            continue
        r, c = e["retrace"], e["teacher_retrace"]
        t, a, k = e["translation_cm"], e["rotation_deg"], e["smallest_key"]
        ot, oa, gone = e["on_path_translation_cm"], e["on_path_rotation_deg"], e["departed"]
        when = "-" if gone["median_sample"] is None else f"{gone['median_sample']:.0f}"
        verdict = ", ".join(
            f"{name}: {'hit' if ok else 'missed'}" for name, ok in e["verdict"].items()
        )
        lines.append(
            f"| {task} | {e['demonstrated']} of {e['seeds']} | {r['success']}/{r['starts']} = "
            f"{r['rate']:.2f} ({r['collisions']} coll.) | {c['success']}/{c['starts']} = "
            f"{c['rate']:.2f} | {t['median']:.1f} / {t['p90']:.1f} cm, {a['median']:.1f} / "
            f"{a['p90']:.1f} deg | {ot['median']:.1f} / {ot['p90']:.1f} cm, {oa['median']:.1f} "
            f"/ {oa['p90']:.1f} deg | {gone['left']} of {gone['runs']}, {when} | "
            f"{k['translation_cm']:.0f} cm, {k['rotation_deg']:.0f} deg | {e['p']} | {verdict} |"
        )
    return "\n".join(lines) + "\n"
