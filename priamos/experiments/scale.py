"""A simulated scale-up: the replication's seeds on a local Ray cluster of K worker processes on
this machine, and the wall time a cluster of N nodes would need.

    python -m priamos.experiments.scale --seeds 30 --workers 2,4 --out outputs/scale.json

Measured on this machine, per K: the wall time of the seeds as Ray tasks (`--backend ray`, the
layer `priamos replicate` uses), each seed's own time inside its task, a worker's peak memory,
and Ray's per-task overhead (the wall time of many empty tasks on the same cluster, per task).
Estimated from those, for N nodes of C cores each (one task per core): the seeds run in
ceil(S / (N * C)) waves, each as long as its slowest seed, plus the driver's overhead of S
tasks:

    wall(N) ~ ceil(S / (N * C)) * t_seed + S * t_task

with t_seed the mean measured seed time (and, for a bound, the slowest). The estimate for this
machine (N = 1, C = its cores) set beside the measured wall time says how far to trust it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from contextlib import closing
from typing import Any

from priamos.data.atomic import write_text_atomic
from priamos.experiments.replication import ReplicateConfig, replicate_seed
from priamos.experiments.runs.backends import Backend, run_tasks


def _nothing() -> None:
    return None


def task_overhead(tasks: int = 200) -> float:
    """Seconds per empty Ray task on the running cluster (after one warm-up round)."""
    import ray

    remote = ray.remote(num_cpus=1)(_nothing)
    ray.get([remote.remote() for _ in range(tasks)])  # workers started, functions shipped
    start = time.perf_counter()
    ray.get([remote.remote() for _ in range(tasks)])
    return (time.perf_counter() - start) / tasks


def measure(seeds: int, workers: int) -> dict[str, Any]:
    """The replication's default seeds 0..seeds-1 on a local Ray of `workers` CPUs."""
    import ray

    config = ReplicateConfig(rerun=False)
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        start = time.perf_counter()
        seconds, rss = [], []
        tasks = {s: (s, config) for s in range(seeds)}
        with closing(run_tasks(replicate_seed, tasks, Backend("ray", workers))) as outcomes:
            for outcome in outcomes:
                outcome.result()
                seconds.append(outcome.seconds)
                rss.append(outcome.peak_rss_mb)
        wall = time.perf_counter() - start
        overhead = task_overhead()
    finally:
        ray.shutdown()
    return {
        "workers": workers,
        "seeds": seeds,
        "wall_s": wall,
        "seed_s_mean": sum(seconds) / len(seconds),
        "seed_s_max": max(seconds),
        "task_overhead_s": overhead,
        "peak_rss_mb_per_worker": max(rss),
    }


def estimate(seeds: int, nodes: int, cores: int, seed_s: float, task_s: float) -> float:
    """wall(N) ~ ceil(S / (N * C)) * t_seed + S * t_task (the module docstring)."""
    return math.ceil(seeds / (nodes * cores)) * seed_s + seeds * task_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m priamos.experiments.scale", description=__doc__
    )
    parser.add_argument("--seeds", type=int, default=30, help="seeds 0..N-1 (default 30)")
    parser.add_argument("--workers", default="2,4", help="local Ray sizes (default 2,4)")
    parser.add_argument("--nodes", default="1,2,4,8,16", help="cluster sizes to estimate")
    parser.add_argument("--cores", type=int, default=2, help="cores per node (default 2)")
    parser.add_argument("--out", default=None, help="JSON file for the figures")
    args = parser.parse_args(argv)
    sizes = [int(w) for w in args.workers.split(",")]
    load_start = os.getloadavg()  # other work on the machine slows every figure
    measured = [measure(args.seeds, k) for k in sizes]
    base = measured[0]
    estimates = {
        str(n): {
            "mean": estimate(
                args.seeds, n, args.cores, base["seed_s_mean"], base["task_overhead_s"]
            ),
            "bound": estimate(
                args.seeds, n, args.cores, base["seed_s_max"], base["task_overhead_s"]
            ),
        }
        for n in (int(v) for v in args.nodes.split(","))
    }
    result = {
        "machine_cores": os.cpu_count(),
        "load_at_start_and_end": [load_start, os.getloadavg()],
        "measured": measured,
        "cores_per_node": args.cores,
        "estimated_wall_s": estimates,
    }
    text = json.dumps(result, indent=1)
    print(text)
    if args.out:
        write_text_atomic(args.out, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
