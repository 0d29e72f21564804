"""e_S's margin from the demonstrations' own one-sample changes of each sensor."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.learning.criteria import encountered_interval, error_margin, reading_changes
from priamos.learning.learn_config import LearnConfig
from priamos.learning.training_set import training_set


def test_reading_changes_take_the_largest_valid_step_per_sensor():
    a = np.array([[1.0, 2.0, 5.0], [1.2, 2.1, 5.0], [1.1, 2.6, 0.5]])
    b = np.array([[3.0, 1.0, 0.1], [3.05, 1.0, 0.4]])
    # Sensor 2: 5.0 is a lost echo (not valid) and 0.1 lies in the blind zone: no valid pair.
    np.testing.assert_allclose(reading_changes([a, b], 0.15, 5.0), [0.2, 0.5, 0.0])


def test_a_margin_per_sensor_widens_each_dimension_by_its_own():
    lo, hi = encountered_interval(np.array([[1.0, 2.0], [1.5, 2.5]]), np.array([0.1, 0.3]))
    np.testing.assert_allclose(lo, [0.9, 1.7])
    np.testing.assert_allclose(hi, [1.6, 2.8])
    with pytest.raises(ValueError, match="margin"):
        encountered_interval(np.ones((2, 2)), np.array([0.1, 0.0]))
    with pytest.raises(ValueError, match="one value or 2"):
        encountered_interval(np.ones((2, 2)), np.array([0.1, 0.1, 0.1]))


def test_readings_margin_is_resolution_plus_each_sensors_change(corridor_demos):
    by_translation = training_set(corridor_demos, config=LearnConfig())
    by_readings = training_set(corridor_demos, config=LearnConfig(margin_from="readings"))
    cfg = LearnConfig(margin_from="readings")
    margin = error_margin(by_readings, cfg)
    expected = cfg.sensor_resolution + reading_changes(
        by_readings.percepts, cfg.valid_lo, cfg.valid_hi
    )
    np.testing.assert_allclose(margin, expected)
    assert margin.shape == (len(by_readings.sensors),)
    assert np.ndim(error_margin(by_translation, LearnConfig())) == 0
    # A fixed margin overrides either rule.
    assert error_margin(by_readings, LearnConfig(margin_from="readings", error_margin=0.2)) == 0.2


def test_an_unknown_margin_rule_is_named():
    with pytest.raises(ValueError, match="margin_from"):
        LearnConfig(margin_from="walls")
