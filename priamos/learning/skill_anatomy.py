"""How a run ended, as far as the skill can tell: what fired, why, how new the states were.

The failure anatomy of a run has two halves. What only the simulation knows (the true pose inside
the goal region, the distance to it, a collision, the user's reason for an abort) lives in
`priamos`. What the skill itself knew lives here, as plain data that a run on a real robot's
logs can produce as well:
- `error_cause`: when e_S fired, the region that fired (a rule-1 error region) or, outside every
  known region, each selected sensor whose reading lay outside the known interval, with the bounds;
- novel steps (every unit of C_S below r_min; `ApplicationRecord.novel`, `TrialRecord.novel`),
  counted by the caller;
- `known_distance`: the distance from each state of the run to the nearest state C_S knows (its
  units' centres), in the sensor space the networks use, and the share of that distance that comes
  from lost echoes (a reading of the maximum range on either side), because a lost echo counts as
  a wall 5 m away and can decide which unit is nearest on its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from priamos.learning.apply import ERROR
from priamos.learning.preprocess import VALID_HI
from priamos.learning.regions import ERROR as ERROR_LABEL
from priamos.learning.skill import Skill


def _known_interval(skill: Skill) -> int | None:
    """Index (precedence order) of e_S's interval of the demonstrated states: the unlabelled
    region of lowest precedence, the one `priamos.learning.criteria.criteria` built first."""
    known = [k for k, label in enumerate(skill.error.labels) if label is None]
    return known[-1] if known else None


def error_cause(skill: Skill, readings: Sequence[float] | np.ndarray) -> dict[str, Any]:
    """Why e_S fires at `readings` (all 24): the region, or the sensors outside the known states.

    Returns `{"region": k or None, "sensors": [{"sensor", "reading", "lo", "hi"}, ...]}`. `region`
    is the index (precedence order) of the error region that contains the reading, if one does;
    otherwise the reading lies outside every known region and `sensors` lists each selected
    sensor (by its number among all sensors) whose reading leaves e_S's interval of the
    demonstrated states. Both empty: e_S does not fire here.
    """
    p = skill.perception(readings)
    k = skill.error.find(p)
    if k is not None:
        if skill.error.labels[k] == ERROR_LABEL:
            return {"region": int(k), "sensors": []}
        return {"region": None, "sensors": []}  # inside a known region: e_S is silent
    if skill.error.default != ERROR_LABEL:
        return {"region": None, "sensors": []}
    base = _known_interval(skill)
    if base is None:  # no known region at all: every state is an error
        return {"region": None, "sensors": []}
    lo, hi = skill.error.lo[base], skill.error.hi[base]
    out = []
    for i in np.flatnonzero((p < lo) | (p > hi)):
        out.append(
            {
                "sensor": int(skill.sensors[i]),
                "reading": float(p[i]),
                "lo": float(lo[i]),
                "hi": float(hi[i]),
            }
        )
    return {"region": None, "sensors": out}


def known_distance(
    centers: np.ndarray, states: np.ndarray, lost_echo: float = VALID_HI
) -> dict[str, float | None]:
    """Median distance of the states to their nearest centre, and the lost-echo share of it.

    `centers` (units, n_x) are the states C_S knows; `states` (steps, n_x) the run's. Per state,
    the share is the part of the squared distance to the nearest centre contributed by dimensions
    where either side reads `lost_echo` (or more); the result gives the median distance and the
    median share. None for a run without states.
    """
    c = np.asarray(centers, dtype=np.float64)
    x = np.asarray(states, dtype=np.float64)
    if x.size == 0 or c.size == 0:
        return {"median": None, "lost_echo_share": None}
    x = x.reshape(-1, c.shape[1])
    d2 = ((x[:, None, :] - c[None, :, :]) ** 2).sum(-1)
    nearest = d2.argmin(axis=1)
    diff2 = (x - c[nearest]) ** 2
    lost = (x >= lost_echo) | (c[nearest] >= lost_echo)
    total = diff2.sum(axis=1)
    share = np.where(total > 0, (diff2 * lost).sum(axis=1) / np.where(total > 0, total, 1), 0.0)
    return {
        "median": float(np.median(np.sqrt(total))),
        "lost_echo_share": float(np.median(share)),
    }


def skill_side(
    skill: Skill,
    outcome: str,
    final_readings: np.ndarray,
    states: np.ndarray,
    novel: int,
    centers: np.ndarray | None = None,
    error: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The skill's half of a run's end: the e_S cause (for an `error` end), novelty, distance.

    `novel`: the run's novel steps; `centers`: what C_S knew when the run began
    (default: its centres now); `error`: the e_S cause as computed when it fired (default:
    computed now from `final_readings`).
    """
    known = skill.control.centers.detach().numpy() if centers is None else centers
    out: dict[str, Any] = {
        "novel_steps": int(novel),
        "known_distance": known_distance(known, states),
    }
    if outcome == ERROR:
        cause = error_cause(skill, final_readings) if error is None else error
        out["step"] = len(states)
        out.update(cause)
    return out
