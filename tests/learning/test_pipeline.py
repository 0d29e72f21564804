"""learn_skill: configuration checks, bad demonstrations, the report, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from conftest import FAST

from learning import preprocess as pp
from learning.pipeline import LearnConfig, RBFConfig, learn_skill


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
    for d, (y, _) in zip(report.demos, corridor_demos, strict=True):
        assert d.samples == y.shape[0] and d.states == y.shape[0] - 1
        assert d.kept == d.states - d.null_dropped
    assert report.kept == sum(d.kept for d in report.demos)
    assert report.control_units == skill.control.n_units >= 1
    assert report.critic_units == skill.critic.n_units >= 1
    assert report.relevant_actions[0] == 0  # the corridor is driven along x
    assert set(report.goal_dims) <= set(report.sensors) <= set(report.allowed)
    text = str(report)
    assert "C_S:" in text and "r_S:" in text and "demo 0" in text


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
