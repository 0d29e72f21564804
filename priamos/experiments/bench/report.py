"""The benchmark's result: every figure of `priamos.experiments.bench.timings` in one JSON-ready
dict
(`run_bench`, what `priamos bench --out` writes, with the versions, the compiled kernels' status
and the machine), its table (`format_report`) and the run the command makes (`main_bench`)."""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from priamos.data.atomic import write_text_atomic
from priamos.experiments.bench.batch import batch_over_physics
from priamos.experiments.bench.timings import (
    PROFILE_STEPS,
    REPLICATION_FIGURES,
    WARMUP,
    env_step_over_physics,
    laser_over_physics,
    learn_and_rbf,
    profile_control_step,
    replication_figures,
    sonar_over_physics,
)
from priamos.experiments.runs.versions import versions
from priamos.sim import suite
from priamos.sim.sonar import kernel as sonar_kernel
from priamos.sim.stepping import kernel as substep_kernel

SCHEMA = "priamos-bench/3"  # 3: batch_over_physics, per task
MIN_REPEATS = 5
TARGETS = {  # at most
    "env_step_over_physics": 1.25,
    "sonar_over_physics": 0.15,
    "laser_over_physics": 0.3,
    "replicate_over_physics": 1.5,
}
# The figures given per task: {task: figure}.
PER_TASK = ("env_step_over_physics", "batch_over_physics")
# Figures where more is better: two workers must give at least this many times the seeds/s.
TARGETS_AT_LEAST = {"parallel_speedup": 1.8}


def check_repeats(repeats: int) -> int:
    """`repeats` as an int, or ValueError: medians of fewer than MIN_REPEATS say little."""
    if isinstance(repeats, bool) or not isinstance(repeats, int | np.integer):
        raise ValueError(f"--repeats must be a whole number, got {repeats!r}")
    if repeats < MIN_REPEATS:
        raise ValueError(
            f"--repeats must be at least {MIN_REPEATS} (medians of fewer say little), got {repeats}"
        )
    return int(repeats)


def _paths() -> dict[str, str]:
    """Which implementation ran: the compiled kernels, or their numpy and rollout fallbacks."""
    return {"sonar scan": sonar_kernel.status(), "sub-steps": substep_kernel.status()}


def run_bench(
    repeats: int = 10,
    tasks: Sequence[str] | None = None,
    demonstrations: int = 10,
    replication: bool = True,
) -> dict[str, Any]:
    """Every figure, as the JSON-ready dict that `priamos bench --out` writes."""
    repeats = check_repeats(repeats)
    tasks = list(suite.ALL_TASKS if tasks is None else tasks)
    for task in tasks:
        if task not in suite.ALL_TASKS:
            raise ValueError(f"unknown task {task!r}: expected one of {list(suite.ALL_TASKS)}")
    if demonstrations < 1:
        raise ValueError(f"demonstrations must be >= 1, got {demonstrations}")
    env_steps = {task: env_step_over_physics(task, repeats) for task in tasks}
    figures: dict[str, Any] = {
        "env_step_over_physics": env_steps,
        "batch_over_physics": batch_over_physics(repeats, tasks, demonstrations),
        "sonar_over_physics": sonar_over_physics(repeats),
        "laser_over_physics": laser_over_physics(repeats),
        **learn_and_rbf(repeats, demonstrations),
        **(replication_figures() if replication else {}),
    }
    ratios = {
        **{name: {task: f["ratio"] for task, f in figures[name].items()} for name in PER_TASK},
        **{name: figure["ratio"] for name, figure in figures.items() if name not in PER_TASK},
    }
    before_ratios = {
        **{
            name: {task: f["before_ratio"] for task, f in figures[name].items()}
            for name in PER_TASK
        },
        **{
            name: figure["before_ratio"]
            for name, figure in figures.items()
            if name not in PER_TASK and "before_ratio" in figure
        },
    }
    return {
        "schema": SCHEMA,
        "repeats": repeats,
        "warmup": WARMUP,
        "ratios": ratios,
        "before_ratios": before_ratios,
        "targets": dict(TARGETS),
        "targets_at_least": dict(TARGETS_AT_LEAST),
        "seconds_this_machine": figures,
        "profile_corner_t_control_step": profile_control_step(),
        "versions": versions(),
        "paths": _paths(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
    }


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:9.3f} ms" if seconds < 1.0 else f"{seconds:9.3f} s "


def format_report(result: dict[str, Any]) -> str:
    """The benchmark as a table of ratios, then this machine's times, versions and profile."""
    seconds = result["seconds_this_machine"]
    header = f"{'figure':<28} {'task':<9} {'before':>8} {'ratio':>8} {'target':>8}   "
    header += f"{'numerator':>12} / {'denominator':<12} (this machine)"
    lines = [
        f"priamos bench: medians of {result['repeats']} repeats after a warm-up; each ratio is "
        "of two things timed in the same run; 'before' is the old step and sonar scan, timed "
        "in the same run (the steps in alternating blocks, each after an untimed step of its "
        "own, each over its own physics)",
        header,
        "-" * len(header),
    ]

    def row(name: str, task: str, figure: dict[str, float]) -> None:
        target, floor = TARGETS.get(name), TARGETS_AT_LEAST.get(name)
        if target is not None:
            mark, target_text = (" ok" if figure["ratio"] <= target else " over"), f"<={target:g}"
        elif floor is not None:
            mark, target_text = (" ok" if figure["ratio"] >= floor else " under"), f">={floor:g}"
        else:
            mark, target_text = "", "-"
        old = f"{figure['before_ratio']:8.3f}" if "before_ratio" in figure else f"{'-':>8}"
        lines.append(
            f"{name:<28} {task:<9} {old} {figure['ratio']:8.3f} {target_text:>8}{mark:<4}"
            f"{_ms(figure['numerator_s'])} / {_ms(figure['denominator_s'])}"
        )

    for task, figure in seconds["env_step_over_physics"].items():
        row("env_step_over_physics", task, figure)
    fixed = [
        f"{task} {f['over_fine_physics']:.3f}"
        for task, f in seconds["env_step_over_physics"].items()
        if "over_fine_physics" in f
    ]
    if fixed:
        some = next(iter(seconds["env_step_over_physics"].values()))
        lines.append(
            f"  (the control step over the fine 5 ms model's bare period, "
            f"{_ms(some['fine_physics_s']).strip()}, a fixed reference: {', '.join(fixed)})"
        )
    for task, figure in seconds.get("batch_over_physics", {}).items():
        row("batch_over_physics", task, figure)
    if "batch_over_physics" in seconds:
        lines.append(
            "  (batch: the replication's 20 fresh starts stepped as one batch over the bare "
            "mj_step of their sub-steps; before: the same runs one at a time, over theirs)"
        )
    row("sonar_over_physics", "corner_t", seconds["sonar_over_physics"])
    if "laser_over_physics" in seconds:
        row("laser_over_physics", "corner_t", seconds["laser_over_physics"])
    rbf = seconds["rbf_forward_batch_over_loop"]
    row("rbf_forward_batch_over_loop", "corner_t", rbf)
    if "skill_step_over_physics" in seconds:
        row("skill_step_over_physics", "corner_t", seconds["skill_step_over_physics"])
    learn = seconds["learn_over_physics"]
    row("learn_over_physics", "corner_t", learn)
    if "replicate_over_physics" in seconds:
        row("replicate_over_physics", "1 seed", seconds["replicate_over_physics"])
        if "replicate_over_fine_physics" in seconds:
            row("replicate_over_fine_physics", "1 seed", seconds["replicate_over_fine_physics"])
        row("parallel_speedup", "2 vs 1", seconds["parallel_speedup"])
        lines.append(
            "  (replicate: one seed, timed once, over the bare mj_step of its "
            f"{seconds['replicate_over_physics']['sub_steps']} sub-steps; parallel_speedup: "
            "seeds per second with 2 workers over 1, each pool warm, shown as seconds per seed)"
        )
        speed = seconds["parallel_speedup"]
        if "startup_s" in speed:
            lines.append(
                f"  (worker start-up, apart: {speed['startup_s']['1']:.1f} s for 1 worker, "
                f"{speed['startup_s']['2']:.1f} s for 2; peak memory of a worker: "
                f"{speed['peak_rss_mb_per_worker']:.0f} MB)"
            )
    else:
        lines.append(f"not measured (--no-replication): {', '.join(REPLICATION_FIGURES)}")
    some_task = next(iter(seconds["env_step_over_physics"].values()))
    lines += [
        "",
        f"physics: {some_task['sub_steps']} bare mj_step calls per control period; C_S of "
        f"{rbf['units']} units on {rbf['inputs']} inputs, batch of {rbf['batch']}; learning from "
        f"{learn['demonstrations']} demonstrations of {learn['control_steps']} control steps",
        "versions: " + ", ".join(f"{k} {v}" for k, v in result["versions"].items()),
        *(f"{name}: {path}" for name, path in result.get("paths", {}).items()),
        f"machine: {result['machine']['platform']}, {result['machine']['cpus']} CPUs",
        "",
        f"where one control step of corner_t goes (cProfile over {PROFILE_STEPS} random steps, "
        "per step, top by own time):",
        f"  {'own':>9} {'cumulative':>10} {'calls':>7}  function",
    ]
    for entry in result["profile_corner_t_control_step"]:
        own, cumulative = entry["own_s_per_step"] * 1e6, entry["cumulative_s_per_step"] * 1e6
        calls, function = entry["calls_per_step"], entry["function"]
        lines.append(f"  {own:7.1f}us {cumulative:8.1f}us {calls:7.1f}  {function}")
    return "\n".join(lines)


def check_out(out: str | Path | None) -> Path | None:
    """The JSON output path, refused at once if it names a folder."""
    if out is None:
        return None
    path = Path(out)
    if path.is_dir():
        raise ValueError(f"--out must name a file, got the folder {path}")
    return path


def main_bench(
    repeats: int,
    out: str | Path | None = None,
    tasks: Sequence[str] | None = None,
    replication: bool = True,
):
    """Run the benchmark, print the table, and write the JSON to `out` if given."""
    repeats = check_repeats(repeats)
    path = check_out(out)
    result = run_bench(repeats, tasks, replication=replication)
    print(format_report(result))
    if path is not None:
        write_text_atomic(path, json.dumps(result, indent=2) + "\n")
        print(f"wrote {path}")
    return result
