"""Refinement in the suite: the trials of `priamos.learning.refine.refine` in a suite task, each
from
another start drawn by `trial_seed` (the same starts in `priamos refine`, `replicate` and
`compare`), and what a trial leaves behind: its row, its `end` object, the person's answers and
its rerun recording.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from priamos.data.rerun_log import log_trial
from priamos.experiments.anatomy.ends import end_object
from priamos.experiments.suite_skills import sensor_task_kwargs
from priamos.learning.refine import RefineConfig, TrialResult, User, refine
from priamos.learning.skill import Skill
from priamos.sim import env_pool, suite
from priamos.sim.run_end import end_facts
from priamos.sim.scene_geometry import top_view

ROWS = ("C_S", "r_S", "t_S", "e_S", "success", "reached", "evaluation", "outcome", "steps")


# trial_seed(seed, k) = 10_000 * seed + k must stay an environment seed (< 2**32)
MAX_SEED = (2**32 - 10_000) // 10_000


def trial_seed(seed: int, trial: int) -> int:
    """The environment seed of trial `trial` (0-based) of a refinement seeded with `seed`.

    `priamos replicate` and `priamos compare` draw their starts from the same function, so that
    trial k of a seed starts in the same place in all three commands."""
    return 10_000 * int(seed) + int(trial)


def refine_in_suite(
    skill: Skill,
    task: str,
    trials: int,
    seed: int,
    user: User,
    config: RefineConfig | None = None,
    after_trial: Callable[[int, TrialResult], None] | None = None,
    task_kwargs: dict | None = None,
) -> tuple[Skill, list[TrialResult]]:
    """Refine `skill` over `trials` trials of `task`, each from another start; t_S ends a run.

    `after_trial(k, result)` is called as each trial ends (`priamos.learning.refine.refine`);
    `task_kwargs`: more task settings (e.g. `{"wide_start": True}` for docking)."""
    if task not in suite.ALL_TASKS:
        raise ValueError(f"unknown task {task!r}: expected one of {list(suite.ALL_TASKS)}")
    period = skill.info.get("sample_period")

    # Trials run one after another: each trial's environment is given back to the pool when
    # the next is asked for, and the last when refinement ends (the same runs as fresh ones).
    with contextlib.ExitStack() as leases:

        def make_env(k: int):
            leases.close()
            kwargs = {**sensor_task_kwargs(skill, task_kwargs), "random": trial_seed(seed, k)}
            kwargs["end_at_goal"] = False
            env = leases.enter_context(env_pool.lease(task, kwargs))
            if period is not None and period != env.control_timestep():
                raise ValueError(
                    f"the skill was demonstrated with a {period} s sample period, but {task} "
                    f"runs at {env.control_timestep()} s"
                )
            return env

        config = config or RefineConfig(seed=seed)
        return refine(skill, make_env, user, trials, config, after_trial)


def table(results: Sequence[TrialResult]) -> str:
    """The trials in the paper's form: one row per count, one column per trial."""
    head = "function   " + "".join(f"trial {k + 1:<4}" for k in range(len(results)))
    lines = [head]
    for name in ROWS:
        cells = []
        for r in results:
            v = r.row()[name]
            cells.append(
                f"{int(v):<10}"
                if isinstance(v, bool)
                else f"{v:<10.2f}"
                if isinstance(v, float)
                else f"{v!s:<10}"
            )
        lines.append(f"{name:<11}" + "".join(cells))
    return "\n".join(lines)


def report(
    task: str,
    seed: int,
    config: RefineConfig,
    results: Sequence[TrialResult],
    ends: Sequence[dict] | None = None,
    answers: Sequence[dict] | None = None,
) -> dict:
    """The JSON report: per trial its row and, given `ends`, how it ended (its `end` object);
    `answers[k]`, where given, is what the person said in trial k."""
    trials = [r.row() for r in results]
    if ends is not None:
        trials = [{**row, "end": end} for row, end in zip(trials, ends, strict=True)]
    for row, said in zip(trials, answers or [], strict=False):
        row["user"] = said
    return {"task": task, "seed": int(seed), "config": dataclasses.asdict(config), "trials": trials}


def trial_end(result: TrialResult, user: User) -> dict:
    """A trial's `end` object (`priamos.experiments.anatomy.ends`): the skill's half from the
    result, the
    simulation's from the environment the user watched, and the user's reason for an abort."""
    env = user.env  # type: ignore[attr-defined]  # the suite users keep the trial's env
    reason = getattr(user, "reason", None)
    return end_object(result.outcome, result.steps, result.anatomy, end_facts(env), reason)


def describe_end(end: dict) -> str:
    """How a trial ended, in a few words (its `end` object)."""
    kind = end["kind"]
    if kind == "goal":
        where = "inside" if end["inside"] else f"outside, {end['distance']:.2f} m from its centre"
        return f"t_S fired ({where} the goal region)"
    if kind == "error":
        sensors = ", ".join(
            f"sensor {s['sensor']} read {s['reading']:.2f} m outside [{s['lo']:.2f}, {s['hi']:.2f}]"
            for s in end.get("sensors", [])[:3]
        )
        return f"e_S fired at step {end['step']} ({sensors or 'an error region'})"
    if kind == "aborted":
        return f"the user aborted ({end.get('reason')}, {end['clearance']:.2f} m from a wall)"
    return kind.replace("_", " ")


def person_record(user) -> dict:
    """Who answered in the trial that just ended, every answer, and the actions they gave."""
    answers = [dict(a) for a in user.answers]
    actions = [{"step": a["step"], "action": a["action"]} for a in answers if "action" in a]
    return {"who": user.who, "answers": answers, "actions": actions}


def rerun_path(path: Path, trial: int) -> Path:
    """Trial `trial` (1-based) of `--rerun FILE.rrd`: FILE_trial_<k>.rrd beside it."""
    return path.with_name(f"{path.stem}_trial_{trial}{path.suffix}")


def record_trial(
    path: Path, task: str, trial: int, result: TrialResult, user, sensor: str = "sonar"
) -> Path:
    """The trial in rerun, the person's answers among its events; `sensor`: whose readings
    the skill acted on."""
    rec = result.record
    last = len(rec.readings) - 1
    said = [
        {
            "step": min(int(a["step"]), last),
            "kind": "answer",
            "question": a["question"],
            "answer": a["answer"],
            "how": a["how"],
        }
        for a in getattr(user, "answers", [])
    ]
    return log_trial(
        path,
        top_view(task, sensor),
        np.asarray(user.poses),
        np.asarray(rec.readings),
        # From the lists: a trial stopped before its first action has none of them.
        activation_max=np.asarray(rec.activation_max, dtype=float),
        expected=np.asarray(rec.expected, dtype=float),
        evaluation=result.evaluation,
        events=[*rec.events, *said],
        title=f"refine in {task}, trial {trial}",
    )
