"""What the experiments' pictures share: the paper's table titles, a scene drawn from above as
the axes to draw on, and a figure saved atomically as PNG. The replication's (`replication.
plots`) and the failure anatomy's (`anatomy.plots`) pictures both draw with these."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from priamos.data.atomic import atomic_path
from priamos.sim import scene_geometry, suite

TITLES = {
    "1": "Table 1: refinement in the T corner (corner_t)",
    "2": "Table 2: the T-corner skill refined in the L corner (corner_l)",
    "3": "Table 3: refinement of docking (docking)",
}
_DPI = 100


def save_figure(fig: Any, path: str | os.PathLike) -> Path:
    """Write `fig` as PNG to `path` atomically (`priamos.data.atomic.atomic_path`)."""
    path = Path(path)
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=_DPI)
    return path


def scene_axes(task: str) -> tuple[Any, Any]:
    """A figure with the scene of `task` from above: walls, start and goal region, equal axes."""

    if task not in suite.ALL_TASKS:
        raise ValueError(f"task: expected one of {list(suite.ALL_TASKS)}, got {task!r}")
    physics = suite.load(task).physics
    walls = scene_geometry.wall_outlines(physics)
    lo, hi = walls.reshape(-1, 2).min(axis=0), walls.reshape(-1, 2).max(axis=0)
    span = hi - lo
    width = 8.0
    height = float(np.clip(width * span[1] / max(span[0], 1e-6), 4.0, 10.0)) + 0.8
    fig = Figure(figsize=(width, height))
    ax = fig.subplots()
    for outline in walls:
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.55", edgecolor="0.3", lw=0.8))
    for site, colour, label in (
        ("start_region", "tab:green", "start region"),
        ("goal_region", "tab:red", "goal region"),
    ):
        corners = scene_geometry.region_outline(physics, site)
        ax.add_patch(
            Polygon(
                corners, closed=True, fill=False, edgecolor=colour, ls="--", lw=1.5, label=label
            )
        )
    margin = 0.3
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return fig, ax
