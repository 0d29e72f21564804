"""What the two packages must agree on without importing each other."""

import numpy as np

from learning import preprocess
from priamos_mj import sonar


def test_validity_bounds_agree():
    assert preprocess.VALID_LO == sonar.MIN_VALID
    assert preprocess.VALID_HI == sonar.MAX_RANGE
    y = np.array([0.0, 0.1499, 0.15, 2.0, 4.999, 5.0, np.nan])
    np.testing.assert_array_equal(preprocess.valid(y), sonar.valid(y))


def test_default_action_weights_are_footnote_2_for_metres_and_radians():
    # |x| for translations (m), |x| / 2 with x in degrees for the rotation (rad here).
    np.testing.assert_allclose(preprocess.DEFAULT_ACTION_WEIGHTS, (1.0, 1.0, 90.0 / np.pi))
