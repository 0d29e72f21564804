"""`priamos demo teleop`: a person drives the robot by keyboard in MuJoCo's viewer and records
(`priamos.sim.window.teleop`); it needs a display."""

from __future__ import annotations

import argparse
import sys

from priamos.cli.flags import (
    TASK_HELP,
    add_out_argument,
    add_sensor_argument,
    base_tree,
    seed_type,
)
from priamos.cli.settings_tree import add_tree_help
from priamos.experiments.runs.paths import check_output
from priamos.sim import suite
from priamos.sim.slip import MECANUM, task_settings
from priamos.sim.window.display import has_display
from priamos.sim.window.teleop import run_viewer

# The base this command drives, by its dotted settings (--base.slip 0: the exact base).
TREE = base_tree("priamos demo teleop")


def add_parser(demo_commands: argparse._SubParsersAction) -> None:
    """Add `teleop` to `priamos demo`."""
    teleop = demo_commands.add_parser(
        "teleop",
        help="drive the robot by keyboard in a window and record (needs a display)",
        description="Drive the robot by keyboard in MuJoCo's viewer; the window lists the keys. "
        "A run is recorded from its first movement key; Enter keeps it, Escape ends.",
        epilog="keys: Up/Down forward/backward, Left/Right sideways, Home/End turn, keypad 5 "
        "waits a sample, =/- step size, Enter keeps the run, Delete discards it, period "
        "switches the view, Escape ends (the window lists them too)",
    )
    teleop.add_argument("--task", required=True, choices=suite.ALL_TASKS, help=TASK_HELP)
    teleop.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the start poses (default 0)"
    )
    add_out_argument(teleop, "HDF5 demonstration file to write (default demos/TASK.hdf5)")
    teleop.add_argument("--overwrite", action="store_true", help="replace an existing file")
    add_sensor_argument(teleop)
    add_tree_help(teleop, TREE)
    teleop.add_argument(
        "--view",
        choices=["follow", "top"],
        default="follow",
        help="first view: a camera following the robot, or the scene's top camera "
        "(the period key switches)",
    )


def run(args: argparse.Namespace) -> int:
    """Open the window and record what the person keeps."""
    if not has_display():
        print(
            "priamos: demo teleop needs a display (DISPLAY or WAYLAND_DISPLAY is unset); "
            "run it on a desktop, or record without one: priamos demo record --task "
            f"{args.task} --out demos/{args.task}.hdf5",
            file=sys.stderr,
        )
        return 1
    out = args.out or f"demos/{args.task}.hdf5"
    check_output(out, "demonstration", args.overwrite, "--out")
    return run_viewer(
        args.task,
        args.seed,
        args.out or f"demos/{args.task}.hdf5",
        overwrite=args.overwrite,
        view=args.view,
        sensor=args.sensor,
        # The person drives the slipping base too, and corrects what it does (--base slip=0:
        # the exact base).
        task_kwargs=task_settings(TREE.parse(getattr(args, "tree_argv", []), MECANUM)),
    )
