"""`batch_over_physics`: a skill from the replication's fresh starts, the runs stepped as one
batch (`apply_in_suite_batch`), over the bare physics of the same batch; "before", the same
runs one at a time (`apply_in_suite`) over their own bare physics, timed in the same repeat.

The bare physics is MuJoCo's `mj_step` for as many sub-steps as the runs took, on a scratch
copy of the task's model from a start (as `replicate_over_physics` times a seed's). Skills are
learned here from demonstrations recorded with the replication's task settings (the slipping
base), the corner skill for corner_t and corner_l, the docking skill for docking, as the
replication's tables apply them.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from priamos.experiments.replication.config import (
    DEMONSTRATIONS,
    TABLES,
    ReplicateConfig,
    learn_config,
    task_kwargs,
)
from priamos.experiments.replication.fresh_starts import apply_in_suite_batch
from priamos.experiments.suite_skills import apply_in_suite, learn_from_files
from priamos.learning.skill import Skill
from priamos.sim import suite
from priamos.sim.demo_recording import record

STARTS = 20  # a replication's fresh starts per evaluation
MAX_REPEATS = 5  # each repeat runs 2 x 20 runs: seconds, not microseconds
_SEEDS = 100  # the starts' seeds: 100, 101, ... (a replication seed's trial_seed differ)


def _skill(task: str, config: ReplicateConfig, demonstrations: int | None) -> Skill:
    """A skill learned, as the replication learns it, from `task`'s demonstrations (as many
    as the replication records, or `demonstrations`)."""
    count = DEMONSTRATIONS[task] if demonstrations is None else demonstrations
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{task}.hdf5"
        kwargs = task_kwargs(task, config)
        list(record(task, count, 0, path, task_kwargs=kwargs))
        skill, *_ = learn_from_files([path], "auto", learn_config(config))
    return skill


def _sub_steps(run: Callable[[], Any]) -> tuple[float, int]:
    """The time of `run()` and the physics sub-steps it took."""
    before = suite.Physics.sub_steps_taken
    start = time.perf_counter()
    run()
    return time.perf_counter() - start, suite.Physics.sub_steps_taken - before


def _bare(task: str, kwargs: dict) -> Callable[[int], float]:
    """The time of `n` bare mj_step calls on a scratch copy of `task`'s model at a start."""
    env = suite.load(task, {**kwargs, "random": 0})
    env.reset()
    model = env.physics.model.ptr
    start = mujoco.MjData(model)
    mujoco.mj_copyData(start, model, env.physics.data.ptr)
    scratch = mujoco.MjData(model)

    def timed(n: int) -> float:
        mujoco.mj_copyData(scratch, model, start)
        t = time.perf_counter()
        mujoco.mj_step(model, scratch, n)
        return time.perf_counter() - t

    return timed


def _one_task(skill: Skill, task: str, kwargs: dict, repeats: int) -> dict[str, Any]:
    """`batch_over_physics` of one task."""
    seeds = list(range(_SEEDS, _SEEDS + STARTS))
    runs = {
        "batch": lambda: apply_in_suite_batch(skill, task, seeds, task_kwargs=kwargs),
        "alone": lambda: apply_in_suite(skill, task, seeds, task_kwargs=kwargs),
    }
    bare = _bare(task, kwargs)
    for run in runs.values():  # untimed: the pool's environments loaded, caches warm
        run()
    times: dict[str, list[float]] = {"batch": [], "alone": [], "batch_p": [], "alone_p": []}
    sub_steps = 0
    for _ in range(min(repeats, MAX_REPEATS)):
        for name, run in runs.items():
            t, sub_steps = _sub_steps(run)
            times[name].append(t)
            times[f"{name}_p"].append(bare(sub_steps))
    batch, alone = np.asarray(times["batch"]), np.asarray(times["alone"])
    physics, alone_physics = np.asarray(times["batch_p"]), np.asarray(times["alone_p"])
    return {
        "ratio": float(np.median(batch / physics)),
        "numerator_s": float(np.median(batch)),
        "denominator_s": float(np.median(physics)),
        "before_ratio": float(np.median(alone / alone_physics)),
        "before_numerator_s": float(np.median(alone)),
        "starts": STARTS,
        "sub_steps": int(sub_steps),
    }


def batch_over_physics(
    repeats: int,
    tasks: Sequence[str] = ("corner_t", "corner_l", "docking"),
    demonstrations: int | None = None,
) -> dict[str, dict[str, Any]]:
    """Per task: the 20 fresh starts stepped as one batch over their bare physics (`ratio`),
    and one at a time over theirs (`before_ratio`); medians over min(repeats, 5) repeats
    after one untimed run of each. `demonstrations`: how many each skill is learned from
    (default: the replication's)."""
    config = ReplicateConfig(rerun=False)
    learned_in = {task: TABLES[table][0] for table, (_, task, _) in TABLES.items()}
    names = sorted({learned_in[t] for t in tasks})
    skills = {name: _skill(name, config, demonstrations) for name in names}
    return {
        task: {
            **_one_task(skills[learned_in[task]], task, task_kwargs(task, config), repeats),
            "skill_learned_in": learned_in[task],
        }
        for task in tasks
    }
