"""The failure anatomy's bookkeeping: end objects, counts and the breakdown, on hand-made runs."""

from __future__ import annotations

import pytest

from priamos.experiments.anatomy import ends as anatomy

FACTS = {"inside": False, "distance": 1.5, "heading_error": 4.0, "collision": False}
SIDE = {"novel_steps": 2, "known_distance": {"median": 0.3, "lost_echo_share": 0.1}}


def test_an_error_at_step_zero_keeps_the_sensor_reading_and_bound():
    side = {
        **SIDE,
        "step": 0,
        "region": None,
        "sensors": [{"sensor": 11, "reading": 1.11, "lo": 1.13, "hi": 3.0}],
    }
    end = anatomy.end_object("error", 0, side, {**FACTS, "clearance": 0.4})
    assert end["kind"] == "error" and end["step"] == 0
    assert end["sensors"] == [{"sensor": 11, "reading": 1.11, "lo": 1.13, "hi": 3.0}]
    assert anatomy.column(end) == "error_first"
    later = anatomy.end_object("error", 7, {**side, "step": 7}, {**FACTS, "clearance": 0.4})
    assert anatomy.column(later) == "error_later"


def test_a_collision_outranks_the_criterion_and_an_abort_keeps_its_reason():
    hit = anatomy.end_object("episode_end", 9, SIDE, {**FACTS, "collision": True, "clearance": 0})
    assert hit["kind"] == "collision" and hit["criterion"] == "episode_end"
    stop = anatomy.end_object(
        "aborted", 5, SIDE, {**FACTS, "clearance": 0.02}, reason="collision_imminent"
    )
    assert stop["reason"] == "collision_imminent" and stop["clearance"] == 0.02
    assert anatomy.end_object("stopped", 5, SIDE, {**FACTS, "clearance": 1.0})["kind"] == "aborted"
    with pytest.raises(ValueError, match="outcome"):
        anatomy.end_object("crashed", 1, SIDE, {**FACTS, "clearance": 1.0})


def test_goal_ends_split_by_the_true_pose_and_counts_list_every_kind():
    facts = {**FACTS, "clearance": 0.5}
    ends = [
        anatomy.end_object("goal", 30, SIDE, {**facts, "inside": True, "distance": 0.02}),
        anatomy.end_object("goal", 31, SIDE, facts),
        anatomy.end_object("step_limit", 200, SIDE, facts),
    ]
    assert ends[0]["inside"] and not ends[1]["inside"]
    kinds = anatomy.count_kinds(ends)
    assert kinds == {
        "goal": 2,
        "error": 0,
        "collision": 0,
        "aborted": 0,
        "step_limit": 1,
        "episode_end": 0,
    }
    columns = anatomy.count_columns(ends)
    assert columns["goal_inside"] == 1 and columns["goal_outside"] == 1
    assert sum(columns.values()) == len(ends)
    text = anatomy.breakdown_markdown([("trial 1", ends)])
    assert "| trial 1 | 3 | 1 | 1 | 0 | 0 | 0 | 0 | 1 | 0 |" in text
    said = " ".join(anatomy.notes(ends))
    assert "t_S fired outside the goal region in 1 of 3 runs" in said
