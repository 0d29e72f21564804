"""`priamos replicate`: the paper's Tables 1-3 over many seeds, beside the paper's numbers.

The work is `experiments.replication`: one seed from scratch (`replicate_seed`), many seeds on
a backend with resume, the summary and the report. This module parses the command line, claims
the output folder and shows the progress.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from experiments.arguments import add_sensor_argument
from experiments.backends import Backend
from experiments.backends import add_arguments as add_backend_arguments
from experiments.backends import from_args as backend_from_args
from experiments.commands import SUMMARIES
from experiments.outfolder import check_folder, claim
from experiments.refinement import MAX_SEED, add_user_horizon_argument
from experiments.replication import (
    TABLES,
    ReplicateConfig,
    fingerprint,
    run_seeds,
    write_outputs,
)
from experiments.seed_files import OtherSettingsError, finished_seeds, found_settings
from priamos_mj.suite import DOCKING_BAYS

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


def _seed_list(args: argparse.Namespace) -> list[int]:
    if args.seed_list is not None:
        expected = f"distinct integers 0..{MAX_SEED} separated by commas, like 0,1,2"
        items = args.seed_list.split(",")
        # Digits only: an empty item (1,,2) or one padded with spaces is a typing slip, not a seed.
        if not all(item.isascii() and item.isdigit() for item in items):
            raise ValueError(f"--seed-list: expected {expected}, got {args.seed_list!r}")
        seeds = [int(item) for item in items]
        if (
            not seeds
            or len(set(seeds)) != len(seeds)
            or not 0 <= min(seeds) <= max(seeds) <= MAX_SEED
        ):
            raise ValueError(f"--seed-list: expected {expected}, got {args.seed_list!r}")
        return seeds
    if not 1 <= args.seeds <= MAX_SEED + 1:
        raise ValueError(
            f"--seeds: expected an integer from 1 to {MAX_SEED + 1} (seeds 0..N-1), "
            f"got {args.seeds}"
        )
    return list(range(args.seeds))


def _tables(text: str) -> tuple[str, ...]:
    tables = tuple(t.strip() for t in text.split(",") if t.strip())
    twice = sorted({t for t in tables if tables.count(t) > 1})
    if twice:
        raise ValueError(f"--tables: table {', '.join(twice)} given twice in {text!r}")
    if not tables or any(t not in TABLES for t in tables):
        raise ValueError(
            f"--tables: expected some of {', '.join(sorted(TABLES))} like 1,3, got {text!r}"
        )
    return tables


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "replicate",
        help=SUMMARIES["replicate"],
        description="Per seed: record demonstrations, learn, refine over the trials with the "
        "simulated user, evaluate from fresh starts; then tables beside the paper's, plots and "
        "rerun recordings. A rerun with the same --out and settings resumes: finished seeds "
        "are kept (other settings are refused; one run at a time holds a folder).",
    )
    p.add_argument(
        "--out", default="outputs/replication", help="output folder (default outputs/replication)"
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument("--seeds", type=int, default=30, help="seeds 0..N-1 (default 30)")
    group.add_argument("--seed-list", default=None, help="explicit seeds, e.g. 0,1,5")
    p.add_argument("--tables", default="1,2,3", help="which tables, e.g. 1,3 (default 1,2,3)")
    p.add_argument(
        "--trials", type=int, default=4, help="refinement trials per table (default 4, the paper's)"
    )
    p.add_argument(
        "--after-starts",
        type=int,
        default=20,
        help="fresh starts to evaluate the refined skill (default 20)",
    )
    p.add_argument(
        "--docking-bay",
        choices=tuple(DOCKING_BAYS),
        default="sensed",
        help="Table 3's dock: 'sensed', built for the sonar (the side and front sensors read "
        "0.25 m at the goal; default), or 'narrow', the first dock (0.12 m play, inside the "
        "sonar's blind zone)",
    )
    add_user_horizon_argument(p)
    add_sensor_argument(p)
    p.add_argument(
        "--sensor-resolution",
        type=float,
        default=None,
        metavar="METRES",
        help="the learner's sensor resolution (default: the sensor's own, 0.05 m for the sonar "
        "and 0.01 m for the laser); it widens e_S's known states and t_S's goal",
    )
    p.add_argument(
        "--physics-step",
        type=float,
        default=None,
        metavar="SECONDS",
        help="the physics step of every task (default: the suite's; 0.005 is the fine 5 ms "
        "model; `priamos physics-step` shows what each step changes)",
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


def run(args: argparse.Namespace) -> int:
    seeds = _seed_list(args)
    tables = _tables(args.tables)
    backend = backend_from_args(args)
    config = ReplicateConfig(
        tables=tables,
        trials=args.trials,
        after_starts=args.after_starts,
        user_actions=args.user_actions,
        docking_bay=args.docking_bay,
        user_horizon=args.user_horizon,
        sensor=args.sensor,
        physics_step=args.physics_step,
        sensor_resolution=args.sensor_resolution,
        rerun=not args.no_rerun,
    )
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
    write_outputs(out, runs, config, seeds)
    print((out / "tables.md").read_text())
    print(f"wrote {out / 'results.json'}, {out / 'tables.md'} and the pictures")
    return 0
