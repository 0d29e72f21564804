"""Pictures of the failure anatomy: how runs ended per trial, and how far a skill generalises.

`plot_ends` draws one stacked bar per trial and for the fresh starts (unrefined and refined),
each segment a way of ending (`priamos.experiments.anatomy.ends.COLUMNS`), so that a reader sees
which
layer holds a skill back. `plot_generalisation` draws the fresh starts' success against the
distance from each start to the nearest demonstrated start: how far a skill from N
demonstrations carries.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from priamos.experiments.anatomy.ends import COLUMNS, column
from priamos.experiments.figures import TITLES, save_figure, scene_axes

_COLOURS = {
    "goal_inside": "tab:green",
    "goal_outside": "yellowgreen",
    "error_first": "tab:red",
    "error_later": "salmon",
    "collision": "black",
    "aborted": "tab:orange",
    "step_limit": "tab:purple",
    "episode_end": "tab:gray",
}


def plot_ends(
    table: str, rows: Sequence[tuple[str, Mapping[str, int]]], path: str | os.PathLike
) -> Path:
    """One stacked bar per (label, counts per column); shares of the runs in each bar, and over
    each bar its success (t_S in goal) and collision shares."""
    if not rows:
        raise ValueError("rows: expected at least one (label, counts) pair")
    for label, counts in rows:
        missing = [c for c, _ in COLUMNS if c not in counts]
        if missing:
            raise ValueError(f"rows[{label!r}]: expected counts for {missing}")
    fig = Figure(figsize=(1.1 * len(rows) + 4.0, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(rows))
    bottom = np.zeros(len(rows))
    totals = np.array([max(1, sum(c.values())) for _, c in rows], dtype=float)
    for key, name in COLUMNS:
        share = np.array([c[key] for _, c in rows], dtype=float) / totals
        if share.any():
            ax.bar(x, share, bottom=bottom, color=_COLOURS[key], label=name, width=0.7)
        bottom += share
    # Success and collisions beside each other over every bar: a refined skill that succeeds
    # more but collides more is not better, and the stack alone hides the pair.
    for i, (_, counts) in enumerate(rows):
        won, hit = counts["goal_inside"] / totals[i], counts["collision"] / totals[i]
        ax.text(i, 1.01, f"{won:.0%} ok\n{hit:.0%} hit", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, [label.replace(", ", "\n") for label, _ in rows], fontsize=8)
    ax.set_ylim(0, 1.12)
    ax.set_ylabel("share of runs")
    ax.set_title(f"{TITLES.get(str(table), f'Table {table}')}: how the runs ended", fontsize=9)
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_generalisation(
    series: Mapping[str, Sequence[tuple[float, bool]]],
    path: str | os.PathLike,
    title: str = "",
    bins: int = 6,
) -> Path:
    """Success rate against the distance (m) from a start to the nearest demonstrated start.

    `series`: label -> (distance, success) per fresh start (e.g. "unrefined", "refined"). Each
    distance bin shows its rate and, in the label, how many starts it holds.
    """
    points = [(d, s) for v in series.values() for d, s in v if d is not None]
    if not points:
        raise ValueError("series: expected fresh starts with a distance to a demonstrated start")
    d_all = np.array([d for d, _ in points])
    edges = np.linspace(0.0, float(d_all.max()) + 1e-9, bins + 1)
    fig = Figure(figsize=(6.0, 3.8))
    ax = fig.add_subplot(1, 1, 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    for label, values in series.items():
        d = np.array([v[0] for v in values if v[0] is not None])
        s = np.array([v[1] for v in values if v[0] is not None], dtype=float)
        idx = np.clip(np.digitize(d, edges) - 1, 0, bins - 1)
        rate = [s[idx == b].mean() if (idx == b).any() else np.nan for b in range(bins)]
        ax.plot(centres, rate, marker="o", label=label)
    counts = np.histogram(d_all, edges)[0] // max(1, len(series))
    for c, n in zip(centres, counts, strict=True):
        ax.annotate(f"n={n}", (c, 0.02), ha="center", fontsize=7, color="0.4")
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("distance from the start to the nearest demonstrated start (m)")
    ax.set_ylabel("success rate")
    ax.set_title(title or "how far the skill generalises", fontsize=9)
    ax.legend(fontsize=8, frameon=False)
    fig.tight_layout()
    return save_figure(fig, path)


def generalisation_series(rows: Sequence[Mapping[str, Any]]) -> dict[str, list]:
    """(distance, success) per fresh start from replicate's per-table rows, before and after."""
    out: dict[str, list] = {}
    for key, label in (("before", "unrefined"), ("after", "refined")):
        pts = [
            (r["demo_distance"], bool(r["success"]))
            for row in rows
            for r in row.get(key, {}).get("runs", [])
            if r.get("demo_distance") is not None
        ]
        if pts:
            out[label] = pts
    return out


def plot_run_ends(
    task: str, runs: Sequence[Mapping[str, Any]], path: str | os.PathLike, title: str = ""
) -> Path:
    """The scene from above with every run's path, coloured by how it ended, and its end marked.

    `runs`: `priamos.experiments.suite_skills.apply_in_suite` results with `path` and `end`."""
    if not runs:
        raise ValueError("runs: expected at least one run with a path and an end")
    fig, ax = scene_axes(task)
    names = dict(COLUMNS)
    shown: set[str] = set()
    for r in runs:
        if "path" not in r or "end" not in r:
            raise ValueError("runs: each run needs 'path' and 'end' (apply_in_suite(paths=True))")
        p = np.asarray(r["path"], dtype=np.float64).reshape(-1, 2)
        key = column(r["end"])
        colour = _COLOURS[key]
        label = None if key in shown else names[key]
        shown.add(key)
        ax.plot(p[:, 0], p[:, 1], color=colour, lw=1.1, alpha=0.75, label=label)
        ax.plot(p[-1, 0], p[-1, 1], marker="x" if key != "goal_inside" else "o", color=colour)
    ax.set_title(title or f"{task}: {len(runs)} runs, coloured by how they ended", fontsize=9)
    ax.legend(fontsize=8, loc="best", framealpha=0.9)
    ax.grid(alpha=0.2)
    fig.tight_layout()
    return save_figure(fig, path)
