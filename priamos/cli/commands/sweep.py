"""`priamos sweep`: the replication over a grid of settings and seeds, locally or on Ray.

A spec (TOML, `priamos.experiments.sweeps.spec`) names a base configuration, axes (values per
setting)
and seeds. Each point of the axes' product is a `ReplicateConfig`; each (point, seed) is one
task, the very function `priamos replicate` runs per seed, so a point with the replication's
settings gives the replication's numbers. The tasks run on the backend asked for
(`priamos.experiments.runs.backends`) and land in `DIR/sweep.jsonl` as they finish
(`priamos.experiments.sweeps.runner`, so a rerun resumes); then `DIR/sweep.parquet`, `DIR/sweep.md`
and
the pictures (`priamos.experiments.sweeps.report`). This module parses the command line, claims the
output folder and shows the progress.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tqdm import tqdm

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import add_out_argument
from priamos.experiments.runs import backends, interrupts
from priamos.experiments.runs.outfolder import check_folder, claim
from priamos.experiments.sweeps import Journal, Spec, load_spec, spec_settings, sweep, write_outputs


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "sweep",
        help=SUMMARIES["sweep"],
        description="Runs replicate's seed function once per (point, seed) of a TOML spec "
        "([base] settings, [axes] values per setting, seeds). Results are appended to "
        "DIR/sweep.jsonl as tasks finish (a rerun resumes); then DIR/sweep.parquet and "
        "DIR/sweep.md. Settings are dotted names: trials, tables, after_starts, user_actions, "
        "learn.min_valid, learn.delta_R, refine.r_min, refine.eta0, ...",
    )
    p.add_argument("spec", help="sweep spec, a TOML file")
    add_out_argument(
        p,
        "folder to write the sweep's journal, tables and pictures into",
        folder=True,
        default="outputs/sweep",
    )
    backends.add_arguments(p, max_retries=True)
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's sweep first (needed to sweep another spec into a folder)",
    )


OUTPUTS = ("sweep.jsonl", "sweep.parquet", "sweep.md", "sweep_*.png", "rerun")  # --overwrite


def run(args: argparse.Namespace) -> int:
    spec = load_spec(args.spec)
    backend = backends.from_args(args)  # before any work: also says how to install Ray
    out = check_folder(args.out)
    with claim(out, "sweep", spec_settings(spec), args.overwrite, OUTPUTS):
        return _sweep(backend, spec, out)


def _sweep(backend: backends.Backend, spec: Spec, out: Path) -> int:
    total = len(spec.points) * len(spec.seeds)
    print(
        f"sweeping {len(spec.points)} point(s) x {len(spec.seeds)} seed(s) = {total} task(s) "
        f"on {backend.describe(total)} into {out}"
    )
    bar = tqdm(total=total, desc="tasks", unit="task")

    def finished(entry: object) -> None:
        bar.update(1)
        interrupts.check()  # a Ctrl-C Python dropped stops the sweep with this task kept

    start = time.perf_counter()
    try:
        entries, resumed = sweep(spec, out, backend, progress=finished)
    except KeyboardInterrupt:
        bar.close()
        kept = len(Journal(out / "sweep.jsonl").finished())
        print(
            f"interrupted: {kept} finished task(s) kept in {out / 'sweep.jsonl'}; the same "
            "command resumes",
            file=sys.stderr,
        )
        return 130
    bar.update(resumed)
    bar.close()
    seconds = time.perf_counter() - start
    if resumed:
        print(f"resumed: {resumed} task(s) were already finished in {out / 'sweep.jsonl'}")
    written = write_outputs(out, spec, entries)
    print((out / "sweep.md").read_text())
    failed = sum(e["status"] != "ok" for e in entries)
    print(f"wrote {', '.join(written)} in {seconds:.1f} s; {failed} task(s) failed")
    return 1 if failed else 0
