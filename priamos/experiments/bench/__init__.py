"""`priamos bench` (the command in `priamos.cli.commands.bench`): what the suite, the sonar and
the learner cost against the physics, each figure a ratio of two things timed in the same run.

`timings` times each figure, `report` gathers them into the JSON `--out` writes and prints the
table, and `reference` keeps the control step as it was before the second speed step, for the
"before" column.
"""

from priamos.experiments.bench.report import (
    MIN_REPEATS,
    SCHEMA,
    TARGETS,
    check_out,
    check_repeats,
    format_report,
    main_bench,
    run_bench,
)
from priamos.experiments.bench.timings import REPLICATION_FIGURES, replication_figures

__all__ = [
    "MIN_REPEATS",
    "REPLICATION_FIGURES",
    "SCHEMA",
    "TARGETS",
    "check_out",
    "check_repeats",
    "format_report",
    "main_bench",
    "replication_figures",
    "run_bench",
]
