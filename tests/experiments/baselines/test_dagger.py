"""DAgger asks the teacher at the states the learner visited, and learns from the labels."""

from __future__ import annotations

import dm_env
import numpy as np

from priamos.experiments.baselines.bc_mlp import BCPolicy, MLPConfig
from priamos.experiments.baselines.dagger import DAgger


class LineWorld:
    """A robot on a line: it reads its position (delayed by nothing), moves by the action.

    The expert knows the true position (`pos`, privileged) and drives toward 0.
    """

    def __init__(self, start: float) -> None:
        self.start = start
        self.pos = start
        self.visited: list[float] = []

    def reset(self) -> dm_env.TimeStep:
        self.pos = self.start
        return dm_env.restart({"sonar": np.array([self.pos])})

    def step(self, u: np.ndarray) -> dm_env.TimeStep:
        self.pos += float(u[0])
        obs = {"sonar": np.array([self.pos])}
        return dm_env.truncation(0.0, obs) if abs(self.pos) > 10 else dm_env.transition(0.0, obs)


def expert(env: LineWorld) -> np.ndarray:
    env.visited.append(env.pos)
    return np.array([-0.5 * env.pos])


def test_rollout_labels_the_learners_own_states_and_aggregates_them():
    # Demonstrations only near 0: the learner has never seen x = 4.
    X0 = np.linspace(-1, 1, 21)[:, None]
    policy = BCPolicy(1, [0], 1, [-1.0], [1.0], MLPConfig(epochs=200, seed=0))
    learner = DAgger(policy, X0, -0.5 * X0).build()
    env = LineWorld(start=4.0)
    roll = learner.rollout(
        env, state=lambda h: h[-1], expert=expert, stop=lambda y: abs(y[0]) < 0.1, max_steps=15
    )
    assert roll.steps == len(env.visited) > 0
    # Each label was asked where the learner was, and is the expert's action there.
    np.testing.assert_allclose(roll.states[:, 0], env.visited)
    np.testing.assert_allclose(roll.labels[:, 0], -0.5 * np.asarray(env.visited))
    assert roll.states[0, 0] == 4.0  # the learner's start, outside the demonstrations
    assert learner.labels_asked == roll.steps == learner.labels_kept
    assert learner.states.shape[0] == X0.shape[0] + roll.steps
    # After training on the aggregate it acts like the expert where it only had labels.
    before = float(policy.act(np.array([4.0]))[0])
    learner.train()
    after = float(policy.act(np.array([4.0]))[0])
    assert abs(after - (-1.0)) < abs(before - (-1.0))  # -0.5 * 4 clipped to the bound -1


def test_keep_filters_labels_but_counts_every_question():
    X0 = np.linspace(-1, 1, 11)[:, None]
    learner = DAgger(BCPolicy(1, [0], 1, [-1.0], [1.0], MLPConfig(epochs=50)), X0, -0.5 * X0)
    learner.build()
    roll = learner.rollout(
        LineWorld(start=3.0),
        lambda h: h[-1],
        expert,
        lambda y: False,
        max_steps=6,
        keep=lambda u: abs(u[0]) > 0.5,
    )
    assert roll.steps == 6 and learner.labels_asked == 6
    assert learner.labels_kept == int(roll.kept.sum()) == int((np.abs(roll.labels) > 0.5).sum())
    assert learner.states.shape[0] == X0.shape[0] + learner.labels_kept
