"""`priamos diagnose`: how one skill's runs end, and why, from fresh starts in a suite task.

Applies SKILL (no refinement, exploration off) from `--starts` fresh starts of TASK, then prints
the failure anatomy (`experiments.diagnosis`); with `--from-demos FILE`, once from each of
the file's demonstrations' own starts instead: how many runs t_S ended inside and outside the
goal, e_S at the first reading and later (with the sensors that left e_S's interval),
collisions, the limits; how new the states were and how much of their distance to the known
ones lost echoes make. Draws a top view with every run's path, coloured by how it ended
(`--picture`), and writes every run's end object as JSON (`--out`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.anatomy.plots import plot_run_ends
from experiments.arguments import SEED_MAX, add_sensor_argument, at_least, seed_type
from experiments.commands import SUMMARIES
from experiments.diagnosis import diagnose, report_text
from experiments.files import check_output
from priamos_mj import suite
from priamos_mj.files import write_json_atomic
from priamos_mj.suite import DOCKING_BAYS


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add `priamos diagnose`."""
    p = commands.add_parser(
        "diagnose",
        help=SUMMARIES["diagnose"],
        description="Apply SKILL from fresh starts of TASK (no refinement) and print how each "
        "run ended: t_S inside or outside the goal, e_S (which sensors left its interval, at "
        "the first reading or later), collisions, limits; how new the states were. Draws every "
        "run's path coloured by how it ended.",
    )
    p.add_argument("skill", help="skill file written by `priamos learn` or `priamos refine`")
    p.add_argument("--task", required=True, choices=suite.ALL_TASKS, help="where to apply it")
    p.add_argument("--starts", type=at_least(1), default=20, help="fresh starts (default 20)")
    p.add_argument("--seed", type=seed_type(), default=100, help="first start's seed (default 100)")
    p.add_argument(
        "--wide-start",
        action="store_true",
        help="docking: start anywhere in the room's south half (how far the skill generalises)",
    )
    p.add_argument(
        "--bay",
        choices=tuple(DOCKING_BAYS),
        default=None,
        help="docking: the dock built for the sonar (sensed, the default) or the first, narrow one",
    )
    p.add_argument(
        "--from-demos",
        default=None,
        metavar="FILE",
        help="apply the skill once from each demonstration's own start in FILE (the same "
        "environment seed: start pose and sensor noise repeat) instead of fresh starts: can "
        "it retrace what it was shown?",
    )
    add_sensor_argument(p, of_skill=True)
    p.add_argument("--out", default=None, help="JSON file for every run's end object")
    p.add_argument(
        "--picture", default=None, help="PNG top view (default: next to --out, else none)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")


def run(args: argparse.Namespace) -> int:
    """Run `priamos diagnose`."""
    if args.seed + args.starts - 1 > SEED_MAX:
        raise ValueError(
            f"--seed, --starts: the starts' seeds {args.seed}..{args.seed + args.starts - 1} "
            f"must end at {SEED_MAX} or below"
        )
    if args.wide_start and args.task != "docking":
        raise ValueError("--wide-start: only the docking task has a wide start region")
    if args.bay is not None and args.task != "docking":
        raise ValueError("--bay: only the docking task has a bay")
    if args.from_demos is not None and (args.wide_start or args.bay is not None):
        raise ValueError(
            "--from-demos: the file says where its demonstrations started; "
            "give no --wide-start or --bay with it"
        )
    picture = args.picture
    if picture is None and args.out is not None:
        picture = str(Path(args.out).with_suffix(".png"))
    if args.out is not None:
        check_output(args.out, "JSON", args.overwrite, "--out")
    if picture is not None:
        check_output(picture, "PNG", args.overwrite, "--picture")
    result = diagnose(
        args.skill,
        args.task,
        args.starts,
        args.seed,
        args.wide_start,
        args.bay,
        args.from_demos,
        args.sensor,
    )
    print(report_text(result))
    if args.out is not None:
        write_json_atomic(Path(args.out), result)
        print(f"wrote {args.out}")
    if picture is not None:
        plot_run_ends(args.task, result["runs"], picture)
        print(f"wrote {picture}")
    return 0
