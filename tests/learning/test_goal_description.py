"""Which sensors t_S bounds: the greedy choice of Section 5, or every sensor valid at the goal."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.learning.criteria import goal_region
from priamos.learning.learn_config import LearnConfig

# Sensor 0 faces the plate, sensor 1 the bay's side. Two earlier states, both told apart from
# the goal by the side sensor; only one by the front one.
DEMO = np.array([[0.55, 2.0], [2.0, 2.5], [0.5, 0.3]])
AT_THE_MOUTH = np.array([1.0, 0.3])  # sides already read like the goal, the plate is far


def _fires(g, y) -> bool:
    return bool(np.all((g.lo[0] <= y) & (y <= g.hi[0])))


def test_greedy_bounds_only_what_tells_the_demonstration_apart():
    g = goal_region([DEMO], resolution=0.05, accuracy=0.05)
    assert g.dims == [1] and g.indistinguishable == 0
    assert _fires(g, AT_THE_MOUTH)  # a state no demonstration showed, beside the goal


def test_valid_bounds_every_sensor_seen_at_the_goal():
    g = goal_region([DEMO], resolution=0.05, accuracy=0.05, describe="valid")
    assert g.dims == [0, 1]
    assert not _fires(g, AT_THE_MOUTH)
    assert _fires(g, DEMO[-1])


def test_an_unknown_description_is_named():
    with pytest.raises(ValueError, match="describe"):
        goal_region([DEMO], describe="all")
    with pytest.raises(ValueError, match="goal_dims"):
        LearnConfig(goal_dims="all")
