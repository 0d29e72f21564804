"""`priamos scenes`: every scene rendered from its cameras, and what the sonar sees there."""

from __future__ import annotations

import argparse

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import add_out_argument, seed_type
from priamos.experiments.runs.outfolder import check_folder
from priamos.experiments.scene_pictures import render_scenes


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add `priamos scenes`."""
    scenes = commands.add_parser(
        "scenes",
        help=SUMMARIES["scenes"],
        description="Render each task's scene from its cameras at a seeded start pose (PNG "
        "pictures in --out) and print the 24 sonar readings there.",
    )
    add_out_argument(
        scenes, "folder to write the PNG pictures into", folder=True, default="outputs/scenes"
    )
    scenes.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the start poses (default 0)"
    )


def run(args: argparse.Namespace) -> int:
    """Run `priamos scenes`."""
    check_folder(args.out)
    render_scenes(args.out, seed=args.seed)
    return 0
