"""`priamos compare`: the paper's method against BC-MLP, DAgger and PPO on the same
demonstrations.

The work is `priamos.experiments.comparison`: the methods, one seed in one task, many seeds on a
backend and the report. This module parses the command line, claims the output folder and
shows the progress.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from tqdm import tqdm

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import (
    add_out_argument,
    add_seeds_arguments,
    add_sensor_argument,
    add_starts_argument,
    base_tree,
    chosen_seeds,
)
from priamos.cli.settings_tree import add_tree_help
from priamos.experiments.baselines import ppo as ppo_baseline
from priamos.experiments.comparison import METHODS, TASKS, CompareConfig, compare
from priamos.experiments.runs.backends import Backend
from priamos.experiments.runs.backends import add_arguments as add_backend_arguments
from priamos.experiments.runs.backends import from_args as backend_from_args
from priamos.experiments.runs.outfolder import check_folder, claim
from priamos.experiments.runs.scratch import remove_abandoned
from priamos.experiments.suite_refinement import MAX_SEED
from priamos.sim import suite
from priamos.sim.slip import MECANUM

# The base this command drives, by its dotted settings (--base.slip 0: the exact base).
TREE = base_tree("priamos compare")


def _list(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "compare",
        help=SUMMARIES["compare"],
        description="Per seed and task: record the demonstrations, learn the skill and the "
        "baselines from them, and run each method from the same random starts; writes "
        "compare.json, compare.md and compare.png.",
    )
    add_out_argument(
        p,
        "folder to write compare.json, compare.md and compare.png into",
        folder=True,
        default="outputs/compare",
    )
    # Defaults: 3 seeds x 20 starts (docs/comparison.md: 5 seeds of 4 methods took 282 s).
    add_seeds_arguments(p, 3)
    add_starts_argument(p, 20, " per seed and task, every method evaluated from the same ones")
    p.add_argument(
        "--tasks", default=",".join(TASKS), help=f"some of {','.join(TASKS)} (default: all)"
    )
    p.add_argument(
        "--methods", default=",".join(METHODS), help=f"some of {','.join(METHODS)} (default: all)"
    )
    p.add_argument(
        "--trials", type=int, default=4, help="refinement trials (default 4, the paper's)"
    )
    p.add_argument(
        "--ppo-runs",
        type=int,
        default=100,
        help="PPO's budget of training runs (default 100; 2000 takes hours on 2 cores)",
    )
    add_sensor_argument(p)
    add_tree_help(p, TREE)
    add_backend_arguments(p)
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's comparison first (needed to change the settings of a folder)",
    )


OUTPUTS = ("compare.json", "compare.md", "compare.png")  # what --overwrite clears


def _found_settings(out: Path) -> dict | None:
    """The settings of a compare.json already in `out` (folders written before run.json)."""
    try:
        config = json.loads((out / "compare.json").read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return config if isinstance(config, dict) else None


def run(args: argparse.Namespace) -> int:
    remove_abandoned("compare")  # what a killed run's workers left in the temporary folder
    seeds = chosen_seeds(args, MAX_SEED)
    backend = backend_from_args(args)
    config = CompareConfig(
        tasks=_list(args.tasks),
        methods=_list(args.methods),
        starts=args.starts,
        trials=args.trials,
        ppo_runs=args.ppo_runs,
        sensor=args.sensor,
        base=TREE.parse(getattr(args, "tree_argv", []), MECANUM),
    )
    out = check_folder(args.out)
    # The step the tasks run at, so that a folder begun at another model step is not resumed.
    settings = {
        **json.loads(json.dumps(dataclasses.asdict(config))),
        "seeds": seeds,
        "physics_step": suite.model_physics_step(),
    }
    # A folder of the exact base names none (every comparison before the slip model did).
    settings.pop("base")
    settings.update(config.task_kwargs)
    found = _found_settings(out) if out.is_dir() else None
    with claim(out, "compare", settings, args.overwrite, OUTPUTS, found):
        return _compare(out, seeds, config, backend)


def _compare(out: Path, seeds: list[int], config: CompareConfig, backend: Backend) -> int:
    if "ppo" in config.methods and ppo_baseline.available() is not None:
        print(ppo_baseline.MISSING)
    where = backend.describe(len(seeds) * len(config.tasks))
    print(
        f"comparing {', '.join(config.methods)} in {', '.join(config.tasks)} over "
        f"{len(seeds)} seeds x {config.starts} starts on {where} into {out}"
    )
    progress = tqdm(total=len(seeds) * len(config.tasks), desc="seeds x tasks", unit="job")
    try:
        data = compare(out, seeds, config, backend, progress)
    except KeyboardInterrupt:
        progress.close()
        print("interrupted: nothing written (a comparison is written whole)", file=sys.stderr)
        return 130
    progress.close()
    print((out / "compare.md").read_text())
    print(
        f"wrote {out / 'compare.json'}, {out / 'compare.md'} and {out / 'compare.png'} "
        f"in {data['wall_time_s']:.0f} s"
    )
    return 0
