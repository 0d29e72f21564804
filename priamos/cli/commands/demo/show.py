"""`priamos demo show`: a demonstration file summarised (`priamos.data.demos.summarize`)."""

from __future__ import annotations

import argparse

from priamos.data import demos


def add_parser(demo_commands: argparse._SubParsersAction) -> None:
    """Add `show` to `priamos demo`."""
    show = demo_commands.add_parser("show", help="summarise a demonstration file")
    show.add_argument("path", help="HDF5 demonstration file")


def run(args: argparse.Namespace) -> int:
    """Print the summary of the file."""
    print(demos.summarize(demos.load(args.path)))
    return 0
