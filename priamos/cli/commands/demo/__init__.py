"""`priamos demo`: record, show, drive, import or export demonstrations.

`record` has the scripted human-like teacher drive (`priamos.sim.demo_recording`), `teleop` a person
at the keyboard (`priamos.sim.window.teleop`), `show` summarises a file (`priamos.data.demos`), and
`import` / `export` turn a robot's ROS bags into our files and back (`priamos.data.rosbag`, the
[ros] extra), or with `--format minari` Minari datasets (`priamos.data.minari_io`, the [minari]
extra).
"""

from __future__ import annotations

import argparse

from priamos.cli.commands import SUMMARIES
from priamos.cli.commands.demo import record, show, teleop, transfer

# Each action's run, by the name `priamos demo ACTION` takes.
_RUNS = {
    "record": record.run,
    "show": show.run,
    "teleop": teleop.run,
    "import": transfer.run,
    "export": transfer.run,
}


# The base's settings (`--base.slip 0`), which the actions that drive the robot take.
TREE = record.TREE
_DRIVING = ("record", "teleop")


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add `priamos demo` and its actions."""
    demo = commands.add_parser("demo", help=SUMMARIES["demo"])
    demo_commands = demo.add_subparsers(dest="demo_command", required=True, metavar="ACTION")
    record.add_parser(demo_commands)
    show.add_parser(demo_commands)
    teleop.add_parser(demo_commands)
    transfer.add_parsers(demo_commands)


def run(args: argparse.Namespace) -> int:
    """Run `priamos demo ACTION`."""
    settings = getattr(args, "tree_argv", [])
    if settings and args.demo_command not in _DRIVING:
        raise ValueError(
            f"{settings[0]}: priamos demo {args.demo_command} drives no robot; the base's "
            f"settings are for demo {' and '.join(_DRIVING)}"
        )
    return _RUNS[args.demo_command](args)
