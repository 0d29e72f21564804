"""The criteria t_S (termination) and e_S (error): how their regions are made.

What the paper says (Section 5; e_S also Section 4.2). t_S is "a hypercube with the goal state as
its center and its width depending on the resolution of the sensors and the desired positioning
accuracy". e_S is the hyperinterval [[y_m1, y_M1], ..., [y_mn, y_Mn]] of the states encountered in
the demonstrations; a state outside it is an error. Refinement (Section 6) inserts regions into
both: a labelled one after an abort, an unlabelled one where a criterion fired wrongly.

What we chose (each documented where it is made): e_S's interval is widened by a margin; with
several demonstrations t_S is one cube per goal state ("cubes") or one box around them all
("box"), bounded only on dimensions chosen greedily to tell the goals from every other
demonstrated state; a region refinement adds is a cube (`_cube`), on t_S by default over the
dimensions t_S already describes goals by (`goal_dimensions`); a wrong e_S gains an unlabelled
cube around the state (the paper's; `RefineConfig.known_region`) or, the earlier set-up, grows
the known interval to include it (`grow_known`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from priamos.learning.learn_config import GOAL_DESCRIPTIONS, GOAL_SHAPES, LearnConfig, _config
from priamos.learning.preprocess import VALID_HI, VALID_LO, as_readings, valid
from priamos.learning.regions import ERROR, GOAL, RegionList
from priamos.learning.skill import Skill
from priamos.learning.training_set import TrainingSet

__all__ = [
    "GOAL_SHAPES",
    "GoalDescription",
    "criteria",
    "encountered_interval",
    "goal_dimensions",
    "goal_region",
    "grow_known",
]

# --------------------------------------------------------------------------------------------
# Made from the demonstrations (Section 5)


def encountered_interval(
    states: object, margin: float | np.ndarray = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """The e_S hyperinterval [[y_m1, y_M1], ..., [y_mn, y_Mn]] around every state seen.

    `margin` (in reading units; one value, or one per dimension) widens it on both sides so that
    y_mi < y_Mi strictly and a new reading a sensor-noise step outside the demonstrated range is
    not an error at once.
    """
    margin = np.asarray(margin, dtype=np.float64)
    if not np.all(margin > 0):
        raise ValueError(f"margin: expected margin > 0, got {margin!r}")
    y = as_readings(states, "states")
    if margin.ndim and margin.shape != (y.shape[1],):
        raise ValueError(f"margin: expected one value or {y.shape[1]}, got shape {margin.shape}")
    return y.min(axis=0) - margin, y.max(axis=0) + margin


def reading_changes(percepts: Sequence[object], lo: float, hi: float) -> np.ndarray:
    """Per sensor, the largest change of its reading between two consecutive samples of one
    demonstration where both readings are valid (in [lo, hi)); 0 where no such pair exists."""
    parts = [as_readings(p, "percepts") for p in percepts]
    change = np.zeros(parts[0].shape[1])
    for y in parts:
        if y.shape[0] < 2:
            continue
        both = valid(y[1:], lo, hi) & valid(y[:-1], lo, hi)
        step = np.where(both, np.abs(np.diff(y, axis=0)), 0.0)
        change = np.maximum(change, step.max(axis=0))
    return change


def error_margin(data: TrainingSet, cfg: LearnConfig) -> float | np.ndarray:
    """e_S's margin for `data`: the config's value, or derived as `cfg.margin_from` says."""
    if cfg.error_margin is not None or cfg.margin_from == "translation":
        return cfg.margin(data.translation)
    return cfg.sensor_resolution + reading_changes(data.percepts, cfg.valid_lo, cfg.valid_hi)


@dataclass(frozen=True)
class GoalDescription:
    """The t_S hypercube(s): bounds (cubes, sensors), -inf/inf outside the chosen dimensions."""

    lo: np.ndarray  # (cubes, n)
    hi: np.ndarray
    dims: list[int]  # the dimensions chosen greedily, in the order they were chosen
    half_width: float
    indistinguishable: int  # non-goal states no chosen dimension tells apart from a goal


def goal_region(
    readings_list: Sequence[object],
    resolution: float = 0.05,
    accuracy: float = 0.1,
    lo: float = VALID_LO,
    hi: float = VALID_HI,
    shape: str = "cubes",
    describe: str = "greedy",
) -> GoalDescription:
    """The termination criterion t_S: hypercubes around the goal states y(T) (Section 5).

    The paper: "a hypercube with the goal state as its center and its width depending on the
    resolution of the sensors and the desired positioning accuracy": half-width `resolution +
    accuracy` (a reading may be off by the resolution, the robot may stop anywhere within the
    accuracy). With several demonstrations, `shape="cubes"` (default) puts one such cube around
    each demonstration's goal state: the goal as demonstrated, and no more. `shape="box"`
    stretches one cube to the bounding box of all goal states, which in many dimensions also
    covers states between the goals that no demonstration ended in (e.g. a sample before the
    goal). Dimensions are added greedily, each time the one that moves most of the remaining
    (non-goal state, cube) pairs apart (every sample but the last of each demonstration is a
    non-goal state), until no non-goal state lies in any cube. Sensors valid in every goal state
    are tried first: a lost echo is a poor description of a goal. States that no dimension
    separates from some cube are counted in `indistinguishable`. `describe="valid"` bounds every
    sensor valid in every goal state from the start (the goal as fully as the sensors see it),
    then adds the others greedily if states remain: a goal that the greedy choice told apart
    from the demonstrated states by the side sensors alone also fires wherever the sides read
    alike, e.g. at a bay's mouth.
    """
    if describe not in GOAL_DESCRIPTIONS:
        raise ValueError(f"describe: expected one of {list(GOAL_DESCRIPTIONS)}, got {describe!r}")
    if not (float(resolution) >= 0 and float(accuracy) >= 0 and resolution + accuracy > 0):
        raise ValueError(
            f"resolution, accuracy: expected >= 0 with a positive sum, "
            f"got {resolution!r}, {accuracy!r}"
        )
    if shape not in GOAL_SHAPES:
        raise ValueError(f"shape: expected one of {list(GOAL_SHAPES)}, got {shape!r}")
    if len(readings_list) == 0:
        raise ValueError("readings_list: expected at least one demonstration, got none")
    ys = [
        as_readings(r, f"readings of demonstration {k}", min_samples=2)
        for k, r in enumerate(readings_list)
    ]
    n = ys[0].shape[1]
    if any(y.shape[1] != n for y in ys):
        raise ValueError(f"readings_list: expected {n} sensors in every demonstration")
    goals = np.stack([y[-1] for y in ys])
    others = np.concatenate([y[:-1] for y in ys])
    h = float(resolution + accuracy)
    if shape == "box":
        cube_lo, cube_hi = goals.min(axis=0)[None] - h, goals.max(axis=0)[None] + h
    else:
        cube_lo, cube_hi = goals - h, goals + h
    # (states, cubes, dims): dimension i tells state s apart from cube j.
    apart = (others[:, None, :] < cube_lo[None]) | (others[:, None, :] > cube_hi[None])
    goal_valid = valid(goals, lo, hi).all(axis=0)
    remaining = np.ones(apart.shape[:2], dtype=bool)  # (state, cube) pairs not yet apart
    dims: list[int] = []
    tiers = [np.flatnonzero(goal_valid), np.flatnonzero(~goal_valid)]
    if describe == "valid":
        dims = [int(i) for i in tiers.pop(0)]
        if dims:
            remaining &= ~apart[:, :, dims].any(axis=2)
    for tier in tiers:
        pool = [int(i) for i in tier]
        while remaining.any() and pool:
            gain = (apart[:, :, pool] & remaining[:, :, None]).sum(axis=(0, 1))
            best = int(np.argmax(gain))
            if gain[best] == 0:
                break
            dims.append(pool.pop(best))
            remaining &= ~apart[:, :, dims[-1]]
    if not dims:
        # Nothing separates the goal (e.g. a demonstration that never moved): describe it by
        # every sensor valid there so that t_S is still a bounded, meaningful region.
        dims = [int(i) for i in np.flatnonzero(goal_valid)] or list(range(n))
    region_lo = np.full(cube_lo.shape, -np.inf)
    region_hi = np.full(cube_hi.shape, np.inf)
    region_lo[:, dims] = cube_lo[:, dims]
    region_hi[:, dims] = cube_hi[:, dims]
    return GoalDescription(region_lo, region_hi, dims, h, int(remaining.any(axis=1).sum()))


def criteria(
    data: TrainingSet, config: LearnConfig | None = None
) -> tuple[RegionList, RegionList, GoalDescription]:
    """t_S (a hypercube around the goal states) and e_S (the encountered states), Section 5."""
    cfg = _config(config)
    dim = len(data.sensors)
    error = RegionList(dim, default=ERROR)
    e_lo, e_hi = encountered_interval(np.concatenate(data.percepts), error_margin(data, cfg))
    error.insert(e_lo, e_hi, None)
    g = goal_region(
        data.percepts,
        cfg.sensor_resolution,
        cfg.accuracy,
        cfg.valid_lo,
        cfg.valid_hi,
        cfg.goal_shape,
        cfg.goal_dims,
    )
    goal = RegionList(dim, default=None)
    for lo, hi in zip(g.lo, g.hi, strict=True):
        goal.insert(lo, hi, GOAL)
    return goal, error, g


# --------------------------------------------------------------------------------------------
# The regions refinement adds (Section 6)


def _cube(
    center: np.ndarray, half: float, dims: Sequence[int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """A hypercube around `center`; with `dims`, bounded on those dimensions only."""
    lo, hi = center - half, center + half
    if dims is not None:
        free = np.ones(center.shape, dtype=bool)
        free[list(dims)] = False
        lo[free], hi[free] = -np.inf, np.inf
    return lo, hi


def goal_dimensions(skill: Skill) -> list[int]:
    """The dimensions t_S describes a goal by: those any goal region of it bounds.

    Regions that t_S gains are described in the same terms as its initial cubes (Section 5
    chose those dimensions to tell the goal apart from everything else demonstrated); e_S,
    which uses every relevant sensor, keeps all dimensions.
    """
    lo, hi = skill.goal.lo, skill.goal.hi
    goal = np.array([lab == GOAL for lab in skill.goal.labels], dtype=bool)
    if not goal.any():
        return list(range(skill.goal.dim))
    bounded = (np.isfinite(lo[goal]) | np.isfinite(hi[goal])).any(axis=0)
    return [int(i) for i in np.flatnonzero(bounded)] or list(range(skill.goal.dim))


def grow_known(skill: Skill, point: np.ndarray, margin: float) -> None:
    """e_S fired where the robot was fine: grow e_S's known interval to include `point`.

    The interval grown is the unlabelled region of lowest precedence (the one built from the
    demonstrations); regions inserted later keep their precedence over it.
    """
    labels = skill.error.labels
    known = [k for k, lab in enumerate(labels) if lab is None]
    if not known:
        skill.error.insert(point - margin, point + margin, None)
        return
    k = known[-1]
    lo = np.minimum(skill.error.lo[k], point - margin)
    hi = np.maximum(skill.error.hi[k], point + margin)
    skill.error.replace(k, lo, hi)
