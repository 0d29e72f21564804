"""The paper's Tables 1-3, seed by seed: `config` (the tables, the paper's numbers and every
setting), `seed` (one seed from scratch, `replicate_seed`), `runner` (many seeds on a backend,
resumable), `summary` (over seeds, with intervals) and `report` (results.json, tables.md and
the pictures). `priamos replicate` (`experiments.commands.replicate`) runs them."""

from experiments.replication.config import (
    COUNTS,
    DEMONSTRATIONS,
    PAPER,
    TABLES,
    ReplicateConfig,
    fingerprint,
    task_kwargs,
)
from experiments.replication.report import write_outputs
from experiments.replication.runner import run_seeds
from experiments.replication.seed import replicate_seed
from experiments.replication.summary import summarize

__all__ = [
    "COUNTS",
    "DEMONSTRATIONS",
    "PAPER",
    "TABLES",
    "ReplicateConfig",
    "fingerprint",
    "replicate_seed",
    "run_seeds",
    "summarize",
    "task_kwargs",
    "write_outputs",
]
