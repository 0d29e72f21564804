"""The skill's half of the failure anatomy, on hand-made cases and a real corridor run."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from _corridor import Corridor

from priamos.learning import skill_anatomy as anatomy
from priamos.learning.apply import ERROR, apply_skill
from priamos.learning.regions import ERROR as ERROR_LABEL


def test_error_at_step_zero_names_the_sensor_its_reading_and_the_bound(corridor_skill):
    skill, _ = corridor_skill
    # Against the back wall: the rear sensors read less than in any demonstration.
    rec = apply_skill(skill, Corridor(seed=1, start=(0.2, 0.21)), max_steps=40)
    assert rec.outcome == ERROR and rec.steps == 0
    cause = anatomy.error_cause(skill, rec.readings[-1])
    assert cause["region"] is None and cause["sensors"]
    known = skill.error.labels.index(None)
    lo, hi = skill.error.lo[known], skill.error.hi[known]
    y = rec.readings[-1]
    for s in cause["sensors"]:
        i = skill.sensors.index(s["sensor"])
        assert s["reading"] == y[s["sensor"]]
        assert (s["lo"], s["hi"]) == (lo[i], hi[i])
        assert s["reading"] < s["lo"] or s["reading"] > s["hi"]
    # Every selected sensor outside the interval is listed, and none inside it.
    p = skill.perception(y)
    outside = {skill.sensors[i] for i in np.flatnonzero((p < lo) | (p > hi))}
    assert {s["sensor"] for s in cause["sensors"]} == outside
    side = anatomy.skill_side(skill, rec.outcome, y, rec.states, 0)
    assert side["step"] == 0 and side["sensors"] == cause["sensors"]


def test_error_region_that_fired_is_named_and_a_known_state_names_nothing(corridor_skill):
    skill = copy.deepcopy(corridor_skill[0])
    rec = apply_skill(skill, Corridor(seed=3), max_steps=3)
    y = rec.readings[0]
    assert anatomy.error_cause(skill, y) == {"region": None, "sensors": []}  # e_S silent
    p = skill.perception(y)
    skill.error.insert(p - 0.01, p + 0.01, ERROR_LABEL)  # rule 1: "this is an error state"
    assert skill.in_error(y)
    assert anatomy.error_cause(skill, y) == {"region": 0, "sensors": []}


def test_novel_steps_count_states_where_every_activation_is_below_r_min():
    from priamos.learning.apply import ApplicationRecord

    activations = np.array([[0.9, 0.1], [0.4, 0.3], [0.49, 0.0], [0.5, 0.2], [0.1, 0.05]])
    rec = ApplicationRecord(
        np.zeros((6, 1)), np.zeros((5, 1)), np.zeros((5, 3)), activations, np.zeros(5)
    )
    assert int(rec.novel(0.5).sum()) == 3
    empty = ApplicationRecord(
        np.zeros((1, 1)), np.zeros((0, 1)), np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(0)
    )
    assert int(empty.novel(0.5).sum()) == 0


def test_known_distance_and_its_lost_echo_share_by_hand():
    centers = np.array([[1.0, 1.0], [3.0, 5.0]])
    # State 0: nearest centre 0, distance 0.5, no lost echo. State 1: nearest centre 1 (squared
    # distance 0.5^2 + 1^2 = 1.25 against 11.25), whose second reading is a lost echo (5.0):
    # 1 of the 1.25 comes from it.
    states = np.array([[1.0, 1.5], [2.5, 4.0]])
    d = anatomy.known_distance(centers, states)
    assert d["median"] == pytest.approx(np.median([0.5, np.sqrt(1.25)]))
    assert d["lost_echo_share"] == pytest.approx(np.median([0.0, 1.0 / 1.25]))
    assert anatomy.known_distance(centers, np.zeros((0, 2))) == {
        "median": None,
        "lost_echo_share": None,
    }
