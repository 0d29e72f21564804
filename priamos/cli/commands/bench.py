"""`priamos bench`: the cost of a control step, the sonar and learning, as ratios to the
physics. The work is `priamos.experiments.bench`; this module parses the command line and refuses a
bad
`--out` before the benchmark runs."""

from __future__ import annotations

import argparse

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import add_out_argument, at_least
from priamos.experiments.bench import check_out, main_bench
from priamos.experiments.runs.paths import check_output
from priamos.sim.suite import ALL_TASKS


def add_parser(commands: argparse._SubParsersAction) -> None:
    bench = commands.add_parser(
        "bench",
        help=SUMMARIES["bench"],
        description="Time the physics, the sonar, a control step, learning and the replication "
        "on this machine and report each as a ratio (to the physics, or 2 workers to 1), so "
        "that figures from different machines compare.",
    )
    bench.add_argument(
        "--repeats", type=at_least(5), default=10, help="repeats per figure (at least 5)"
    )
    add_out_argument(bench, "JSON file to write the figures to")
    bench.add_argument(
        "--no-replication",
        action="store_true",
        help="skip replicate_over_physics and parallel_speedup (about a minute)",
    )
    bench.add_argument(
        "--task",
        action="append",
        choices=ALL_TASKS,
        help="time env_step_over_physics only on this task (repeatable; default: every task)",
    )


def run(args: argparse.Namespace) -> int:
    if check_out(args.out) is not None:  # before the benchmark, not after it
        check_output(args.out, "JSON", True, "--out")
    main_bench(args.repeats, args.out, args.task, replication=not args.no_replication)
    return 0
