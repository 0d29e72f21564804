"""A skill from many fresh starts, the runs stepped as one batch: `apply_in_suite`'s results, run
for run the same, for the replication's evaluations and every other loop of runs of one skill.

`priamos.experiments.suite_skills.apply_in_suite` runs its seeds one after the other; here the
N runs lease N environments at once and advance together (`priamos.learning.apply_batch`), so
that the skill's functions run once per control period for all of them. Each run keeps its own
environment and random streams (the start, the sonar's noise, the base's slip), so every
result dict, `end` included, is the one `apply_in_suite` gives
(`tests/experiments/test_fresh_starts.py`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence

import numpy as np

from priamos.experiments.anatomy.ends import end_object
from priamos.experiments.suite_skills import sensor_task_kwargs
from priamos.learning.apply_batch import apply_skill_batch
from priamos.learning.skill import Skill
from priamos.learning.skill_anatomy import skill_side
from priamos.sim import env_pool, suite
from priamos.sim.run_end import end_facts, succeeded


def apply_in_suite_batch(
    skill: Skill,
    task: str,
    seeds: Sequence[int],
    max_steps: int = 200,
    r_min: float = 0.5,
    paths: bool = False,
    task_kwargs: dict | None = None,
    readings: bool = False,
) -> list[dict]:
    """`apply_in_suite(skill, task, seeds, ...)`, the runs stepped together: the same list of
    result dicts (see there for the keys)."""
    base = {**sensor_task_kwargs(skill, task_kwargs), "end_at_goal": False}
    with contextlib.ExitStack() as stack:
        # A kept environment per run, each seeded anew: the same runs as fresh ones.
        envs = [
            stack.enter_context(env_pool.lease(task, {**base, "random": int(s)})) for s in seeds
        ]
        if not envs:
            return []
        period = skill.info.get("sample_period")
        if period is not None and period != envs[0].control_timestep():
            raise ValueError(
                f"the skill was demonstrated with a {period} s sample period, but {task} runs "
                f"at {envs[0].control_timestep()} s: its offsets would mean other motions"
            )
        first = [env.reset() for env in envs]
        starts = [[float(v) for v in suite.privileged(env)["pose"]] for env in envs]
        seen_goal: list[list[bool]] = [[] for _ in envs]
        path: list[list[list[float]]] = [[] for _ in envs]

        def watch(run: int, step: int, y: np.ndarray) -> bool:
            # What `apply_in_suite`'s watch reads of the privileged state, from the same pose.
            physics = envs[run].physics
            seen_goal[run].append(bool(envs[run].task.success(physics)))
            path[run].append([float(v) for v in physics.pose()[:2]])
            return False

        records = apply_skill_batch(skill, envs, max_steps=max_steps, stop=watch, timesteps=first)
        results = []
        for k, (env, record) in enumerate(zip(envs, records, strict=True)):
            privileged = suite.privileged(env)
            known = skill_side(
                skill,
                record.outcome,
                record.readings[-1],
                record.states,
                int(record.novel(r_min).sum()),
            )
            miss = np.linalg.norm(privileged["pose"][:2] - privileged["goal"][:2])
            in_goal = bool(privileged["success"])
            collision = bool(privileged["collision"])
            results.append(
                {
                    "seed": int(seeds[k]),
                    "outcome": record.outcome,
                    "steps": record.steps,
                    "success": succeeded(record.outcome, in_goal, collision),
                    "reached": in_goal or any(seen_goal[k]),
                    "collision": collision,
                    "final_distance": float(miss),
                    "start": starts[k],
                    "end": end_object(record.outcome, record.steps, known, end_facts(env)),
                }
            )
            if readings:
                results[-1]["readings"] = record.readings
            if paths:  # the poses before each action, and the final one
                results[-1]["path"] = [
                    *path[k][: record.steps],
                    [float(v) for v in privileged["pose"][:2]],
                ]
        return results
