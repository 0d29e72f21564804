"""Many seeds: every (seed, task) job of a comparison on a backend
(`priamos.experiments.runs.backends`),
then the report (`compare`)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from contextlib import closing
from pathlib import Path

from priamos.experiments.comparison.config import CompareConfig
from priamos.experiments.comparison.methods import compare_task
from priamos.experiments.comparison.report import write_outputs
from priamos.experiments.runs import interrupts
from priamos.experiments.runs.backends import Backend, run_tasks


def run_jobs(
    jobs: Sequence[tuple[int, str]],
    config: CompareConfig,
    backend: Backend | int = 1,
    progress=None,
) -> list[dict]:
    """Every (seed, task) job on `backend` (a number: local workers); results in job order."""
    if isinstance(backend, int):
        backend = Backend("local", backend)
    done: dict[tuple[int, str], dict] = {}
    with closing(run_tasks(compare_task, {j: (*j, config) for j in jobs}, backend)) as outcomes:
        for outcome in outcomes:
            done[outcome.key] = outcome.result()
            if progress is not None:
                progress.update(1)
            interrupts.check()  # a Ctrl-C Python dropped stops the comparison here
    return [done[j] for j in jobs]


def compare(
    out: Path,
    seeds: Sequence[int],
    config: CompareConfig,
    backend: Backend | int = 1,
    progress=None,
) -> dict:
    """The whole comparison: run every job, write the three files; returns compare.json's data."""
    start = time.perf_counter()
    jobs = [(int(s), t) for s in seeds for t in config.tasks]
    results = run_jobs(jobs, config, backend, progress)
    return write_outputs(out, results, config, seeds, time.perf_counter() - start)
