"""`priamos replicate`: the paper's Tables 1-3 over many seeds, beside the paper's numbers.

The work is `priamos.experiments.replication`: one seed from scratch (`replicate_seed`), many seeds
on
a backend with resume, the summary and the report. This module parses the command line, claims
the output folder and shows the progress.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import (
    add_deprecated_alias,
    add_docking_bay_argument,
    add_out_argument,
    add_physics_step_argument,
    add_seeds_arguments,
    add_sensor_argument,
    add_starts_argument,
    add_tables_argument,
    add_user_horizon_argument,
    chosen_seeds,
    chosen_tables,
)
from priamos.cli.settings_tree import Tree, add_tree_help
from priamos.experiments.replication import (
    TABLES,
    TEACHER_HABITS,
    ReplicateConfig,
    fingerprint,
    run_seeds,
    write_outputs,
)
from priamos.experiments.runs.backends import Backend
from priamos.experiments.runs.backends import add_arguments as add_backend_arguments
from priamos.experiments.runs.backends import from_args as backend_from_args
from priamos.experiments.runs.outfolder import check_folder, claim
from priamos.experiments.runs.scratch import remove_abandoned
from priamos.experiments.runs.seed_files import OtherSettingsError, finished_seeds, found_settings
from priamos.experiments.suite_refinement import MAX_SEED
from priamos.sim.suite import DOCKING_BAYS
from priamos.sim.users.simulated import WATCHING_HORIZON

# Every setting of a replication by its dotted name, but for those its own flags set (the
# seeds' own: learn.seed and refine.seed; refine.ask_user_action: --user-actions).
TREE = Tree(
    ReplicateConfig,
    owned=frozenset(
        {
            "tables",
            "trials",
            "after_starts",
            "user_actions",
            "docking_bay",
            "user_horizon",
            "sensor",
            "sensor_resolution",
            "physics_step",
            "teacher",
            "rerun",
            "learn.seed",
            "refine.seed",
            "refine.ask_user_action",
        }
    ),
    prog="priamos replicate",
)

# What replicate writes into its folder, and --overwrite clears.
OUTPUTS = (
    "runs",
    "rerun",
    "results.json",
    "tables.md",
    "table_*.png",
    "paths_*.png",
    "end_*.png",
    "generalisation_*.png",
)


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "replicate",
        help=SUMMARIES["replicate"],
        description="Per seed: record demonstrations, learn, refine over the trials with the "
        "simulated user, evaluate from fresh starts; then tables beside the paper's, plots and "
        "rerun recordings. A rerun with the same --out and settings resumes: finished seeds "
        "are kept (other settings are refused; one run at a time holds a folder).",
    )
    add_out_argument(
        p,
        "folder to write the results, tables, pictures and recordings into",
        folder=True,
        default="outputs/replication",
    )
    add_seeds_arguments(p, 30)
    add_tables_argument(p, TABLES, "1,2,3", "which tables, e.g. 1,3 (default 1,2,3)")
    p.add_argument(
        "--trials", type=int, default=4, help="refinement trials per table (default 4, the paper's)"
    )
    add_starts_argument(p, 20, " the refined skill is evaluated from")
    add_deprecated_alias(p, "--after-starts", "--starts")
    add_docking_bay_argument(p, DOCKING_BAYS, "sensed")
    add_user_horizon_argument(p, WATCHING_HORIZON)
    add_sensor_argument(p)
    p.add_argument(
        "--sensor-resolution",
        type=float,
        default=None,
        metavar="METRES",
        help="the learner's sensor resolution (default: the sensor's own, 0.05 m for the sonar "
        "and 0.01 m for the laser); it widens e_S's known states and t_S's goal",
    )
    add_physics_step_argument(p)
    p.add_argument(
        "--teacher",
        choices=list(TEACHER_HABITS),
        default="everyday",
        help="how the scripted teacher demonstrates: 'everyday' (default), now and then "
        "hesitating or pressing a wrong key and undoing it; 'careful', a person demonstrating "
        "for a learner, who does neither",
    )
    add_backend_arguments(p)
    p.add_argument("--no-rerun", action="store_true", help="write no rerun recordings")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's results and recordings first (needed to change the settings "
        "of a folder; otherwise a run resumes only its own settings)",
    )
    p.add_argument(
        "--user-actions",
        action="store_true",
        help="new units take the simulated user's action instead of the nearest unit's "
        "(the paper's other option; report it apart, e.g. with its own --out)",
    )
    add_tree_help(p, TREE)


def run(args: argparse.Namespace) -> int:
    remove_abandoned("replicate")  # what a killed run's workers left in the temporary folder
    seeds = chosen_seeds(args, MAX_SEED)
    tables = chosen_tables(args.tables, TABLES)
    backend = backend_from_args(args)
    given = ReplicateConfig(
        tables=tables,
        trials=args.trials,
        after_starts=args.starts,
        user_actions=args.user_actions,
        docking_bay=args.docking_bay,
        user_horizon=args.user_horizon,
        sensor=args.sensor,
        physics_step=args.physics_step,
        sensor_resolution=args.sensor_resolution,
        teacher=args.teacher,
        rerun=not args.no_rerun,
    )
    config = TREE.parse(
        getattr(args, "tree_argv", []), given
    )  # the tree's settings over the flags'
    out = check_folder(args.out)
    found = found_settings(out) if out.is_dir() else None
    with claim(out, "replicate", fingerprint(config), args.overwrite, OUTPUTS, found):
        return _replicate(out, seeds, config, backend)


def _replicate(out: Path, seeds: list[int], config: ReplicateConfig, backend: Backend) -> int:
    total = len(seeds) * len(config.tables) * config.trials
    print(
        f"replicating tables {', '.join(config.tables)} over {len(seeds)} seeds on "
        f"{backend.describe(len(seeds))} into {out}"
    )
    progress = tqdm(total=total, desc="seeds x tables x trials", unit="trial")
    try:
        runs, resumed = run_seeds(seeds, config, out, backend, progress)
    except KeyboardInterrupt:
        progress.close()
        kept = len(finished_seeds(seeds, fingerprint(config), out)[0])
        print(
            f"interrupted: {kept} finished seed(s) of these settings kept in {out / 'runs'}; "
            "the same command resumes",
            file=sys.stderr,
        )
        return 130
    except OtherSettingsError as e:
        progress.close()
        raise ValueError(
            f"--out: {e}; give another --out, or --overwrite to clear its results and "
            "recordings first"
        ) from None
    progress.close()
    if resumed:
        print(f"resumed: seeds {resumed} were already finished in {out / 'runs'}, not redone")
    try:
        write_outputs(out, runs, config, seeds)
    except KeyboardInterrupt:
        # Each output is written whole or not at all; the seeds are all on disk already.
        print(
            f"interrupted while writing the results: all {len(runs)} seeds are kept in "
            f"{out / 'runs'}, and some of results.json, tables.md and the pictures may be from "
            "before; the same command resumes and writes them again",
            file=sys.stderr,
        )
        return 130
    print((out / "tables.md").read_text())
    print(f"wrote {out / 'results.json'}, {out / 'tables.md'} and the pictures")
    return 0
