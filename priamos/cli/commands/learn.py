"""`priamos learn`: demonstration files in, a skill file out (the paper's Sections 4 and 5, through
`priamos.experiments.suite_skills.learn_from_files`)."""

from __future__ import annotations

import argparse

from tqdm import tqdm

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import add_out_argument, add_sensor_argument, seed_type
from priamos.cli.settings_tree import Tree, add_tree_help
from priamos.experiments.runs.paths import check_distinct_inputs, check_output
from priamos.experiments.suite_skills import learn_from_files
from priamos.learning.pipeline import LearnConfig

# Every learner setting by its dotted name, as replicate and a sweep name it (`learn.p`); the
# flags it had before are its spellings for one release.
TREE = Tree(
    LearnConfig,
    key="learn",
    owned=frozenset({"seed"}),
    prog="priamos learn",
    renamed=(
        ("--min-valid", "--learn.min_valid"),
        ("--delta-r", "--learn.delta_R"),
        ("--reaction-time", "--learn.d"),
        ("--history", "--learn.p"),
        ("--start-states", "--learn.start_states"),
    ),
)


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add `priamos learn`."""
    learn = commands.add_parser("learn", help=SUMMARIES["learn"])
    learn.add_argument("demos", nargs="+", help="HDF5 demonstration files of one skill")
    add_out_argument(learn, "skill file to write (.safetensors)", required=True)
    learn.add_argument(
        "--allowed",
        default="auto",
        help="allowed sensors A: 'auto' (detect the operator), 'all', or a list like '0,1,2'",
    )
    learn.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the network construction (default 0)"
    )
    add_sensor_argument(learn)
    learn.add_argument("--overwrite", action="store_true", help="replace an existing skill file")
    add_tree_help(learn, TREE)


LEGEND = """\
legend: C_S the control function (state -> action), r_S the critic (state -> evaluation),
        t_S the goal (termination) regions, e_S the error regions (states never shown),
        U the relevant action components, r+/r- the initial evaluations of samples whose
        reading has/lacks enough valid sensors, K_i each action component's contribution"""


def run(args: argparse.Namespace) -> int:
    """Run `priamos learn`."""
    check_output(args.out, "skill", args.overwrite, "--out")
    check_distinct_inputs(args.demos, "demonstration files")
    config = TREE.parse(getattr(args, "tree_argv", []), LearnConfig(seed=args.seed))
    stages = tqdm(total=3, desc="learning", unit="stage", bar_format="{l_bar}{bar}| {n}/{total}")

    def stage(name: str) -> None:
        stages.set_description(name)
        stages.update(1)

    try:
        skill, report, allowed_line, task = learn_from_files(
            args.demos, args.allowed, config, progress=stage, sensor=args.sensor
        )
    finally:
        stages.close()
    print(f"task: {task}, sensor: {args.sensor}")
    print(allowed_line)
    print(LEGEND)
    print(report)
    skill.save(args.out, overwrite=args.overwrite)
    print(f"wrote {args.out}")
    return 0
