"""Collisions beside success wherever the replication shows a rate, and the verdict on whether
refinement left the skill as safe as it was."""

from __future__ import annotations

import pytest

from priamos.experiments.anatomy.plots import plot_ends
from priamos.experiments.replication.aggregate import summarize
from priamos.experiments.replication.report import fresh_start_lines, safety_verdicts


def _fresh(kinds: list[str]) -> dict:
    runs = [{"success": k == "goal", "end": {"kind": k, "inside": k == "goal"}} for k in kinds]
    return {"starts": len(kinds), "success": sum(k == "goal" for k in kinds), "runs": runs}


def _row(before: list[str], after: list[str], user: list[str]) -> dict:
    trial = {"C_S": 1, "r_S": 1, "t_S": 0, "e_S": 0, "success": True, "reached": True}
    trial["outcome"] = "goal"
    return {
        "trials": [trial],
        "before": _fresh(before),
        "after": _fresh(after),
        "user_actions": {"trials": [trial], "after": _fresh(user)},
    }


@pytest.fixture
def summary() -> dict:
    first = _row(["goal", "collision"], ["collision", "collision"], ["goal", "goal"])
    second = _row(["error", "goal"], ["goal", "collision"], ["collision", "goal"])
    runs = [{"tables": {"2": first}}, {"tables": {"2": second}}]
    return summarize(runs, "2", 1)


def test_collisions_are_counted_per_seed_and_per_run(summary):
    before, after = summary["before"]["collisions"], summary["after"]["collisions"]
    assert (before["count"], before["per_seed"]) == (1, [1, 0])
    assert (after["count"], after["per_seed"]) == (3, [2, 1])
    assert after["rate"] == pytest.approx(0.75)
    assert summary["user_actions"]["after"]["collisions"]["count"] == 1


def test_the_fresh_start_lines_show_collisions_beside_success(summary):
    text = "\n".join(fresh_start_lines(summary))
    assert "success 0.25 [" in text and "collisions 3 of 4, 0.75 [" in text
    assert "The unrefined skill from the same starts: success 0.50" in text
    assert "collisions 1 of 4, 0.25 [" in text


def test_the_verdict_says_which_arm_made_the_skill_less_safe(summary):
    said = safety_verdicts(summary)
    assert said == [
        "Refined with cloned actions, collides no more than unrefined: NOT held (3 against 1 "
        "collisions from the same 4 starts).",
        "Refined with the user's actions, collides no more than unrefined: held (1 against 1 "
        "collisions from the same 4 starts).",
    ]


def test_the_end_picture_is_drawn_with_its_shares(summary, tmp_path):
    path = plot_ends("2", [("before", summary["before"]["ends"])], tmp_path / "end_2.png")
    assert path.stat().st_size > 1000
