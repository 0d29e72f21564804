"""The simulation's half of the failure anatomy: clearance and goal facts from the true pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from priamos import get_pose, set_pose
from priamos.sim import suite
from priamos.sim.run_end import clearance, end_facts, polygon_distance


def test_polygon_distance_by_hand():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert polygon_distance(square, square + np.array([3.0, 0.0])) == pytest.approx(2.0)
    assert polygon_distance(square, square + np.array([0.5, 0.5])) == 0.0  # overlapping
    assert polygon_distance(square, square + np.array([2.0, 2.0])) == pytest.approx(math.sqrt(2.0))


def test_clearance_to_the_corridor_wall_by_hand():
    env = suite.load("corner_t", {"random": 0})
    env.reset()
    physics = env.physics
    # The corridor's west wall's inner face lies at x = -0.9; the hull is 0.7 m x 0.6 m.
    set_pose(physics, 0.0, 2.0, math.pi / 2)  # facing north: 0.3 m either side
    assert clearance(physics) == pytest.approx(0.6, abs=1e-6)
    set_pose(physics, -0.4, 2.0, 0.0)  # facing east: 0.35 m to the west of the centre
    assert clearance(physics) == pytest.approx(0.15, abs=1e-6)
    set_pose(physics, -0.7, 2.0, 0.0)  # the hull reaches into the wall
    assert clearance(physics) == 0.0


def test_end_facts_in_and_out_of_the_goal():
    env = suite.load("docking", {"random": 0, "end_at_goal": False})
    env.reset()
    goal = suite.privileged(env)["goal"]
    set_pose(env.physics, goal[0], goal[1], goal[2])
    facts = end_facts(env)
    assert facts["inside"] and facts["distance"] == pytest.approx(0.0, abs=1e-9)
    assert facts["heading_error"] == pytest.approx(0.0, abs=1e-6) and not facts["collision"]
    set_pose(env.physics, goal[0] + 0.08, goal[1], goal[2] + math.radians(3.0))
    facts = end_facts(env)
    assert not facts["inside"] and facts["distance"] == pytest.approx(0.08, abs=1e-9)
    assert facts["heading_error"] == pytest.approx(3.0, abs=1e-6)
    assert np.allclose(get_pose(env.physics)[:2], [goal[0] + 0.08, goal[1]])
