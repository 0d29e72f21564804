"""A skill from its own demonstrations' starts: the floor a learner must clear before refinement.

The unrefined skill is applied from the start of each demonstration it was learned from, with
the environment seed that demonstration was recorded with, so that the start pose and even the
sensor noise repeat. A skill that cannot retrace what it was shown cannot be refined into one
that generalises (docs/design.md, "Reading of the paper").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from priamos.data import demos
from priamos.experiments.anatomy.ends import count_kinds
from priamos.experiments.suite_skills import apply_in_suite
from priamos.learning.skill import Skill


def demonstration_seeds(
    episodes: Sequence[demos.Episode], source: str = "demonstrations"
) -> list[int]:
    """The environment seed of each episode; a clear error where one was not recorded."""
    missing = [k for k, e in enumerate(episodes) if e.env_seed is None]
    if missing:
        raise ValueError(
            f"{source}: episodes {missing} carry no environment seed (recorded by a person or "
            "imported from a bag, or by an older version), so their starts cannot be repeated; "
            "record them with `priamos demo record`"
        )
    return [int(e.env_seed) for e in episodes]


def reproduce(
    skill: Skill,
    task: str,
    env_seeds: Sequence[int],
    r_min: float = 0.5,
    task_kwargs: dict | None = None,
    apply: Callable[..., list[dict]] = apply_in_suite,
) -> dict[str, Any]:
    """Apply `skill` (no refinement, exploration off) once from each demonstration's start.

    Returns the JSON-safe tally: `starts`, `success`, `reached`, `rate`, the `ends` by kind,
    and per run its environment seed, success and end object. `apply`: `apply_in_suite` or
    its batched twin (the same runs).
    """
    runs = apply(skill, task, env_seeds, r_min=r_min, task_kwargs=task_kwargs)
    success = sum(r["success"] for r in runs)
    return {
        "starts": len(runs),
        "success": success,
        "reached": sum(r["reached"] for r in runs),
        "collisions": sum(r["collision"] for r in runs),
        "rate": success / len(runs) if runs else 0.0,
        "ends": count_kinds(r["end"] for r in runs),
        "runs": [
            {
                "env_seed": int(r["seed"]),
                "success": bool(r["success"]),
                "reached": bool(r["reached"]),
                "start": r["start"],
                "end": r["end"],
            }
            for r in runs
        ],
    }
