"""The `priamos` command line: one program, one thin module per subcommand.

Each subcommand lives in `priamos.cli.commands.<name>` with `add_parser(commands)` and
`run(args)`; `priamos.cli.commands.SUMMARIES` lists them in order with their line of help. This
module builds the parser, loads the one command named on the command line (its module, and what
that imports, only then: `priamos --help` lists every command without loading torch or MuJoCo),
dispatches to it, and turns errors and interrupts into one line and an exit status.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType

from priamos.cli.commands import SUMMARIES
from priamos.experiments.runs import interrupts
from priamos.experiments.runs.versions import version_of

_EPILOG = """examples:
  priamos scenes --out outputs/scenes
  priamos demo record --task corner_t --demos 10 --seed 0 --out demos/corner_t.hdf5
  priamos demo show demos/corner_t.hdf5
  priamos demo import run1.bag run2.bag --out demos/robot.hdf5   # a robot's ROS bags
  priamos learn demos/corner_t.hdf5 --out skills/corner.safetensors
  priamos apply skills/corner.safetensors --task corner_t --starts 20
  priamos refine skills/corner.safetensors --task corner_l --trials 4 --out skills/l.safetensors
  priamos replicate --out outputs/replication     # the paper's Tables 1-3, many seeds
  priamos review outputs/replication --tables 2 --seed 0
  priamos bench
"""


def command_module(name: str) -> ModuleType:
    """The module of subcommand `name` (one of SUMMARIES), loaded on first use."""
    if name not in SUMMARIES:
        raise ValueError(f"unknown command {name!r}: expected one of {list(SUMMARIES)}")
    return importlib.import_module(f"priamos.cli.commands.{name.replace('-', '_')}")


def named_command(argv: Sequence[str]) -> str | None:
    """The subcommand `argv` names (its first word that is not an option), if it is one; None
    where the program's own -h, --help or --version comes first (they need no command)."""
    for word in argv:
        if word in ("-h", "--help", "--version"):
            return None
        if not word.startswith("-"):
            return word if word in SUMMARIES else None
    return None


def _parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The whole parser: the command `argv` names with its own arguments (all of them where
    `argv` is None), the others by name and line of help only."""
    parser = argparse.ArgumentParser(
        prog="priamos",
        description="PRIAMOS skill acquisition from human demonstration, in MuJoCo.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"%(prog)s {version_of('priamos', 'unknown (not installed)')}",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = None if argv is None else named_command(argv)
    for name, summary in SUMMARIES.items():
        if argv is None or name == chosen:
            command_module(name).add_parser(commands)
        else:
            commands.add_parser(name, help=summary, add_help=False)
    return parser


def run(argv: Sequence[str] | None = None) -> int:
    """Parse `argv` (default: the process's arguments) and run the command; the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    argv, tree_argv = split_settings(argv)
    args = _parser(argv).parse_args(argv)
    args.tree_argv = tree_argv
    return command_module(args.command).run(args)


def split_settings(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """`argv` without the words of the named command's settings tree, and those words (none
    for a command without one: `priamos.cli.settings_tree`)."""
    name = named_command(argv)
    tree = getattr(command_module(name), "TREE", None) if name else None
    if tree is None:
        return list(argv), []
    at = list(argv).index(name) + 1
    own, settings = tree.split(argv[at:])
    return [*argv[:at], *own], settings


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point: errors in the user's input become one line on stderr and exit status 1;
    Ctrl-C and SIGTERM one line saying what was kept, and exit status 130."""
    try:
        with interrupts.handled():
            status = run(argv)
            # A signal whose KeyboardInterrupt Python dropped after the command's last check:
            # the work is done, but the person asked to stop, and is told what is on disk.
            if interrupts.taken() and status != interrupts.EXIT_STATUS:
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        print(interrupts.message(), file=sys.stderr)
        status = interrupts.EXIT_STATUS
    except BrokenPipeError:
        # The reader went away (`priamos demo show FILE | head -3`): what it wanted it has. As
        # Python's documentation advises, point stdout at devnull so that the flush at exit
        # does not fail again, and exit as `head`'s writers do.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        status = 141  # 128 + SIGPIPE
    except (ValueError, FileNotFoundError, FileExistsError, RuntimeError, OSError) as error:
        print(f"priamos: error: {error}", file=sys.stderr)
        status = 1
    sys.exit(status)


if __name__ == "__main__":
    main()
