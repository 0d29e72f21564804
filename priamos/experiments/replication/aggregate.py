"""The replication over seeds, per table and trial: each count's mean with its 95% interval,
success and reached with Wilson's, and how the runs ended, for the unrefined and the refined
skill from the same fresh starts, and the unrefined skill from its own demonstrations' starts."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from priamos.experiments.anatomy.ends import count_columns
from priamos.experiments.replication.config import COUNTS
from priamos.experiments.statistics import mean_interval, wilson


def summarize(runs: Sequence[dict], table: str, trials: int) -> dict[str, Any]:
    """Per trial: mean and 95% interval of each count, success and reached with Wilson."""
    rows = [r["tables"][table] for r in runs]
    out: dict[str, Any] = {"seeds": len(rows)}
    for name in COUNTS:
        per_trial = [mean_interval([row["trials"][k][name] for row in rows]) for k in range(trials)]
        out[name] = {key: [t[key] for t in per_trial] for key in ("mean", "lo", "hi")}
        out[name]["lo"] = [max(0.0, v) for v in out[name]["lo"]]  # a count is never negative
    for name in ("success", "reached"):
        per_trial = [
            wilson(sum(row["trials"][k][name] for row in rows), len(rows)) for k in range(trials)
        ]
        out[name] = {key: [t[key] for t in per_trial] for key in ("rate", "lo", "hi")}
    for key in ("before", "after"):  # the unrefined and the refined skill, same fresh starts
        if all(key in row for row in rows):
            out[key] = _starts_summary([row[key] for row in rows])
    shown = [row.get("reproduction") for row in rows]
    if rows and all(r is not None for r in shown):
        out["reproduction"] = _starts_summary(shown)
    if rows and all("user_actions" in row for row in rows):
        out["user_actions"] = _arm_summary([row["user_actions"] for row in rows], trials)
    if all("end" in t for row in rows for t in row["trials"]):
        out["ends"] = [
            count_columns(row["trials"][k]["end"] for row in rows) for k in range(trials)
        ]
    outcomes: dict[str, int] = {}
    for row in rows:
        for t in row["trials"]:
            outcomes[t["outcome"]] = outcomes.get(t["outcome"], 0) + 1
    out["outcomes"] = dict(sorted(outcomes.items()))
    return out


def _arm_summary(arms: Sequence[dict], trials: int) -> dict[str, Any]:
    """Success and C_S insertions per trial, and the fresh starts, of the user-actions arm."""
    out: dict[str, Any] = {}
    per_trial = [mean_interval([a["trials"][k]["C_S"] for a in arms]) for k in range(trials)]
    out["C_S"] = {key: [t[key] for t in per_trial] for key in ("mean", "lo", "hi")}
    won = [wilson(sum(a["trials"][k]["success"] for a in arms), len(arms)) for k in range(trials)]
    out["success"] = {key: [t[key] for t in won] for key in ("rate", "lo", "hi")}
    out["after"] = _starts_summary([a["after"] for a in arms])
    return out


def _starts_summary(evaluations: Sequence[dict]) -> dict[str, Any]:
    """Success over a set of starts per seed, with Wilson's interval, per seed, and where the
    runs are kept how they ended and the collisions (count, per seed, rate with Wilson's)."""
    starts = sum(e["starts"] for e in evaluations)
    out = wilson(sum(e["success"] for e in evaluations), starts)
    out["starts"] = starts
    out["per_seed"] = [e["success"] for e in evaluations]
    # Wilson's interval treats every start as independent; the starts of one seed share its
    # demonstrations and skill. Over the seeds' own rates, Student's t gives what another draw
    # of seeds would move the rate by (measured: more than Wilson's interval says).
    over = mean_interval([e["success"] / e["starts"] for e in evaluations])
    out["over_seeds"] = {**over, "lo": max(0.0, over["lo"]), "hi": min(1.0, over["hi"])}
    if all("runs" in e for e in evaluations):
        out["ends"] = count_columns(r["end"] for e in evaluations for r in e["runs"])
        hits = [sum(r["end"]["kind"] == "collision" for r in e["runs"]) for e in evaluations]
        out["collisions"] = {**wilson(sum(hits), starts), "count": sum(hits), "per_seed": hits}
    return out
