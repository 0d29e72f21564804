"""Many seeds of the replication on a backend (local processes or Ray), each finished seed kept
on disk as it arrives, so that a rerun with the same settings resumes."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from contextlib import closing
from pathlib import Path

from priamos.data.atomic import write_json_atomic
from priamos.experiments.replication.config import ReplicateConfig, fingerprint
from priamos.experiments.replication.seed import replicate_seed
from priamos.experiments.runs import interrupts
from priamos.experiments.runs.backends import Backend, run_tasks
from priamos.experiments.runs.seed_files import finished_seeds, seed_record


def run_seeds(
    seeds: Sequence[int],
    config: ReplicateConfig,
    out: Path,
    backend: Backend | int = 1,
    progress=None,
) -> tuple[list[dict], list[int]]:
    """Run the seeds not yet in `out/runs/` on `backend` (a number: local workers); returns
    (all runs in seed order, seeds resumed)."""
    if isinstance(backend, int):
        backend = Backend("local", backend)
    runs_dir = out / "runs"
    done, redone = finished_seeds(seeds, fingerprint(config), out)
    for line in redone:
        print(line, file=sys.stderr)
    resumed = sorted(done)
    todo = [s for s in seeds if s not in done]
    if progress is not None:
        progress.update(len(resumed) * len(config.tables) * config.trials)
    tasks = {s: (s, config, out) for s in todo}
    with closing(run_tasks(replicate_seed, tasks, backend)) as outcomes:
        for outcome in outcomes:
            run = outcome.result()  # a seed that raises stops the run: it is a bug, not noise
            done[outcome.key] = run
            write_json_atomic(
                runs_dir / f"seed_{outcome.key}.json",
                seed_record(outcome.key, fingerprint(config), run),
            )
            if progress is not None:
                progress.update(len(config.tables) * config.trials)
            interrupts.check()  # a Ctrl-C Python dropped: stop with this seed on disk
    return [done[s] for s in seeds], resumed
