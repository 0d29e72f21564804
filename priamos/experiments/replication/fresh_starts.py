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

from priamos.experiments.suite_skills import check_sample_period, run_result, sensor_task_kwargs
from priamos.learning.apply_batch import apply_skill_batch
from priamos.learning.skill import Skill
from priamos.sim import env_pool, suite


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
        check_sample_period(skill, task, envs[0])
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
        return [
            run_result(skill, env, record, seed, start, goal, run_path, r_min, readings, paths)
            for env, record, seed, start, goal, run_path in zip(
                envs, records, seeds, starts, seen_goal, path, strict=True
            )
        ]
