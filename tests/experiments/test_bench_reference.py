"""The benchmark's "before" step gives the same trajectories as the current one, bit for bit.

Both columns of `priamos bench` must time the same work: this is what lets the old step stand
beside the new one, and what holds the new step to the old one's results.
"""

from __future__ import annotations

import numpy as np
import pytest

from priamos.experiments.bench import step_reference as bench_reference
from priamos.sim import suite
from priamos.sim.operator import OperatorConfig


def _same(a, b) -> bool:
    return all(
        np.array_equal(a.observation[k], b.observation[k]) for k in ("sonar", "odometry")
    ) and (a.reward, a.discount, a.step_type) == (b.reward, b.discount, b.step_type)


@pytest.mark.parametrize("task", suite.ALL_TASKS)
@pytest.mark.parametrize("operator", [False, True])
def test_the_step_as_it_was_gives_the_same_trajectory(task, operator) -> None:
    kwargs = {"random": 3, "operator": OperatorConfig(enabled=operator)}
    new, old = suite.load(task, kwargs), bench_reference.before(suite.load(task, kwargs))
    assert type(old.physics) is bench_reference.BeforePhysics
    rng = np.random.default_rng(3)
    spec = new.action_spec()
    assert _same(new.reset(), old.reset())
    ends = 0
    for _ in range(60):
        # Mostly forward, beyond the speed limits (clipped): into walls, which end episodes.
        action = rng.uniform(1.3 * spec.minimum, 1.3 * spec.maximum)
        action[0] = abs(action[0])
        a, b = new.step(action), old.step(action)
        assert _same(a, b)
        np.testing.assert_array_equal(new.physics.get_state(), old.physics.get_state())
        assert suite.privileged(new)["success"] == suite.privileged(old)["success"]
        ends += a.last()
    assert ends > 0, "no episode ended: resets and terminations went untested"


def test_everywhere_swaps_the_methods_and_puts_them_back() -> None:
    step, reward = suite.Physics.step, suite.Navigate.get_reward
    with bench_reference.everywhere():
        assert suite.Physics.step is bench_reference.BeforePhysics.__dict__["step"]
        env = suite.load("corner_t", {"random": 0})
        assert env.task.get_reward.__func__ is bench_reference.BeforeNavigate.__dict__["get_reward"]
    assert suite.Physics.step is step and suite.Navigate.get_reward is reward
