"""A skill's functions on many states at once (`SkillBatch`): each the one-state method's
result, bit for bit, on learned skills, refined regions and random states."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from priamos.learning.learn_config import LearnConfig, RBFConfig
from priamos.learning.pipeline import learn_skill
from priamos.learning.regions import ERROR, GOAL
from priamos.learning.skill_batch import SkillBatch


def _states(skill, rng: np.random.Generator, n: int) -> np.ndarray:
    """States around the skill's centres (near ones, where the softmax weighs several units,
    and far ones, where every activation underflows)."""
    centers = skill.control.centers.detach().numpy()
    picks = centers[rng.integers(0, len(centers), n)]
    spread = rng.choice([1e-3, 0.05, 0.5, 5.0], size=(n, 1))
    return picks + spread * rng.normal(size=picks.shape)


def _assert_batch_is_one_by_one(skill, readings: np.ndarray, states: np.ndarray) -> None:
    batch = SkillBatch(skill)
    percepts = batch.perceptions(readings)
    for row, y in zip(percepts, readings, strict=True):
        np.testing.assert_array_equal(row, skill.perception(y))
    assert batch.at_goal(percepts) == [skill.at_goal(y) for y in readings]
    assert batch.in_error(percepts) == [skill.in_error(y) for y in readings]
    actions, activations, values = batch.step(states)
    for k, x in enumerate(states):
        assert actions[k].tobytes() == skill.act(x).tobytes()
        assert activations[k].tobytes() == skill.activations(x).tobytes()
        assert values[k] == skill.evaluate(x)


def test_the_batch_is_each_state_alone(corridor_skill, corridor_demos):
    skill, _ = corridor_skill
    rng = np.random.default_rng(0)
    readings = np.concatenate([y for y, _ in corridor_demos])
    for size in (1, 2, 7, 40):
        pick = readings[rng.integers(0, len(readings), size)]
        _assert_batch_is_one_by_one(skill, pick, _states(skill, rng, size))


def test_refined_regions_and_capped_echoes_decide_as_alone(corridor_demos):
    # Lost echoes capped (`lost_echo="farthest"`), p = 1 (two readings a state), and regions
    # that refinement inserts over the initial ones, goal and error and unlabelled.
    cfg = LearnConfig(rbf=RBFConfig(epochs=5), lost_echo="farthest", p=1)
    skill, _ = learn_skill(corridor_demos, config=cfg)
    assert skill.echo_cap is not None and skill.p == 1
    rng = np.random.default_rng(1)
    readings = np.concatenate([y for y, _ in corridor_demos])
    percepts = np.stack([skill.perception(y) for y in readings])
    for label in (GOAL, None, ERROR):
        centre = percepts[rng.integers(0, len(percepts))]
        skill.goal.insert(centre - 0.2, centre + 0.2, label)
        skill.error.insert(centre - 0.1, centre + 0.1, label)
    pick = readings[rng.integers(0, len(readings), 60)]
    pick[:5] = 5.0  # every echo lost
    states = _states(skill, rng, 60)
    _assert_batch_is_one_by_one(skill, pick, states)
    goals = SkillBatch(skill).at_goal(SkillBatch(skill).perceptions(pick))
    assert 0 < sum(goals) < len(goals)  # both answers were asked


def test_bad_readings_and_states_are_refused_as_alone(corridor_skill):
    skill, _ = corridor_skill
    batch = SkillBatch(skill)
    readings = np.full((3, skill.n_sensors), 1.0)
    readings[1, 4] = np.nan
    with pytest.raises(ValueError, match="finite"):
        batch.perceptions(readings)
    with pytest.raises(ValueError, match="expected 24 values"):
        batch.perceptions(np.ones((2, 5)))
    states = np.zeros((2, skill.control.n_inputs))
    states[0, 0] = np.inf
    with pytest.raises(ValueError, match="finite"):
        batch.step(states)
    with pytest.raises(ValueError, match="shape"):
        batch.step(np.zeros((2, skill.control.n_inputs + 1)))


def test_a_network_without_units_is_refused(corridor_skill):
    skill, _ = corridor_skill
    empty = dataclasses.replace(skill)
    empty.control = type(skill.control)(np.zeros((0, skill.control.n_inputs)), [], np.zeros((0, 2)))
    with pytest.raises(ValueError, match="no units"):
        SkillBatch(empty)
