"""How a run ended, as only the simulation knows it: the true pose against the goal and the walls.

The failure anatomy's simulation half (the skill's half is `priamos.learning.skill_anatomy`):
whether the robot
stands in the goal region, how far it is from the region's centre and from the goal heading,
whether it touched anything, and its clearance to the nearest wall, from the compiled model of
any suite scene; and the paper's success rule (`succeeded`), the one every count of success
uses. Nothing here is ever shown to a learner.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from priamos.sim import suite
from priamos.sim.lookup import raw
from priamos.sim.scene_geometry import hull_outline, wall_outlines


def succeeded(outcome: str, in_goal: bool, collided: bool) -> bool:
    """The paper's success (docs/design.md, "The refinement protocol"): t_S itself ended the run
    (outcome "goal") with the robot's true pose in the goal region, and nothing was touched."""
    return outcome == "goal" and in_goal and not collided


def _point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(P, S): distance of each point to each segment a[s]-b[s]."""
    ab = b - a
    ap = points[:, None, :] - a[None, :, :]
    t = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab, axis=-1)


def _inside(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Which points lie inside a convex outline whose corners run counter-clockwise."""
    edges = np.roll(outline, -1, axis=0) - outline
    rel = points[:, None, :] - outline[None, :, :]
    cross = edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]
    return (cross >= 0).all(axis=1)


def polygon_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two convex outlines (corners counter-clockwise); 0 if they overlap."""
    if _inside(a, b).any() or _inside(b, a).any():
        return 0.0
    seg = lambda o: (o, np.roll(o, -1, axis=0))  # noqa: E731  # an outline's edges
    d_ab = _point_segment_distance(a, *seg(b)).min()
    d_ba = _point_segment_distance(b, *seg(a)).min()
    return float(min(d_ab, d_ba))


def clearance(physics: Any) -> float:
    """The gap (m) between the robot's hull and the nearest wall, from above; 0 in contact.

    Counts the box geoms `scene_geometry` calls walls (the docking bay's blocks included), not
    the operator, who walks out of the way."""
    x, y, yaw = physics.pose()
    c, s = math.cos(yaw), math.sin(yaw)
    hull, walls = _outlines(physics)
    hull = hull @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return float(min(polygon_distance(hull, wall) for wall in walls))


def _outlines(physics: Any) -> tuple[np.ndarray, np.ndarray]:
    """The hull's and the walls' outlines, read once per model: neither moves, and reading the
    walls builds an MjData (about a millisecond, at every run's end)."""
    model, _ = raw(physics)
    kept = getattr(physics, "_run_end_outlines", None)
    if kept is None or kept[0] is not model:
        kept = (model, hull_outline(physics), wall_outlines(physics))
        physics._run_end_outlines = kept
    return kept[1], kept[2]


def end_facts(env: Any) -> dict[str, Any]:
    """The simulation's facts at the end of a run in a suite environment (JSON-safe)."""
    physics = env.physics
    info = suite.privileged(env)
    return {
        "inside": bool(info["success"]),
        "distance": float(np.linalg.norm(info["pose"][:2] - info["goal"][:2])),
        "heading_error": float(abs(math.degrees(physics.yaw_error("goal_region")))),
        "collision": bool(info["collision"]),
        "clearance": clearance(physics),
    }
