"""Preprocessing steps on small examples worked out by hand, edge cases and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from priamos.learning import criteria
from priamos.learning import preprocess as pp

OK, NO = 1.0, 5.0  # a valid reading, a lost echo


def rows(*valid_sets: set[int], n: int = 5) -> np.ndarray:
    """Readings whose valid sensors are the given sets, one row per sample."""
    y = np.full((len(valid_sets), n), NO)
    for t, s in enumerate(valid_sets):
        y[t, sorted(s)] = OK
    return y


# ---------------------------------------------------------------------------------------------
# input checks


@pytest.mark.parametrize(
    ("readings", "actions", "match"),
    [
        (np.zeros((0, 24)), np.zeros((0, 3)), "at least 2 sample"),
        (np.ones((1, 24)), np.zeros((1, 3)), "at least 2 sample"),
        (np.ones(24), np.zeros((1, 3)), "2-D array"),
        (np.ones((3, 24)), np.zeros((4, 3)), "one row per sample"),
        (np.ones((3, 0)), np.zeros((3, 3)), "at least one sensor"),
        (np.array([[1.0, np.nan]] * 3), np.zeros((3, 3)), "non-finite.*sample 0, sensor 1"),
        (np.ones((3, 2)), np.array([[0, np.inf, 0]] * 3), "finite actions"),
        (-np.ones((3, 2)), np.zeros((3, 3)), ">= 0"),
    ],
)
def test_check_demonstration_rejects_bad_input(readings, actions, match):
    with pytest.raises(ValueError, match=match) as e:
        pp.check_demonstration(readings, actions, name="corner_03")
    assert "corner_03" in str(e.value)


# ---------------------------------------------------------------------------------------------
# states


def test_make_states_pairs_action_with_reading_d_earlier():
    y = np.arange(4.0)[:, None]
    states, t = pp.make_states(y, d=1, p=0)
    assert t.tolist() == [1, 2, 3]
    assert states[:, 0].tolist() == [0.0, 1.0, 2.0]  # u(t) goes with y(t-1)


def test_make_states_history_newest_first():
    y = np.array([[0.0, 10.0], [1.0, 11.0], [2.0, 12.0], [3.0, 13.0]])
    states, t = pp.make_states(y, d=1, p=1)
    assert t.tolist() == [2, 3]
    assert states.tolist() == [[1.0, 11.0, 0.0, 10.0], [2.0, 12.0, 1.0, 11.0]]


def test_make_states_d0_is_identity_and_too_short_is_an_error():
    y = np.arange(6.0).reshape(3, 2)
    states, t = pp.make_states(y, d=0, p=0)
    assert np.array_equal(states, y) and t.tolist() == [0, 1, 2]
    with pytest.raises(ValueError, match="at least 4 sample"):
        pp.make_states(y, d=2, p=1)
    with pytest.raises(ValueError, match="d: expected"):
        pp.make_states(y, d=-1)


def test_state_from_history_repeats_oldest_at_start():
    h = [np.array([1.0, 2.0])]
    assert pp.state_from_history(h, p=2, d=0).tolist() == [1, 2, 1, 2, 1, 2]
    h.append(np.array([3.0, 4.0]))
    assert pp.state_from_history(h, p=1, d=0).tolist() == [3, 4, 1, 2]
    # d = 1: at t = 1 the state is y(0), as it was in learning (y(t-d)).
    assert pp.state_from_history(h, p=0, d=1).tolist() == [1, 2]
    h.append(np.array([5.0, 6.0]))
    assert pp.state_from_history(h, p=1, d=1).tolist() == [3, 4, 1, 2]
    with pytest.raises(ValueError, match="d: expected"):
        pp.state_from_history(h, p=0, d=-1)


@given(
    hnp.arrays(
        np.float64, st.tuples(st.integers(4, 12), st.integers(1, 4)), elements=st.floats(0, 5)
    ),
    st.integers(0, 2),
    st.integers(0, 1),
)
def test_application_state_is_the_learning_state(y, d, p):
    # Whatever the run's length, x(t) at application equals make_states' x(t) for t >= d + p.
    states, t = pp.make_states(y, d, p)
    for k, tk in enumerate(t):
        assert np.array_equal(pp.state_from_history(list(y[: tk + 1]), p, d), states[k])


@given(
    hnp.arrays(
        np.float64, st.tuples(st.integers(4, 12), st.integers(1, 4)), elements=st.floats(0, 5)
    ),
    st.integers(0, 2),
    st.integers(0, 1),
)
def test_make_states_rows_are_delayed_readings(y, d, p):
    states, t = pp.make_states(y, d, p)
    n = y.shape[1]
    for k, tk in enumerate(t):
        for j in range(p + 1):
            assert np.array_equal(states[k, j * n : (j + 1) * n], y[tk - d - j])


# ---------------------------------------------------------------------------------------------
# relevant actions


def test_action_norms_footnote_2():
    # Translations in cm, rotations as half their degrees: 10 cm, 20 cm, 1 degree.
    u = np.array([[0.1, -0.2, math.radians(1.0)]])
    assert np.allclose(pp.action_norms(u), [[10.0, 20.0, 0.5]])


def test_relevant_actions_by_hand():
    u = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]])
    w = (1.0, 1.0, 1.0)
    assert np.allclose(pp.action_contributions(u, w), [2 / 3, 1 / 3, 0])
    assert pp.relevant_actions(u, w, 0.6) == [0]
    assert pp.relevant_actions(u, w, 0.9) == [0, 1]
    assert pp.relevant_actions(u, w, 1.0) == [0, 1]  # K_2 = 0 never counts


def test_relevant_actions_weights_rotation_as_half_degrees():
    # 10 cm of translation and 20 degrees of rotation contribute equally.
    u = np.array([[0.1, 0, 0], [0, 0, math.radians(20.0)]])
    assert np.allclose(pp.action_contributions(u), [0.5, 0, 0.5])
    assert pp.relevant_actions(u, delta=0.95) == [0, 2]


def test_relevant_actions_errors():
    with pytest.raises(pp.NullActionsError, match="every action is zero"):
        pp.relevant_actions(np.zeros((4, 3)), delta=0.9)
    with pytest.raises(ValueError, match="delta"):
        pp.relevant_actions(np.ones((4, 3)), delta=1.5)
    with pytest.raises(ValueError, match="one weight per action"):
        pp.relevant_actions(np.ones((4, 3)), weights=(1, 1), delta=0.9)


@given(
    hnp.arrays(np.float64, st.tuples(st.integers(1, 8), st.just(3)), elements=st.floats(-1, 1)),
    st.floats(0.05, 1.0),
)
def test_relevant_actions_is_the_smallest_set_reaching_delta(u, delta):
    K = pp.action_contributions(u, (1, 1, 1)) if np.abs(u).sum() > 0 else None
    if K is None:
        return
    U = pp.relevant_actions(u, (1, 1, 1), delta)
    assert K[U].sum() >= delta - 1e-9 or np.isclose(K[U].sum(), K[K > 0].sum())
    # Minimal: dropping the least contributing chosen component falls short.
    if len(U) > 1:
        assert K[U].sum() - K[U].min() < delta + 1e-9


# ---------------------------------------------------------------------------------------------
# relevant sensors (Figure 4)


def test_valid_bounds_and_nan():
    y = np.array([0.1, 0.15, 4.99, 5.0, np.nan])
    assert pp.valid(y).tolist() == [False, True, True, False, False]


def test_select_sensors_by_hand():
    y = rows({0, 2, 3}, {1, 3, 4}, {0, 1})  # y(T) valid at {0, 1}
    # Both early samples see only one of R = {0, 1}; sensor 3 is valid in both.
    assert pp.select_sensors(y, None, min_valid=2) == [0, 1, 3]
    # Without 3: 2 and 4 tie for t=0 (lowest index wins), then 4 resolves t=1.
    assert pp.select_sensors(y, [0, 1, 2, 4], min_valid=2) == [0, 1, 2, 4]
    assert pp.select_sensors(y, None, min_valid=1) == [0, 1]


def test_select_sensors_start_set_is_only_allowed_sensors():
    y = rows({0, 1, 2}, {0, 1, 2})
    assert pp.select_sensors(y, [1, 2], min_valid=2) == [1, 2]


def test_unresolvable_sample_says_what_would_help():
    y = rows({0}, {0, 1})
    with pytest.raises(pp.UnresolvableSamplesError) as e:
        pp.select_sensors(y, None, min_valid=2)
    assert isinstance(e.value, ValueError)
    assert e.value.unresolved == [0] and e.value.suggested_min_valid == 1
    msg = str(e.value)
    assert "1 sample(s)" in msg and "lower min_valid (MIN_S) to 1" in msg
    assert "another demonstration" in msg


def test_sample_no_sensor_resolves():
    y = rows(set(), {0, 1})
    with pytest.raises(pp.UnresolvableSamplesError) as e:
        pp.select_sensors(y, None, min_valid=1)
    assert "lower min_valid" not in str(e.value) and "another demonstration" in str(e.value)


def test_unresolvable_because_of_disallowed_sensor():
    y = rows({0, 3}, {0, 1})
    with pytest.raises(pp.UnresolvableSamplesError, match=r"allow more sensors .*\[3\]"):
        pp.select_sensors(y, [0, 1, 2], min_valid=2)


def test_select_sensors_bad_input():
    with pytest.raises(ValueError, match="allowed"):
        pp.select_sensors(rows({0}, {0}), [7], min_valid=1)
    with pytest.raises(ValueError, match="non-finite"):
        pp.select_sensors(np.array([[np.nan, 1.0]]), None, min_valid=1)
    with pytest.raises(ValueError, match="at least 1 sample"):
        pp.select_sensors(np.zeros((0, 4)), None, min_valid=1)


def test_select_sensors_combined_uses_every_goal():
    # No sensor is valid in both goals: the start set falls back to those valid in most goals
    # (here each of 0..3 in one of two), and every sample is resolved by the one set.
    a = rows({0, 2}, {0, 1})
    b = rows({2, 3}, {2, 3})
    assert pp.start_set([a, b], range(4)) == [0, 1, 2, 3]
    assert pp.select_sensors_combined([a, b], None, min_valid=2) == [0, 1, 2, 3]


def test_start_set_is_the_goal_as_it_reliably_looks():
    # Sensor 1 is valid in every final state, 0 and 2 in two of three, 3 in one.
    a = rows({0, 2}, {0, 1, 2})
    b = rows({0, 2}, {0, 1, 3})
    c = rows({0, 2}, {1, 2})
    assert pp.start_set([a, b, c], range(4)) == [1]
    assert pp.start_set([a, b, c], [0, 2, 3]) == [0, 2]  # 1 not allowed: the most common
    # From {1}: sensors 0 and 2 are each valid in 5 unresolved samples (0 wins the tie), then 2
    # resolves the 4 left. The union start {0, 1, 2, 3} would have taken sensor 3 as well.
    assert pp.select_sensors_combined([a, b, c], None, min_valid=2) == [0, 1, 2]


@settings(max_examples=60)
@given(
    hnp.arrays(np.bool_, st.tuples(st.integers(1, 10), st.integers(1, 8))),
    st.integers(0, 4),
)
def test_select_sensors_resolves_every_sample_or_raises(V, min_valid):
    y = np.where(V, OK, NO)
    try:
        R = pp.select_sensors(y, None, min_valid)
    except pp.UnresolvableSamplesError as e:
        assert e.unresolved
        # The suggestion is exact: with it every sample resolves.
        pp.select_sensors(y, None, e.suggested_min_valid)
        return
    assert set(np.flatnonzero(V[-1])) <= set(R)
    assert (V[:, R].sum(axis=1) >= min_valid).all()


# ---------------------------------------------------------------------------------------------
# incorrect actions (Section 4.3)


def test_remove_null_actions_by_hand():
    # In the norm: 0.4 mm = 0.04, 1 cm = 1, 0.002 rad = 0.0573; delta_R = 0.05 keeps the last two.
    u = np.array([[0.0004, 0, 0], [0.01, 0, 0], [0, 0, 0.002]])
    assert pp.remove_null_actions(u, 0.05).tolist() == [False, True, True]
    assert pp.remove_null_actions(u, 0.05, components=[0]).tolist() == [False, True, False]


def test_every_action_below_delta_r():
    u = np.full((5, 3), 0.0001)  # 0.1 mm and 0.0001 rad: 0.0129 in the norm
    with pytest.raises(pp.NullActionsError, match=r"all 5 actions .* lower delta_R"):
        pp.remove_null_actions(u, 0.05)
    with pytest.raises(ValueError, match="delta_R"):
        pp.remove_null_actions(u, 0.0)


def test_smooth_opposed_pair():
    u = np.array([[0.2, 0.1], [-0.1, -0.05], [0.3, 0.3]])
    s, pairs = pp.smooth_corrections(u, epsilon=0.25)
    assert pairs == [0]
    assert np.allclose(s, [[0.05, 0.025], [0.05, 0.025], [0.3, 0.3]])
    assert np.array_equal(u[2], s[2])


@pytest.mark.parametrize(
    ("u", "opposed"),
    [
        ([[0.2, 0.1], [-0.1, 0.05]], False),  # ratios -2 and +2: not one alpha
        ([[0.2], [0.1]], False),  # alpha = 2 > 0: same direction
        ([[0.2, 0.0], [-0.1, 0.0]], True),  # a component zero in both fits any alpha
        ([[0.2, 0.1], [-0.1, 0.0]], False),  # zero in one only: not proportional
        ([[0.2, 0.1], [-0.1, -0.06]], True),  # ratios -2 and -1.67 within epsilon
        ([[0.2, 0.1], [-0.1, -0.2]], False),  # ratios -2 and -0.5
    ],
)
def test_is_opposed_cases(u, opposed):
    assert pp.is_opposed(np.array(u[0]), np.array(u[1]), epsilon=0.25)[0] is opposed


def test_smooth_chain_is_taken_pairwise():
    s, pairs = pp.smooth_corrections(np.array([[1.0], [-1.0], [1.0], [-1.0], [1.0]]))
    assert pairs == [0, 2]
    assert s[:, 0].tolist() == [0, 0, 0, 0, 1]


@given(
    hnp.arrays(
        np.float64, st.tuples(st.integers(0, 10), st.integers(1, 3)), elements=st.floats(-1, 1)
    )
)
def test_smoothing_keeps_the_summed_motion(u):
    s, _ = pp.smooth_corrections(u, epsilon=0.5)
    assert np.allclose(s.sum(axis=0), u.sum(axis=0))


# ---------------------------------------------------------------------------------------------
# initial rewards (Section 4.4)


def test_initial_rewards_by_hand():
    y = np.array([[3.0], [2.0], [2.5], [1.0], [0.5]])
    assert pp.initial_rewards(y).tolist() == [0.2, 0.7, 0.2, 0.7, 0.7]
    assert pp.initial_rewards(y, r_plus=1.0, r_minus=-1.0).tolist() == [-1, 1, -1, 1, 1]


def test_initial_rewards_ignore_lost_echoes():
    # Sensor 1 loses its echo (5.0) at t = 1 and 3: left in, it would decide the label alone
    # (t = 1 would look farther, t = 2 closer). Over the sensors valid in y(T), y(t), y(t-1),
    # sensor 0 alone decides wherever sensor 1 was lost in y(t) or y(t-1).
    y = np.array([[3.0, 2.0], [2.0, 5.0], [2.5, 1.6], [1.0, 5.0], [0.5, 1.0]])
    assert pp.initial_rewards(y).tolist() == [0.2, 0.7, 0.2, 0.7, 0.7]
    # With the old, all-sensor distance sample 1 would be r- (||(1.5, 4.0)|| > ||(2.5, 1.0)||).
    # No sensor valid in y(T), y(t) and y(t-1): nothing says the robot came closer.
    lost = np.array([[1.0, 5.0], [0.8, 5.0], [0.5, 5.0], [5.0, 1.0]])
    assert pp.initial_rewards(lost).tolist() == [0.2, 0.2, 0.2, 0.2]
    # Blind zone: a reading under valid_lo counts as invalid too, and the bounds are arguments.
    blind = np.array([[2.0], [1.0], [0.1]])
    assert pp.initial_rewards(blind).tolist() == [0.2, 0.2, 0.2]
    assert pp.initial_rewards(blind, lo=0.05).tolist() == [0.2, 0.7, 0.7]


def test_initial_rewards_one_sample_and_nan():
    assert pp.initial_rewards(np.ones((1, 3))).tolist() == [0.2]
    with pytest.raises(ValueError, match="non-finite"):
        pp.initial_rewards(np.array([[1.0], [np.nan]]))


@given(
    hnp.arrays(
        np.float64, st.tuples(st.integers(1, 10), st.integers(1, 4)), elements=st.floats(0, 5)
    )
)
def test_initial_rewards_two_values(y):
    r = pp.initial_rewards(y)
    assert r.shape == (y.shape[0],) and set(r.tolist()) <= {0.7, 0.2}
    assert r[0] == 0.2


# ---------------------------------------------------------------------------------------------
# e_S and t_S


def test_encountered_interval():
    lo, hi = criteria.encountered_interval(np.array([[1.0, 2.0], [3.0, 0.0]]), margin=0.1)
    assert np.allclose(lo, [0.9, -0.1]) and np.allclose(hi, [3.1, 2.1])
    with pytest.raises(ValueError, match="margin"):
        criteria.encountered_interval(np.ones((2, 2)), margin=0)


def test_goal_region_one_dimension_suffices():
    y = np.array([[3.0, 1.0], [2.0, 1.0], [1.0, 1.05]])
    g = criteria.goal_region([y], resolution=0.05, accuracy=0.1)
    assert g.dims == [0] and g.indistinguishable == 0
    assert np.allclose(g.lo, [[0.85, -np.inf]]) and np.allclose(g.hi, [[1.15, np.inf]])


def test_goal_region_greedy_adds_dimensions():
    y = np.array([[1.0, 3.0], [3.0, 1.0], [1.0, 1.0]])
    assert criteria.goal_region([y]).dims == [0, 1]


def test_goal_region_prefers_sensors_valid_at_goal_and_counts_lookalikes():
    # Sensor 1 (lost echo at the goal) would separate everything; sensor 0 separates t=0 only.
    y = np.array([[3.0, 1.0], [1.05, 1.0], [1.0, 5.0]])
    g = criteria.goal_region([y])
    assert g.dims == [0, 1]
    y2 = np.array([[3.0, 1.0], [1.05, 1.0], [1.0, 1.0]])
    g2 = criteria.goal_region([y2])
    assert g2.dims == [0] and g2.indistinguishable == 1


def test_goal_region_several_demonstrations_box():
    a = np.array([[3.0], [1.0]])
    b = np.array([[2.5], [1.2]])
    g = criteria.goal_region([a, b], resolution=0.0, accuracy=0.1, shape="box")
    assert np.allclose([g.lo[0, 0], g.hi[0, 0]], [0.9, 1.3])


def test_goal_region_one_cube_per_demonstrated_goal():
    # Goals at 1.0 and 2.0; demonstration a passes 1.5 on its way: between the goals, so the
    # box [0.9, 2.1] would call it a goal; the cubes [0.9, 1.1] and [1.9, 2.1] do not.
    a = np.array([[3.0, 1.0], [1.5, 1.0], [1.0, 1.0]])
    b = np.array([[3.0, 1.0], [2.0, 1.0]])
    cubes = criteria.goal_region([a, b], resolution=0.0, accuracy=0.1)
    np.testing.assert_allclose(cubes.lo[:, 0], [0.9, 1.9])
    np.testing.assert_allclose(cubes.hi[:, 0], [1.1, 2.1])
    assert cubes.dims == [0] and cubes.indistinguishable == 0
    box = criteria.goal_region([a, b], resolution=0.0, accuracy=0.1, shape="box")
    assert box.indistinguishable == 1  # y = 1.5 lies in the box on every dimension
    with pytest.raises(ValueError, match="shape"):
        criteria.goal_region([a, b], shape="ball")
