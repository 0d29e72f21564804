"""The application loop (Figure 2) on a real dm_env task: a corridor with range sensors."""

from __future__ import annotations

import numpy as np
import pytest
from _corridor import Corridor

from priamos.learning.apply import (
    EPISODE_END,
    ERROR,
    GOAL,
    OUTCOMES,
    STEP_LIMIT,
    STOPPED,
    apply_skill,
)


def test_learned_skill_reaches_the_goal_from_the_start_region(corridor_skill):
    skill, _ = corridor_skill
    outcomes = []
    for seed in range(10):
        env = Corridor(seed=500 + seed)
        rec = apply_skill(skill, env, max_steps=40)
        assert rec.outcome in OUTCOMES
        outcomes.append(rec.outcome)
        n = rec.steps
        assert rec.states.shape == (n, skill.control.n_inputs)
        assert rec.actions.shape == (n, 3) and rec.readings.shape == (n + 1, 24)
        assert rec.activations.shape == (n, skill.control.n_units)
        assert np.isfinite(rec.actions).all() and np.isfinite(rec.evaluations).all()
        # Each action answers y(t-d), as the demonstrations did (the first one: y(0)).
        for k in range(n):
            seen = skill.perception(rec.readings[max(k - skill.d, 0)])
            np.testing.assert_array_equal(rec.states[k], seen)
            np.testing.assert_array_equal(rec.actions[k], skill.act(seen))
        if rec.outcome == GOAL:
            assert skill.at_goal(rec.readings[-1])
    assert outcomes.count(GOAL) >= 8, outcomes


def test_error_criterion_fires_outside_the_known_states(corridor_skill):
    skill, _ = corridor_skill
    # Starting against the back wall: the rear sensors read less than in any demonstration.
    rec = apply_skill(skill, Corridor(seed=1, start=(0.2, 0.21)), max_steps=40)
    assert rec.outcome == ERROR and rec.steps == 0
    assert skill.in_error(rec.readings[-1])


def test_step_limit_stop_and_episode_end(corridor_skill):
    skill, _ = corridor_skill
    assert apply_skill(skill, Corridor(seed=2), max_steps=2).outcome == STEP_LIMIT
    rec = apply_skill(skill, Corridor(seed=2), stop=lambda k, y: k == 3)
    assert rec.outcome == STOPPED and rec.steps == 3
    rec = apply_skill(skill, Corridor(seed=2, time_limit=1))
    assert rec.outcome == EPISODE_END and rec.steps == 1


def test_observation_key_and_action_spec_are_checked(corridor_skill):
    skill, _ = corridor_skill
    with pytest.raises(KeyError, match="ranges"):
        apply_skill(skill, Corridor(seed=0), observation_key="ranges")

    class TwoActions(Corridor):
        def action_spec(self):
            from dm_env import specs

            return specs.BoundedArray((2,), np.float64, -1.0, 1.0)

    with pytest.raises(ValueError, match="3 components"):
        apply_skill(skill, TwoActions(seed=0))
