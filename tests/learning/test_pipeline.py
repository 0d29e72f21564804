"""learn_skill: configuration checks, bad demonstrations, the report, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from priamos.learning import preprocess as pp
from priamos.learning.learn_config import LearnConfig, RBFConfig
from priamos.learning.pipeline import learn_skill, training_set

FAST = LearnConfig(rbf=RBFConfig(epochs=50))  # as the corridor skill of conftest.py


@pytest.mark.parametrize(
    ("kwargs", "shown"),
    [
        ({"min_valid": -1}, "-1"),
        ({"delta_R": 0.0}, "0.0"),
        ({"delta": 1.5}, "1.5"),
        ({"r_minus": 0.8}, "0.8"),
        ({"d": -1}, "-1"),
        ({"p": 0.5}, "0.5"),
        ({"action_weights": (0.0, 1.0, 1.0)}, "0.0"),
        ({"valid_lo": 6.0}, "6.0"),
        ({"critic_bounds": (0.3, 1.0)}, "0.3"),
        ({"action_lo": (0.0, 0.0)}, "(0.0, 0.0)"),
    ],
)
def test_config_shows_the_bad_value(kwargs, shown):
    with pytest.raises(ValueError, match=next(iter(kwargs))) as e:
        LearnConfig(**kwargs)
    assert shown in str(e.value)


def test_rbf_config_checks():
    with pytest.raises(ValueError, match=r"rbf.overlap.*1.0"):
        RBFConfig(overlap=1.0)
    with pytest.raises(ValueError, match=r"rbf.epochs"):
        RBFConfig(epochs=-3)


def test_report_counts(corridor_skill, corridor_demos):
    skill, report = corridor_skill
    assert len(report.demos) == len(corridor_demos)
    for d, (y, u) in zip(report.demos, corridor_demos, strict=True):
        assert d.samples == y.shape[0] and d.states == y.shape[0] - 1  # d = 1, p = 0
        # The corridor teacher's only null action is its final stop; it never undoes a move.
        assert d.null_dropped == int((np.abs(u[1:]).sum(axis=1) == 0).sum()) == 1
        assert d.kept == d.states - 1
    assert report.control_units == skill.control.n_units
    assert report.critic_units == skill.critic.n_units
    # Driven along x with a sideways jitter that carries 2% of the motion: kept at the default
    # delta = 0.99 (dropped components carry under 1%), dropped at the paper's lower 0.95.
    assert report.relevant_actions == [0, 1]
    at_95 = training_set(corridor_demos, config=dataclasses.replace(FAST, delta=0.95))
    assert at_95.actions == [0]
    assert set(report.goal_dims) <= set(report.sensors) <= set(report.allowed)
    text = str(report)
    assert "C_S:" in text and "r_S:" in text and "demo 0" in text


def test_training_set_by_hand():
    # Sensor 2 never echoes; 0 and 1 are valid in the goal and resolve every sample (MIN_S 2).
    near = np.array([3.0, 2.9, 2.8, 2.9, 2.7, 2.5])
    y = np.stack([near, near + 1.0, np.full(6, 5.0)], axis=1)
    u = np.array([[0.1, 0, 0], [0, 0, 0], [0.1, 0, 0], [-0.1, 0, 0], [0.2, 0, 0], [0, 0, 0]])
    data = training_set([(y, u)], config=dataclasses.replace(FAST, min_valid=2))
    # States x(t) = y(t-1), t = 1..5, with u(1..5): u(1) and u(5) are null actions; u(2), u(3)
    # are a move undone, whose mean is a null action too; only u(4) = 0.2 m is left, paired
    # with y(3), which is farther from y(T) than y(2) was: r- (0.2).
    assert data.sensors == [0, 1] and data.start_sensors == [0, 1] and data.actions == [0]
    np.testing.assert_array_equal(data.states, [[2.9, 3.9]])
    np.testing.assert_array_equal(data.control_targets, [[0.2]])
    np.testing.assert_array_equal(data.critic_targets, [0.2])
    (rep,) = data.demos
    assert (rep.states, rep.null_dropped, rep.smoothed_pairs, rep.kept) == (5, 4, 1, 1)
    # No target of C_S is a null action, whatever the demonstration.
    only_undone = u.copy()
    only_undone[4] = 0.0
    with pytest.raises(pp.NullActionsError, match="no sample is left"):
        training_set([(y, only_undone)], config=dataclasses.replace(FAST, min_valid=2))


def test_no_control_target_is_a_null_action(corridor_demos):
    data = training_set(corridor_demos, config=FAST)
    norms = pp.action_norm(data.control_targets, np.asarray(FAST.action_weights)[data.actions])
    assert (norms > FAST.delta_R).all()
    assert data.states.shape == (data.n_samples, len(data.sensors))
    assert data.critic_targets.shape == (data.n_samples,)


def test_learning_is_deterministic(corridor_demos):
    a, _ = learn_skill(corridor_demos[:3], config=FAST)
    b, _ = learn_skill(corridor_demos[:3], config=FAST)
    x = np.random.default_rng(0).uniform(0.2, 4, (20, a.control.n_inputs))
    with torch.no_grad():
        assert torch.equal(a.control(x), b.control(x))
        assert torch.equal(a.critic(x), b.critic(x))


def test_allowed_sensors_are_respected(corridor_demos):
    skill, report = learn_skill(corridor_demos[:3], allowed=range(12), config=FAST)
    assert set(skill.sensors) <= set(range(12)) and report.allowed == list(range(12))


def test_bad_demonstrations_are_named(corridor_demos):
    y, u = corridor_demos[0]
    with pytest.raises(ValueError, match="at least one demonstration"):
        learn_skill([])
    with pytest.raises(ValueError, match=r"second.*at least 2 sample"):
        learn_skill([(y, u), (y[:1], u[:1])], names=["first", "second"], config=FAST)
    with pytest.raises(ValueError, match=r"demo 1: expected 24 sensors.*got 23"):
        learn_skill([(y, u), (y[:, :23], u)], config=FAST)
    nan = y.copy()
    nan[3, 4] = np.nan
    with pytest.raises(ValueError, match=r"demo 0 readings.*non-finite"):
        learn_skill([(nan, u)], config=FAST)
    still = u.copy()
    still[:] = 0.0
    still[0, 0] = 0.01
    with pytest.raises(pp.NullActionsError, match=r"demo 1:.*delta_R"):
        learn_skill([(y, u), (y, still)], config=FAST)
    with pytest.raises(pp.UnresolvableSamplesError, match="what would help"):
        learn_skill([(y, u)], config=dataclasses.replace(FAST, min_valid=20))


def test_error_margin_is_the_resolution_plus_the_longest_demonstrated_step(corridor_demos):
    from priamos.learning.pipeline import LearnConfig, learn_skill, training_set

    cfg = LearnConfig(rbf=RBFConfig(epochs=5))
    data = training_set(corridor_demos, config=cfg)
    longest = max(float(np.linalg.norm(u[:, :2], axis=1).max()) for _, u in corridor_demos)
    assert data.translation == pytest.approx(longest)
    skill, _ = learn_skill(corridor_demos, config=cfg)
    margin = skill.info["criteria"]["error_margin"]
    assert margin == pytest.approx(cfg.sensor_resolution + longest)
    known = skill.error.labels.index(None)
    seen = np.concatenate(data.percepts)
    np.testing.assert_allclose(skill.error.lo[known], seen.min(axis=0) - margin)
    fixed, _ = learn_skill(
        corridor_demos, config=LearnConfig(rbf=RBFConfig(epochs=5), error_margin=0.1)
    )
    np.testing.assert_allclose(fixed.error.hi[known], seen.max(axis=0) + 0.1)
    assert skill.info["criteria"]["goal_half_width"] == pytest.approx(0.05 + 0.1)  # no task
    with pytest.raises(ValueError, match="error_margin"):
        LearnConfig(error_margin=-1.0)


def test_lost_echoes_read_as_the_farthest_demonstrated_reading(corridor_demos, tmp_path):
    from priamos.learning.skill import Skill

    cfg = LearnConfig(rbf=RBFConfig(epochs=5), lost_echo="farthest")
    raw, _ = learn_skill(corridor_demos, config=LearnConfig(rbf=RBFConfig(epochs=5)))
    skill, _ = learn_skill(corridor_demos, config=cfg)
    assert raw.echo_cap is None and skill.sensors == raw.sensors
    ys = np.concatenate([y[:, skill.sensors] for y, _ in corridor_demos])
    valid = (ys >= pp.VALID_LO) & (ys < pp.VALID_HI)
    for i in range(len(skill.sensors)):
        want = ys[valid[:, i], i].max() if valid[:, i].any() else pp.VALID_HI
        assert skill.echo_cap[i] == want
    y = corridor_demos[0][0][0].copy()
    y[skill.sensors[0]] = pp.VALID_HI  # a lost echo
    assert skill.perception(y)[0] == skill.echo_cap[0]
    assert raw.perception(y)[0] == pp.VALID_HI
    # No state the networks learn from holds a lost echo on a sensor that ever read a wall;
    # the raw training set does.
    measured = skill.echo_cap < pp.VALID_HI  # cfg.p = 0: one state column per sensor
    states = training_set(corridor_demos, config=cfg).states
    assert not (states[:, measured] >= pp.VALID_HI).any()
    raw_states = training_set(corridor_demos, config=LearnConfig(rbf=RBFConfig(epochs=5))).states
    assert (raw_states[:, measured] >= pp.VALID_HI).any()
    path = skill.save(tmp_path / "s.safetensors")
    np.testing.assert_array_equal(Skill.load(path).echo_cap, skill.echo_cap)
    with pytest.raises(ValueError, match="lost_echo"):
        LearnConfig(lost_echo="missing")
