"""How one skill's runs end, and why, from fresh starts in a suite task: every run's end
object, counted (`priamos.experiments.anatomy.ends`), and what the counts show in words."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from priamos.data import demos
from priamos.experiments.anatomy.ends import breakdown_markdown, count_columns, count_kinds, notes
from priamos.experiments.replication.fresh_starts import apply_in_suite_batch
from priamos.experiments.reproduction import demonstration_seeds
from priamos.experiments.suite_skills import check_skill_sensor
from priamos.learning.skill import Skill

# The settings a demonstration file records that are not the task's start (the operator walks
# beside the robot only while demonstrating; the skill's own t_S ends an application).
_DEMONSTRATION_ONLY = ("operator", "end_at_goal", "random")


def demonstration_starts(path: str | Path, task: str) -> tuple[list[int], dict]:
    """The environment seeds and start settings of a demonstration file's episodes, to apply
    a skill from exactly where each demonstration began."""
    shown = demos.load(path)
    if shown.task != task:
        raise ValueError(f"--from-demos {path}: demonstrations of {shown.task!r}, not {task!r}")
    kwargs = {k: v for k, v in shown.env_kwargs.items() if k not in _DEMONSTRATION_ONLY}
    return demonstration_seeds(shown.episodes, f"--from-demos {path}"), kwargs


def diagnose(
    skill_path: str,
    task: str,
    starts: int,
    seed: int,
    wide_start: bool = False,
    bay: str | None = None,
    from_demos: str | None = None,
    sensor: str | None = None,
    base: dict | None = None,
) -> dict:
    """Apply the skill from `starts` fresh starts (environment seeds seed..seed+starts-1), or,
    with `from_demos` (a demonstration file), once from each of its episodes' own starts, on
    the base the file names. `base`: the task setting of the base for fresh starts (none: the
    exact base; `priamos.sim.slip.task_settings`)."""
    skill = Skill.load(skill_path)
    sensor = check_skill_sensor(skill, sensor, skill_path)
    kwargs: dict = {"wide_start": True} if wide_start else {}
    if bay is not None:
        kwargs["bay"] = bay
    kwargs.update(base or {})
    seeds: Sequence[int] = range(seed, seed + starts)
    if from_demos is not None:
        seeds, kwargs = demonstration_starts(from_demos, task)
    runs = apply_in_suite_batch(skill, task, seeds, paths=True, task_kwargs=kwargs or None)
    ends = [r["end"] for r in runs]
    return {
        "skill": str(skill_path),
        "task": task,
        "sensor": sensor,
        "seed": seed if from_demos is None else None,
        "seeds": [int(s) for s in seeds],
        "from_demos": from_demos,
        "starts": len(runs),
        "wide_start": wide_start,
        "task_kwargs": kwargs,
        "success": sum(r["success"] for r in runs),
        "ends": count_kinds(ends),
        "breakdown": count_columns(ends),
        "runs": runs,
    }


def report_text(result: dict) -> str:
    """What `priamos diagnose` prints: the rate, the breakdown and what it shows."""
    ends = [r["end"] for r in result["runs"]]
    if result.get("from_demos"):
        where = f"the starts of the {result['starts']} demonstrations in {result['from_demos']}"
    else:
        first = result["seed"]
        where = f"{result['starts']} fresh starts (seeds {first}..{first + result['starts'] - 1})"
    lines = [
        f"{where} of {result['task']}: success {result['success']} "
        f"(t_S stopped the robot in the goal region)",
        "",
        breakdown_markdown([("own starts" if result.get("from_demos") else "fresh starts", ends)]),
        "",
        *notes(ends),
    ]
    return "\n".join(lines)
