"""How one skill's runs end, and why, from fresh starts in a suite task: every run's end
object, counted (`experiments.anatomy.ends`), and what the counts show in words."""

from __future__ import annotations

from experiments.anatomy.ends import breakdown_markdown, count_columns, count_kinds, notes
from experiments.skills import apply_in_suite
from learning.skill import Skill


def diagnose(skill_path: str, task: str, starts: int, seed: int, wide_start: bool = False) -> dict:
    """Apply the skill from `starts` fresh starts (environment seeds seed..seed+starts-1)."""
    skill = Skill.load(skill_path)
    kwargs = {"wide_start": True} if wide_start else None
    runs = apply_in_suite(skill, task, range(seed, seed + starts), paths=True, task_kwargs=kwargs)
    ends = [r["end"] for r in runs]
    return {
        "skill": str(skill_path),
        "task": task,
        "seed": seed,
        "starts": starts,
        "wide_start": wide_start,
        "success": sum(r["success"] for r in runs),
        "ends": count_kinds(ends),
        "breakdown": count_columns(ends),
        "runs": runs,
    }


def report_text(result: dict) -> str:
    """What `priamos diagnose` prints: the rate, the breakdown and what it shows."""
    ends = [r["end"] for r in result["runs"]]
    lines = [
        f"{result['starts']} fresh starts of {result['task']} (seeds {result['seed']}.."
        f"{result['seed'] + result['starts'] - 1}): success {result['success']} "
        f"(t_S stopped the robot in the goal region)",
        "",
        breakdown_markdown([("fresh starts", ends)]),
        "",
        *notes(ends),
    ]
    return "\n".join(lines)
