"""DAgger (Ross, Gordon and Bagnell 2011) on the BC-MLP, relabelled by the scripted teacher.

An upper reference, not a rival on equal terms: it needs a teacher in the loop who knows the
right action in every state the learner visits (here the scripted teacher reading the
privileged pose), which the paper's user, who only judges, is not. Each round runs the current
policy (its own actions are executed, beta = 0), asks the expert for a label at every state it
visited, aggregates those pairs with everything seen so far, and trains the MLP afresh on the
aggregate. Labels pass the same filter as C_S's targets (no null actions) when `keep` says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from priamos.experiments.baselines.bc_mlp import BCPolicy


@dataclass
class Rollout:
    """One round's run: the states the learner acted from and the expert's labels there."""

    states: np.ndarray  # (steps, n_x)
    labels: np.ndarray  # (steps, n_actions), full size
    kept: np.ndarray  # (steps,) bool: labels added to the training set
    outcome: str
    steps: int


@dataclass
class DAgger:
    """`build` (train on the demonstrations), `rollout` (visit and label), `train`, `act`."""

    policy: BCPolicy
    states: np.ndarray  # the aggregate, starting with the demonstrations' training set
    targets: np.ndarray  # relevant components
    labels_asked: int = 0
    labels_kept: int = 0
    rounds: list[Rollout] = field(default_factory=list)

    def build(self) -> DAgger:
        self.policy.train(self.states, self.targets)
        return self

    def rollout(
        self,
        env: Any,
        state: Callable[[list[np.ndarray]], np.ndarray],
        expert: Callable[[Any], np.ndarray],
        stop: Callable[[np.ndarray], bool],
        max_steps: int,
        keep: Callable[[np.ndarray], bool] | None = None,
        observation_key: str = "sonar",
    ) -> Rollout:
        """Run the current policy in `env` (reset here) and label every state it acted from.

        `state(history)` builds x(t) from the readings so far, `expert(env)` returns the
        teacher's full-size action for the environment's current (true) state, `stop(y)` is
        the termination the policy is given (t_S). The policy's action is executed, not the
        expert's. The labelled pairs are aggregated into the training set; call `train` next.
        """
        ts = env.reset()
        history = [np.asarray(ts.observation[observation_key], dtype=np.float64)]
        states, labels = [], []
        outcome = ""
        while True:
            if stop(history[-1]):
                outcome = "goal"
            elif ts.last():
                outcome = "episode_end"
            elif len(states) >= max_steps:
                outcome = "step_limit"
            if outcome:
                break
            x = state(history)
            labels.append(np.asarray(expert(env), dtype=np.float64))
            states.append(x)
            ts = env.step(self.policy.act(x))
            history.append(np.asarray(ts.observation[observation_key], dtype=np.float64))
        n_x, n_a = self.policy.n_inputs, self.policy.n_actions
        X = np.asarray(states, dtype=np.float64).reshape(-1, n_x)
        L = np.asarray(labels, dtype=np.float64).reshape(-1, n_a)
        kept = np.array([True if keep is None else bool(keep(u)) for u in L], dtype=bool)
        self.states = np.concatenate([self.states, X[kept]])
        self.targets = np.concatenate([self.targets, L[kept][:, self.policy.actions]])
        self.labels_asked += int(X.shape[0])
        self.labels_kept += int(kept.sum())
        result = Rollout(X, L, kept, outcome, int(X.shape[0]))
        self.rounds.append(result)
        return result

    def train(self) -> list[float]:
        """Train the MLP afresh (same seed) on the aggregate."""
        return self.policy.train(self.states, self.targets)

    def act(self, x: np.ndarray) -> np.ndarray:
        return self.policy.act(x)
