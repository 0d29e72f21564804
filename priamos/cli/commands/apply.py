"""`priamos apply`: a skill applied in a suite task, without refinement, from fresh starts."""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import (
    TASK_HELP,
    add_deprecated_alias,
    add_out_argument,
    add_sensor_argument,
    add_starts_argument,
    at_least,
    base_tree,
    check_seed_range,
    seed_type,
)
from priamos.cli.settings_tree import add_tree_help
from priamos.data.atomic import write_json_atomic
from priamos.experiments.runs import interrupts
from priamos.experiments.runs.paths import check_output
from priamos.experiments.suite_skills import apply_in_suite, check_skill_sensor, summarize_runs
from priamos.learning.skill import Skill
from priamos.sim import suite
from priamos.sim.slip import MECANUM, task_settings

OUTCOMES = {
    "goal": "goal: t_S fired, the skill judged itself at its goal",
    "error": "error: e_S fired, the skill met a state outside what it was shown; "
    "refinement extends it",
    "episode_end": "episode end: the task ended the run (a collision or the time limit)",
    "step_limit": "step limit: --max-steps actions without t_S or e_S firing",
    "stopped": "stopped by the user",
}

# The base this command drives, by its dotted settings (--base.slip 0: the exact base).
TREE = base_tree("priamos apply")


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add `priamos apply`."""
    apply = commands.add_parser("apply", help=SUMMARIES["apply"])
    apply.add_argument("skill", help="skill file written by `priamos learn`")
    apply.add_argument("--task", required=True, choices=suite.ALL_TASKS, help=TASK_HELP)
    add_starts_argument(apply, 10, ", one run of the skill from each")
    add_deprecated_alias(apply, "--episodes", "--starts")
    apply.add_argument(
        "--seed",
        type=seed_type(),
        default=100,
        help="seed of the first run; run k uses seed + k (default 100, past the seeds of "
        "refinement trials 0-99)",
    )
    apply.add_argument(
        "--max-steps",
        type=at_least(1),
        default=200,
        help="actions before a run is stopped (one per sample period; default 200)",
    )
    add_sensor_argument(apply, of_skill=True)
    add_tree_help(apply, TREE)
    add_out_argument(apply, "JSON file to write the per-run results to")
    apply.add_argument("--overwrite", action="store_true", help="replace an existing --out")


def run(args: argparse.Namespace) -> int:
    """Run `priamos apply`."""
    check_seed_range(args.seed, args.starts)
    if args.out is not None:
        check_output(args.out, "JSON", args.overwrite, "--out")
    skill = Skill.load(args.skill)
    sensor = check_skill_sensor(skill, args.sensor, args.skill)
    print(f"skill learned for {skill.info.get('task', 'an unrecorded task')} from the {sensor}")
    # The skill drives the slipping base (--base slip=0: the exact base).
    base = TREE.parse(getattr(args, "tree_argv", []), MECANUM)
    kwargs = task_settings(base)
    results = []
    for seed in tqdm(range(args.seed, args.seed + args.starts), desc="runs", unit="run"):
        results += apply_in_suite(skill, args.task, [seed], args.max_steps, task_kwargs=kwargs)
        interrupts.check()
    print(summarize_runs(args.task, results))
    print("outcomes:")
    for outcome in sorted({r["outcome"] for r in results}):
        print(f"  {OUTCOMES.get(outcome, outcome)}")
    if args.out is not None:
        write_json_atomic(
            Path(args.out),
            {"skill": args.skill, "task": args.task, "sensor": sensor, "runs": results},
        )
        print(f"wrote {args.out}")
    return 0
