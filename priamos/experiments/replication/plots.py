"""The replication's pictures: our per-trial counts against the paper's, and paths in the scene.

The paper prints Tables 1-3 as one number per trial and function (units inserted into C_S and r_S,
regions into t_S, and whether the trial succeeded), from one robot and one run. Ours are means
over seeds, so a table alone hides how much they spread. `plot_table` draws each trial's mean with
its 95% interval (and the success rate with its Wilson interval) and the paper's single numbers as
distinct markers on the same axes, so that a reader sees at once whether the paper's run lies
inside what our seeds do. `plot_paths` shows where the robot went: the scene from above (walls and
regions read from the model by `priamos.sim.scene_geometry`, as the rerun recordings draw it), the
demonstrated paths, and the paths of chosen trials (e.g. 1 and 4: before and after refinement).

Matplotlib's Agg canvas is used directly, with no pyplot state, so that the plots work headless
and in worker processes; files are written to a temporary name and renamed when complete.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from priamos.experiments.figures import TITLES, save_figure, scene_axes

COUNTS = ("C_S", "r_S", "t_S", "e_S")
_COLOURS = {"C_S": "tab:blue", "r_S": "tab:orange", "t_S": "tab:green", "e_S": "tab:red"}
_TRIAL_COLOURS = ("tab:red", "tab:blue", "tab:purple", "tab:green", "tab:brown", "tab:pink")


def _series(name: str, values: Any, n: int | None) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64) if values is not None else np.empty(0)
    if arr.ndim != 1 or arr.size == 0 or (n is not None and arr.size != n):
        want = f"{n} numbers (one per trial)" if n else "a list of numbers, one per trial"
        raise ValueError(f"{name}: expected {want}, got {values!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite numbers, got {arr.tolist()}")
    return arr


def _interval(name: str, entry: Any, centre: str, n: int | None) -> dict[str, np.ndarray]:
    if not isinstance(entry, Mapping) or not {centre, "lo", "hi"} <= set(entry):
        raise ValueError(f"{name}: expected a dict with {centre!r}, 'lo' and 'hi', got {entry!r}")
    values = {key: _series(f"{name}[{key!r}]", entry[key], n) for key in (centre, "lo", "hi")}
    if np.any(values["lo"] > values[centre] + 1e-9) or np.any(values[centre] > values["hi"] + 1e-9):
        raise ValueError(
            f"{name}: expected lo <= {centre} <= hi, got lo {values['lo'].tolist()}, "
            f"{centre} {values[centre].tolist()}, hi {values['hi'].tolist()}"
        )
    return values


def plot_table(
    table: str, ours: Mapping[str, Any], paper: Mapping[str, Sequence[float]], path
) -> Path:
    """Draw one table's insertions and success per trial, ours against the paper's; the PNG.

    ours: {"C_S": {"mean": [...], "lo": [...], "hi": [...]}, "r_S", "t_S", "e_S" alike,
    "success": {"rate": [...], "lo": [...], "hi": [...]}}, one number per trial (95% interval
    for the counts, Wilson interval for the rate). paper: {"C_S": [...], "r_S", "t_S",
    "success": [...]}, the paper's numbers per trial; a function it does not report is left out.
    """

    table = str(table)
    if table not in TITLES:
        raise ValueError(f"table: expected one of {sorted(TITLES)}, got {table!r}")
    if not isinstance(ours, Mapping) or "success" not in ours:
        raise ValueError(f"ours: expected a dict with {[*COUNTS, 'success']}, got {ours!r}")
    if not isinstance(paper, Mapping):
        raise ValueError(f"paper: expected a dict of per-trial lists, got {paper!r}")
    success = _interval("ours['success']", ours["success"], "rate", None)
    n = len(success["rate"])
    counts = {k: _interval(f"ours[{k!r}]", ours[k], "mean", n) for k in COUNTS if k in ours}
    missing = [k for k in COUNTS if k not in counts]
    if missing:
        raise ValueError(f"ours: expected every count {list(COUNTS)}, missing {missing}")
    papers = {k: _series(f"paper[{k!r}]", v, n) for k, v in paper.items()}
    unknown = set(papers) - {*COUNTS, "success"}
    if unknown:
        raise ValueError(f"paper: unknown keys {sorted(unknown)}; expected {[*COUNTS, 'success']}")

    trials = np.arange(1, n + 1)
    fig = Figure(figsize=(11, 4.4))
    ax_counts, ax_success = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    width = 0.18
    for i, (name, values) in enumerate(counts.items()):
        x = trials + (i - (len(counts) - 1) / 2) * width
        mean = values["mean"]
        error = np.vstack([mean - values["lo"], values["hi"] - mean]).clip(min=0)
        colour = _COLOURS[name]
        ax_counts.errorbar(
            x, mean, yerr=error, fmt="o", color=colour, capsize=3, label=f"{name} ours (95% CI)"
        )
        if name in papers:
            ax_counts.plot(
                x,
                papers[name],
                marker="D",
                linestyle="none",
                markerfacecolor="white",
                markeredgecolor=colour,
                markersize=8,
                markeredgewidth=1.8,
                label=f"{name} paper",
            )
    ax_counts.set_xticks(trials, [f"trial {k}" for k in trials])
    ax_counts.set_ylabel("insertions in the trial")
    ax_counts.set_ylim(bottom=min(0.0, ax_counts.get_ylim()[0]))
    ax_counts.set_title("units (C_S, r_S) and regions (t_S, e_S) inserted")
    ax_counts.grid(axis="y", alpha=0.3)
    ax_counts.legend(fontsize=8, ncol=2, loc="upper right")

    rate = success["rate"]
    error = np.vstack([rate - success["lo"], success["hi"] - rate]).clip(min=0)
    ax_success.errorbar(
        trials, rate, yerr=error, fmt="o-", color="black", capsize=4, label="ours (Wilson 95%)"
    )
    if "success" in papers:
        ax_success.plot(
            trials,
            papers["success"],
            marker="*",
            linestyle="none",
            color="tab:red",
            markersize=14,
            label="paper",
        )
    ax_success.set_xticks(trials, [f"trial {k}" for k in trials])
    ax_success.set_ylim(-0.05, 1.05)
    ax_success.set_ylabel("success (rate over seeds; paper: 0 or 1)")
    ax_success.set_title("success per trial")
    ax_success.grid(axis="y", alpha=0.3)
    ax_success.legend(fontsize=8, loc="lower right")
    fig.suptitle(TITLES[table])
    fig.tight_layout()
    return save_figure(fig, path)


def _path_array(name: str, values: Any) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) == 0:
        raise ValueError(f"{name}: expected shape (n, 2) with n >= 1 (x, y), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite x, y, got a non-finite value")
    return arr


def plot_paths(
    task: str,
    demo_paths: Sequence[np.ndarray],
    trial_paths: Mapping[str, Sequence[np.ndarray]],
    path,
) -> Path:
    """Draw the scene of `task` from above with the demonstrated and the trials' paths; the PNG.

    demo_paths: (n, 2) world x, y per demonstration; trial_paths: {"1": [paths], "4": [...]},
    one path per seed of each named trial.
    """
    demos = [_path_array(f"demo_paths[{i}]", p) for i, p in enumerate(demo_paths)]
    if not isinstance(trial_paths, Mapping):
        raise ValueError(
            f"trial_paths: expected a dict of trial name to paths, got {trial_paths!r}"
        )
    trials = {
        str(name): [_path_array(f"trial_paths[{name!r}][{j}]", p) for j, p in enumerate(paths)]
        for name, paths in trial_paths.items()
    }
    fig, ax = scene_axes(task)
    for i, p in enumerate(demos):
        label = f"demonstrations ({len(demos)})" if i == 0 else None
        ax.plot(p[:, 0], p[:, 1], color="0.35", lw=1.0, alpha=0.7, label=label)
    for k, (name, paths) in enumerate(trials.items()):
        colour = _TRIAL_COLOURS[k % len(_TRIAL_COLOURS)]
        for j, p in enumerate(paths):
            label = f"trial {name} ({len(paths)} run{'s' if len(paths) != 1 else ''})"
            ax.plot(
                p[:, 0], p[:, 1], color=colour, lw=1.4, alpha=0.8, label=label if j == 0 else None
            )
            ax.plot(p[-1, 0], p[-1, 1], marker="o", color=colour, markersize=4)
    shown = ", ".join(f"trial {name}" for name in trials) or "no trials"
    ax.set_title(f"{task}: demonstrated paths and {shown} (dots: where a run ended)")
    ax.legend(fontsize=8, loc="best", framealpha=0.9)
    ax.grid(alpha=0.2)
    fig.tight_layout()
    return save_figure(fig, path)
