"""What the two packages must agree on without importing each other."""

import numpy as np

from priamos.learning import preprocess
from priamos.sim import sonar


def test_validity_bounds_agree():
    assert preprocess.VALID_LO == sonar.MIN_VALID
    assert preprocess.VALID_HI == sonar.MAX_RANGE
    y = np.array([0.0, 0.1499, 0.15, 2.0, 4.999, 5.0, np.nan])
    np.testing.assert_array_equal(preprocess.valid(y), sonar.valid(y))


def test_default_action_weights_are_footnote_2_in_centimetres_and_degrees():
    # Footnote 2 read with translations in cm: a 1 cm step weighs as much as a 2 degree turn,
    # for actions in the suite's units (m, m, rad).
    one_cm = preprocess.action_norm(np.array([[0.01, 0.0, 0.0], [0.0, 0.01, 0.0]]))
    two_degrees = preprocess.action_norm(np.array([[0.0, 0.0, np.radians(2.0)]]))
    np.testing.assert_allclose(one_cm, [1.0, 1.0])
    np.testing.assert_allclose(two_degrees, [1.0])
