"""`priamos demo record`: the scripted human-like teacher drives (`priamos.sim.demo_recording`)
and every demonstration reaches the file as it ends."""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from priamos.cli.commands.demo.wording import count
from priamos.cli.flags import (
    TASK_HELP,
    add_deprecated_alias,
    add_out_argument,
    add_sensor_argument,
    at_least,
    base_tree,
    seed_type,
)
from priamos.cli.settings_tree import add_tree_help
from priamos.data.sensors import sensor_setting
from priamos.experiments.runs import interrupts
from priamos.experiments.runs.paths import check_output, episodes_kept
from priamos.sim import suite
from priamos.sim.demo_recording import record
from priamos.sim.operator import OperatorConfig
from priamos.sim.slip import MECANUM, task_settings

# The base this command drives, by its dotted settings (--base.slip 0: the exact base).
TREE = base_tree("priamos demo record")


def add_parser(demo_commands: argparse._SubParsersAction) -> None:
    """Add `record` to `priamos demo`."""
    recording = demo_commands.add_parser("record", help="record demonstrations to an HDF5 file")
    recording.add_argument("--task", required=True, choices=suite.ALL_TASKS, help=TASK_HELP)
    recording.add_argument(
        "--teacher",
        default="scripted",
        choices=["scripted"],
        help="who drives: the scripted human-like teacher",
    )
    recording.add_argument(
        "--demos", type=at_least(1), default=10, help="number of demonstrations (default 10)"
    )
    recording.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the recording (default 0)"
    )
    add_out_argument(recording, "HDF5 demonstration file to write (.hdf5 or .h5)", required=True)
    recording.add_argument("--overwrite", action="store_true", help="replace an existing file")
    recording.add_argument(
        "--operator-side",
        choices=["left", "right"],
        default="left",
        help="where the operator walks beside the robot",
    )
    recording.add_argument("--no-operator", action="store_true", help="record without an operator")
    add_sensor_argument(recording)
    add_tree_help(recording, TREE)
    add_deprecated_alias(recording, "--episodes", "--demos")


def run(args: argparse.Namespace) -> int:
    """Record `--demos` demonstrations to `--out`."""
    check_output(args.out, "demonstration", args.overwrite, "--out")
    replacing = Path(args.out).exists()
    operator = OperatorConfig(enabled=not args.no_operator, side=args.operator_side)
    recording = record(
        args.task,
        args.demos,
        args.seed,
        args.out,
        overwrite=args.overwrite,
        operator=operator,
        # The teacher drives the slipping base (the file's env_kwargs say so); --base slip=0
        # records on the exact base of every file before the slip model.
        task_kwargs={
            **task_settings(TREE.parse(getattr(args, "tree_argv", []), MECANUM)),
            **sensor_setting(args.sensor),
        },
    )
    samples = []
    progress = tqdm(total=args.demos, desc=f"recording {args.task}", unit="demo")
    if replacing:
        interrupts.keep(f"{args.out} unchanged; the new recording was discarded")
    else:
        # Counted from the file when asked: an interrupt may fall between an episode
        # reaching the disk and this loop hearing of it.
        interrupts.keep(lambda: episodes_kept(args.out, args.demos))
    try:
        for episode in recording:
            samples.append(episode.num_samples)
            progress.update(1)
            progress.set_postfix(samples=episode.num_samples)
            interrupts.check()
    finally:
        progress.close()
        recording.close()  # ends the writer now, not at garbage collection
    print(
        f"wrote {count(len(samples), 'demonstration')} ({count(sum(samples), 'sample')}: "
        f"{min(samples)}-{max(samples)} each) to {args.out}"
    )
    return 0
