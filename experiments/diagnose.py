"""`priamos diagnose`: how one skill's runs end, and why, from fresh starts in a suite task.

Applies SKILL (no refinement, exploration off) from `--starts` fresh starts of TASK, then prints
the failure anatomy (`experiments.anatomy`): how many runs t_S ended inside and outside the goal,
e_S at the first reading and later (with the sensors that left e_S's interval), collisions, the
limits; how new the states were and how much of their distance to the known ones lost echoes
make. Draws a top view with every run's path, coloured by how it ended (`--picture`), and writes
every run's end object as JSON (`--out`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.files import check_output, write_json_atomic
from priamos_mj import suite


def diagnose(skill_path: str, task: str, starts: int, seed: int, wide_start: bool = False) -> dict:
    """Apply the skill from `starts` fresh starts (environment seeds seed..seed+starts-1)."""
    from experiments.anatomy import count_columns, count_kinds
    from experiments.learn import apply_in_suite
    from learning.skill import Skill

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
    from experiments.anatomy import breakdown_markdown, notes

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


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "diagnose",
        help="how a skill's runs end, and why (the failure anatomy), with a top view",
        description="Apply SKILL from fresh starts of TASK (no refinement) and print how each "
        "run ended: t_S inside or outside the goal, e_S (which sensors left its interval, at "
        "the first reading or later), collisions, limits; how new the states were. Draws every "
        "run's path coloured by how it ended.",
    )
    p.add_argument("skill", help="skill file written by `priamos learn` or `priamos refine`")
    p.add_argument("--task", required=True, choices=suite.ALL_TASKS, help="where to apply it")
    p.add_argument("--starts", type=int, default=20, help="fresh starts (default 20)")
    p.add_argument("--seed", type=int, default=100, help="first start's seed (default 100)")
    p.add_argument(
        "--wide-start",
        action="store_true",
        help="docking: start anywhere in the room's south half (how far the skill generalises)",
    )
    p.add_argument("--out", default=None, help="JSON file for every run's end object")
    p.add_argument(
        "--picture", default=None, help="PNG top view (default: next to --out, else none)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")


def run(args: argparse.Namespace) -> int:
    from experiments.anatomy_plots import plot_run_ends

    if args.starts < 1:
        raise ValueError(f"--starts: expected an integer >= 1, got {args.starts}")
    if args.seed < 0:
        raise ValueError(f"--seed: expected an integer >= 0, got {args.seed}")
    if args.wide_start and args.task != "docking":
        raise ValueError("--wide-start: only the docking task has a wide start region")
    picture = args.picture
    if picture is None and args.out is not None:
        picture = str(Path(args.out).with_suffix(".png"))
    if args.out is not None:
        check_output(args.out, "JSON", args.overwrite, "--out")
    if picture is not None:
        check_output(picture, "PNG", args.overwrite, "--picture")
    result = diagnose(args.skill, args.task, args.starts, args.seed, args.wide_start)
    print(report_text(result))
    if args.out is not None:
        write_json_atomic(Path(args.out), result)
        print(f"wrote {args.out}")
    if picture is not None:
        plot_run_ends(args.task, result["runs"], picture)
        print(f"wrote {picture}")
    return 0
