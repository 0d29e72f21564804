"""`priamos diagnose`: how one skill's runs end, and why, from fresh starts in a suite task.

Applies SKILL (no refinement, exploration off) from `--starts` fresh starts of TASK, then prints
the failure anatomy (`priamos.experiments.diagnosis`); with `--from-demos FILE`, once from each of
the file's demonstrations' own starts instead: how many runs t_S ended inside and outside the
goal, e_S at the first reading and later (with the sensors that left e_S's interval),
collisions, the limits; how new the states were and how much of their distance to the known
ones lost echoes make. Draws a top view with every run's path, coloured by how it ended
(`--picture`), and writes every run's end object as JSON (`--out`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import (
    add_deprecated_alias,
    add_docking_bay_argument,
    add_out_argument,
    add_sensor_argument,
    add_starts_argument,
    base_tree,
    check_seed_range,
    seed_type,
)
from priamos.cli.settings_tree import add_tree_help
from priamos.data.atomic import write_json_atomic
from priamos.experiments.anatomy.plots import plot_run_ends
from priamos.experiments.diagnosis import diagnose, report_text
from priamos.experiments.runs.paths import check_output
from priamos.sim import suite
from priamos.sim.slip import MECANUM, task_settings
from priamos.sim.suite import DOCKING_BAYS

# The base this command drives, by its dotted settings (--base.slip 0: the exact base).
TREE = base_tree("priamos diagnose")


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
    add_starts_argument(p, 20, ", one run of the skill from each")
    p.add_argument("--seed", type=seed_type(), default=100, help="first start's seed (default 100)")
    p.add_argument(
        "--wide-start",
        action="store_true",
        help="docking: start anywhere in the room's south half (how far the skill generalises)",
    )
    add_docking_bay_argument(p, DOCKING_BAYS, None)
    add_deprecated_alias(p, "--bay", "--docking-bay")
    add_tree_help(p, TREE)
    p.add_argument(
        "--from-demos",
        default=None,
        metavar="FILE",
        help="apply the skill once from each demonstration's own start in FILE (the same "
        "environment seed: start pose and sensor noise repeat) instead of fresh starts: can "
        "it retrace what it was shown?",
    )
    add_sensor_argument(p, of_skill=True)
    add_out_argument(p, "JSON file to write every run's end object to")
    p.add_argument(
        "--picture",
        default=None,
        metavar="FILE",
        help="PNG file to draw the top view in (default: next to --out, else none)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")


def run(args: argparse.Namespace) -> int:
    """Run `priamos diagnose`."""
    check_seed_range(args.seed, args.starts)
    if args.wide_start and args.task != "docking":
        raise ValueError("--wide-start: only the docking task has a wide start region")
    if args.docking_bay is not None and args.task != "docking":
        raise ValueError("--docking-bay: only the docking task has a bay")
    if args.from_demos is not None and (
        args.wide_start or args.docking_bay is not None or getattr(args, "tree_argv", [])
    ):
        raise ValueError(
            "--from-demos: the file says where its demonstrations started, and on which base; "
            "give no --wide-start, --docking-bay or --base.* setting with it"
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
        args.docking_bay,
        args.from_demos,
        args.sensor,
        # Fresh starts on the slipping base (--base.slip 0: the exact one); from a file's
        # demonstrations, on the base the file names.
        None
        if args.from_demos is not None
        else task_settings(TREE.parse(getattr(args, "tree_argv", []), MECANUM)),
    )
    print(report_text(result))
    if args.out is not None:
        write_json_atomic(Path(args.out), result)
        print(f"wrote {args.out}")
    if picture is not None:
        plot_run_ends(args.task, result["runs"], picture)
        print(f"wrote {picture}")
    return 0
