"""One seed of the replication, from scratch: `replicate_seed`, one pure, seeded function that
the process pool, Ray and the tests all call (docs/design.md, "Layout").

Per seed: record the demonstrations with the human-like teacher (10 in the T corner, 2 for
docking; operator present), detect the operator's sensors, learn (MIN_S = 4, delta_R = 0.05),
then refine over 4 trials, each from another start, with the simulated user: Table 1 the corner
skill in corner_t, Table 2 the same unrefined skill in the unknown corner_l, Table 3 the docking
skill in docking. Before and after the trials the skill is applied from the same fresh starts
with exploration off: what a user gets. Nothing is tuned to the paper's numbers.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import torch

from priamos.data import demos
from priamos.data.rerun_log import log_trial
from priamos.experiments.anatomy.ends import count_kinds
from priamos.experiments.replication.config import (
    DEMONSTRATIONS,
    TABLES,
    TEACHER_HABITS,
    ReplicateConfig,
    learn_config,
    task_kwargs,
)
from priamos.experiments.replication.fresh_starts import apply_in_suite_batch
from priamos.experiments.reproduction import demonstration_seeds, reproduce
from priamos.experiments.runs.scratch import scratch_folder
from priamos.experiments.suite_refinement import refine_in_suite, trial_end, trial_seed
from priamos.experiments.suite_skills import learn_from_files
from priamos.learning.pipeline import LearnConfig
from priamos.learning.refine import TrialResult
from priamos.learning.skill import Skill
from priamos.sim.demo_recording import record
from priamos.sim.scene_geometry import top_view
from priamos.sim.teacher import TEACHERS
from priamos.sim.users import SimulatedUser, UserConfig


def _learn(
    task: str,
    seed: int,
    folder: Path,
    config: LearnConfig,
    kwargs: dict,
    teacher_stop: str,
    sensor: str,
    resolution: float | None = None,
    habits: str = "everyday",
) -> tuple[Skill, dict, list, list[int]]:
    path = folder / f"{task}.hdf5"
    teacher = dataclasses.replace(TEACHERS[task], stop=teacher_stop, **TEACHER_HABITS[habits])
    shown = list(
        record(task, DEMONSTRATIONS[task], seed, path, teacher=teacher, task_kwargs=kwargs)
    )
    skill, report, _, _ = learn_from_files(
        [path], "auto", config, sensor=sensor, resolution=resolution
    )
    demo_paths = [e.poses[:, :2] for e in demos.load(path).episodes]
    initial = {
        "demonstrations": len(report.demos),
        "samples_per_demonstration": [d.samples for d in report.demos],
        "samples_kept": report.kept,
        "allowed": report.allowed,
        "sensors": report.sensors,
        "U": report.relevant_actions,
        "K": report.contributions,
        "C_S_units": report.control_units,
        "r_S_units": report.critic_units,
    }
    if report.p_conflicts is not None:  # p from the data (learn.p None): which, and why
        initial["p"] = report.p
        initial["p_conflicts"] = report.p_conflicts
    return skill, initial, demo_paths, demonstration_seeds(shown, str(path))


def _after(
    skill: Skill, task: str, seed: int, config: ReplicateConfig, demo_starts: list
) -> dict[str, Any]:
    """The refined skill from fresh starts, exploration off, no refinement.

    Each start's `end` says how it ended; `demo_distance` is the distance (m) from its start to
    the nearest demonstrated start (None where the skill was demonstrated in another scene).
    """
    starts = config.after_starts
    seeds = [trial_seed(seed, 100 + j) for j in range(starts)]
    # The starts stepped as one batch: the same runs as one at a time, at less cost.
    runs = apply_in_suite_batch(
        skill, task, seeds, r_min=config.refine.r_min, task_kwargs=task_kwargs(task, config)
    )
    success = sum(r["success"] for r in runs)
    reached = sum(r["reached"] for r in runs)
    demo = np.asarray(demo_starts, dtype=np.float64).reshape(-1, 2)
    per_start = []
    for r in runs:
        xy = np.asarray(r["start"][:2])
        near = float(np.linalg.norm(demo - xy, axis=1).min()) if demo.size else None
        per_start.append(
            {
                "success": bool(r["success"]),
                "reached": bool(r["reached"]),
                "start": r["start"],
                "demo_distance": near,
                "end": r["end"],
            }
        )
    return {
        "starts": starts,
        "success": success,
        "reached": reached,
        "rate": success / starts,
        "ends": count_kinds(r["end"] for r in runs),
        "runs": per_start,
    }


def _record_trial(
    out: Path, table: str, seed: int, k: int, task: str, result, poses, sensor: str
) -> None:
    rec = result.record.arrays()
    path = out / "rerun" / table / str(seed) / f"trial_{k + 1}.rrd"
    path.parent.mkdir(parents=True, exist_ok=True)
    log_trial(
        path,
        top_view(task, sensor),
        np.asarray(poses),
        rec["readings"],
        activation_max=rec["activation_max"],
        expected=rec["expected"],
        evaluation=result.evaluation,
        events=result.record.events,
        title=f"Table {table}, seed {seed}, trial {k + 1}",
    )


def _refine_arm(
    skill: Skill,
    table: str,
    task: str,
    seed: int,
    config: ReplicateConfig,
    user_actions: bool,
    demo_starts: list,
    out: str | Path | None,
) -> dict[str, Any]:
    """The trials of one table from `skill`, then the refined skill from the fresh starts.

    `user_actions`: new units take the simulated user's action (an expert teacher's) instead of
    the nearest unit's. Returns the trials' rows (with their `end`), `after` and the true paths.
    """
    user = SimulatedUser(
        UserConfig(
            teacher=task if user_actions else None,
            wait_at_goal=config.user_waits_at_goal,
            horizon=config.user_horizon,
        )
    )
    rcfg = dataclasses.replace(config.refine, seed=int(seed), ask_user_action=user_actions)
    poses: list[np.ndarray] = []
    ends: list[dict] = []

    def keep(k: int, res: TrialResult) -> None:
        poses.append(np.asarray(user.poses))  # the true path, for pictures only
        ends.append(trial_end(res, user))
        if out is not None and config.rerun:
            _record_trial(Path(out), table, seed, k, task, res, user.poses, config.sensor)

    kwargs = task_kwargs(task, config)
    refined, trials = refine_in_suite(skill, task, config.trials, seed, user, rcfg, keep, kwargs)
    return {
        "trials": [{**t.row(), "end": e} for t, e in zip(trials, ends, strict=True)],
        "after": _after(refined, task, seed, config, demo_starts),
        "poses": poses,
    }


def replicate_seed(seed: int, config: ReplicateConfig, out: str | Path | None = None) -> dict:
    """One seed of the replication, from scratch; deterministic for (seed, config).

    Returns a JSON-safe dict: per table the initial skill, the trials' rows and the fresh-start
    evaluation, plus the paths (demonstrated, trials 1 and last) for the pictures. With `out`
    and `config.rerun`, writes one rerun recording per trial under `out/rerun/`.
    """
    torch.set_num_threads(1)  # small tensors; one thread keeps sums in one order everywhere
    skills: dict[str, tuple[Skill, dict, list, list[int]]] = {}
    result: dict[str, Any] = {"seed": int(seed), "tables": {}}
    with scratch_folder("replicate") as tmp:
        for table in config.tables:
            learned_in, task, _ = TABLES[table]
            if learned_in not in skills:
                skills[learned_in] = _learn(
                    learned_in,
                    seed,
                    Path(tmp),
                    learn_config(config),
                    task_kwargs(learned_in, config),
                    config.teacher_stop,
                    config.sensor,
                    config.sensor_resolution,
                    config.teacher,
                )
            skill, initial, demo_paths, demo_seeds = skills[learned_in]
            demo_starts = [p[0] for p in demo_paths] if learned_in == task else []
            arm = _refine_arm(
                skill, table, task, seed, config, config.user_actions, demo_starts, out
            )
            result["tables"][table] = {
                "task": task,
                "initial": initial,
                "trials": arm["trials"],
                # The same fresh starts for the unrefined and the refined skill: what the
                # evaluations changed, start by start.
                "before": _after(skill, task, seed, config, demo_starts),
                "after": arm["after"],
                # From its own demonstrations' starts (same environment seeds): can the
                # unrefined skill retrace what it was shown? Only where it was shown here.
                "reproduction": reproduce(
                    skill,
                    task,
                    demo_seeds,
                    config.refine.r_min,
                    task_kwargs(task, config),
                    apply=apply_in_suite_batch,
                )
                if learned_in == task
                else None,
                "paths": {
                    "demonstrated": [p.tolist() for p in demo_paths] if learned_in == task else [],
                    "1": arm["poses"][0][:, :2].tolist(),
                    str(config.trials): arm["poses"][-1][:, :2].tolist(),
                },
            }
            if config.user_action_arm and not config.user_actions:
                # Section 6's other source of a new unit's action, from the same skill and
                # starts: the user's instead of the nearest unit's (no recordings).
                other = _refine_arm(skill, table, task, seed, config, True, demo_starts, None)
                result["tables"][table]["user_actions"] = {
                    "trials": other["trials"],
                    "after": other["after"],
                }
    return result
