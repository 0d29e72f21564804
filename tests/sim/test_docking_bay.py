"""The dock built for the sonar against the first one: what the sensors facing the bay read at
the goal, and that both docks load."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.data.readings import MIN_VALID
from priamos.sim import sonar, suite
from priamos.sim.pose import set_pose

SIDES = (6, 18)  # straight left and right (sonar_06 at +90 degrees, sonar_18 at -90)
FRONT = (0,)


def _at_goal(bay: str, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    env = suite.load("docking", {"random": 0, "bay": bay})
    env.reset()
    goal = env.physics.site_pose("goal_region")
    set_pose(env.physics, goal[0] + offset[0], goal[1] + offset[1], goal[2])
    return sonar.read(env.physics)  # noiseless


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.05, 0.0), (-0.05, 0.0), (0.0, 0.05)])
def test_the_sensed_bay_is_visible_from_anywhere_in_the_goal(offset):
    readings = _at_goal("sensed", offset)
    # One resolution step (0.05 m) beyond the blind zone at the goal region's edges.
    for i in (*SIDES, *FRONT):
        assert readings[i] >= MIN_VALID + 0.05 - 1e-9, (i, readings[i])
    centre = _at_goal("sensed")
    np.testing.assert_allclose(centre[list(SIDES)], 0.25, atol=0.01)
    np.testing.assert_allclose(centre[list(FRONT)], 0.25, atol=0.01)


def test_the_narrow_bay_blinds_the_side_and_front_sensors():
    readings = _at_goal("narrow")
    for i in (*SIDES, *FRONT):
        assert readings[i] < MIN_VALID, (i, readings[i])


def test_the_docks_are_different_scenes_with_the_same_goal_and_start():
    sensed = suite.load("docking", {"random": 0})
    narrow = suite.load("docking", {"random": 0, "bay": "narrow"})
    assert sensed.physics.model.name2id("dock_plate", "geom") >= 0
    for site in ("goal_region", "start_region"):
        np.testing.assert_array_equal(
            sensed.physics.site_pose(site), narrow.physics.site_pose(site)
        )
    sensed.reset()
    narrow.reset()
    np.testing.assert_array_equal(
        suite.privileged(sensed)["pose"], suite.privileged(narrow)["pose"]
    )


@pytest.mark.parametrize("bad", ["wide", None, 1])
def test_an_unknown_bay_is_named(bad):
    with pytest.raises(ValueError, match="bay: expected one of"):
        suite.load("docking", {"bay": bad})
