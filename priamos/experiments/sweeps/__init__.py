"""The replication over a grid of settings and seeds (`priamos sweep`, the command in
`priamos.cli.commands.sweep`): `spec` (the TOML spec: a base configuration, axes and seeds,
each point a `ReplicateConfig`), `runner` (each (point, seed) one task of the replication's seed
function on a backend, journalled in `DIR/sweep.jsonl` as it finishes, so that a rerun resumes)
and `report` (`DIR/sweep.parquet`, `DIR/sweep.md` and the pictures)."""

from priamos.experiments.sweeps.report import rows, write_outputs
from priamos.experiments.sweeps.runner import Journal, run_task, sweep
from priamos.experiments.sweeps.spec import (
    Point,
    Spec,
    SpecError,
    load_spec,
    parse_spec,
    spec_settings,
)

__all__ = [
    "Journal",
    "Point",
    "Spec",
    "SpecError",
    "load_spec",
    "parse_spec",
    "rows",
    "run_task",
    "spec_settings",
    "sweep",
    "write_outputs",
]
