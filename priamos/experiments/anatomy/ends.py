"""The failure anatomy: how every run ended and why, as data, counts, a table and a picture.

Each run (a refinement trial, a fresh start after refinement, an application) gets an `end`
object that joins what the skill knew (`priamos.learning.skill_anatomy.skill_side`) with what only
the
simulation knows (`priamos.sim.run_end.end_facts`) and, for a trial, the user's reason for an abort:

- `kind`: `goal` (t_S), `error` (e_S), `collision`, `aborted` (the user), `step_limit`,
  `episode_end`. A collision outranks the criterion that ended the run after it (`criterion`
  keeps that one);
- `goal`: `inside` (the true pose in the goal region), `distance` (m to its centre),
  `heading_error` (deg);
- `error`: `step`, and `sensors` ({sensor, reading, lo, hi} for each relevant sensor outside the
  known interval) or `region` (the rule-1 error region that fired);
- `aborted`: `reason` (the simulated user's rule, or `person`) and `clearance` (m to the nearest
  wall);
- every run: `novel_steps` and `known_distance` ({median, lost_echo_share}), `steps`, `distance`,
  `inside`, `clearance`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

KINDS = ("goal", "error", "collision", "aborted", "step_limit", "episode_end")
# The breakdown's columns: a goal end split by where the robot really was, an e_S end by whether
# it fired at the very first reading (the start lay outside the demonstrated states).
COLUMNS = (
    ("goal_inside", "t_S in goal"),
    ("goal_outside", "t_S outside goal"),
    ("error_first", "e_S at first reading"),
    ("error_later", "e_S later"),
    ("collision", "collision"),
    ("aborted", "user aborted"),
    ("step_limit", "step limit"),
    ("episode_end", "time limit"),
)
_OUTCOME_KIND = {"stopped": "aborted"}  # priamos.learning.apply's word for the user's stop


def end_object(
    outcome: str,
    steps: int,
    skill_side: dict[str, Any],
    facts: dict[str, Any],
    reason: str | None = None,
) -> dict[str, Any]:
    """One run's `end` object from its outcome, the skill's half and the simulation's half."""
    kind = _OUTCOME_KIND.get(outcome, outcome)
    if kind not in KINDS:
        raise ValueError(f"outcome: expected one of {KINDS} or 'stopped', got {outcome!r}")
    end: dict[str, Any] = {"kind": kind, "steps": int(steps)}
    if facts["collision"]:
        end["kind"], end["criterion"] = "collision", kind
    end.update(
        inside=bool(facts["inside"]),
        distance=float(facts["distance"]),
        heading_error=float(facts["heading_error"]),
        clearance=float(facts["clearance"]),
        novel_steps=int(skill_side["novel_steps"]),
        known_distance=dict(skill_side["known_distance"]),
    )
    if kind == "error":
        end["step"] = int(skill_side.get("step", steps))
        end["sensors"] = list(skill_side.get("sensors", []))
        end["region"] = skill_side.get("region")
    if kind == "aborted":
        end["reason"] = reason
    return end


def column(end: dict[str, Any]) -> str:
    """The breakdown column a run's end falls in (see COLUMNS)."""
    kind = end["kind"]
    if kind == "goal":
        return "goal_inside" if end["inside"] else "goal_outside"
    if kind == "error":
        return "error_first" if end.get("step", 1) == 0 else "error_later"
    return kind


def count_kinds(ends: Iterable[dict[str, Any]]) -> dict[str, int]:
    """How many runs ended each way, every kind listed (zero included)."""
    counts = dict.fromkeys(KINDS, 0)
    for e in ends:
        counts[e["kind"]] += 1
    return counts


def count_columns(ends: Iterable[dict[str, Any]]) -> dict[str, int]:
    """How many runs fall in each breakdown column (zero included)."""
    counts = dict.fromkeys((c for c, _ in COLUMNS), 0)
    for e in ends:
        counts[column(e)] += 1
    return counts


def abort_reasons(ends: Iterable[dict[str, Any]]) -> dict[str, int]:
    """How often each abort reason occurs among the aborted runs."""
    out: dict[str, int] = {}
    for e in ends:
        if e["kind"] == "aborted":
            key = str(e.get("reason"))
            out[key] = out.get(key, 0) + 1
    return dict(sorted(out.items()))


def error_sensors(ends: Iterable[dict[str, Any]]) -> dict[int, int]:
    """How often each sensor lay outside e_S's interval among the e_S ends."""
    out: dict[int, int] = {}
    for e in ends:
        for s in e.get("sensors", []) if e["kind"] == "error" else []:
            out[int(s["sensor"])] = out.get(int(s["sensor"]), 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def breakdown_markdown(rows: Sequence[tuple[str, Sequence[dict[str, Any]]]]) -> str:
    """A markdown table: one row per (label, runs' ends), one column per way of ending."""
    head = "| runs | n | " + " | ".join(name for _, name in COLUMNS) + " |"
    lines = [head, "|---|---|" + "---|" * len(COLUMNS)]
    for label, ends in rows:
        counts = count_columns(ends)
        lines.append(
            f"| {label} | {len(ends)} | " + " | ".join(str(counts[c]) for c, _ in COLUMNS) + " |"
        )
    return "\n".join(lines)


def _median(values: Sequence[float]) -> float | None:
    v = sorted(x for x in values if x is not None)
    if not v:
        return None
    mid = len(v) // 2
    return v[mid] if len(v) % 2 else 0.5 * (v[mid - 1] + v[mid])


def notes(ends: Sequence[dict[str, Any]]) -> list[str]:
    """Sentences on what a set of ends shows: e_S's sensors, aborts, novelty, t_S misses."""
    out = []
    n = len(ends)
    if not n:
        return out
    errors = [e for e in ends if e["kind"] == "error"]
    if errors:
        first = sum(e.get("step", 1) == 0 for e in errors)
        sensors = error_sensors(errors)
        top = ", ".join(f"{s} ({k})" for s, k in list(sensors.items())[:4])
        out.append(
            f"e_S ended {len(errors)} of {n} runs, {first} at the first reading; the sensors "
            f"outside the known interval most often: {top or 'none (a rule-1 error region)'}."
        )
    outside = [e for e in ends if e["kind"] == "goal" and not e["inside"]]
    if outside:
        d = _median([e["distance"] for e in outside])
        out.append(
            f"t_S fired outside the goal region in {len(outside)} of {n} runs, a median "
            f"{d:.2f} m from its centre."
        )
    reasons = abort_reasons(ends)
    if reasons:
        out.append(
            "The user aborted "
            + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in reasons.items())
            + f" of {n}."
        )
    novel = [e["novel_steps"] for e in ends]
    dist = _median([e["known_distance"]["median"] for e in ends])
    share = _median([e["known_distance"]["lost_echo_share"] for e in ends])
    if dist is not None:
        out.append(
            f"Runs met {_median(novel):.0f} new situations (median); their states lay a median "
            f"{dist:.2f} m (sensor space) from the nearest known state, "
            f"{share:.0%} of it from lost echoes."
        )
    return out
