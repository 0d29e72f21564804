"""A skill's functions on many states at once: what `apply_batch` asks every control period of
the runs it steps together.

`Skill.perception`, `at_goal`, `in_error`, `act`, `activations` and `evaluate` on one state
each cost a dozen numpy calls of a few microseconds, whatever the state's size; here each is
the same dozen calls on N states. Every result is the one-state method's, bit for bit: the
arithmetic is elementwise or a reduction along each row that numpy forms as it does for one
row (the squared distances through the same `einsum` contraction, the softmax's maximum and
sum per row, the output as one vector-matrix product per row: `np.matmul` on (N, 1, units)
calls the kernel the one-state (units,) @ (units, m) calls), and
`tests/learning/test_skill_batch.py` holds it on learned skills and random states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from priamos.learning.rbf import RBFNetwork
from priamos.learning.regions import ERROR, GOAL, RegionList
from priamos.learning.skill import Skill


@dataclass(frozen=True)
class _Network:
    """One RBF network's arrays, read once (the numpy views of its parameters)."""

    centers: np.ndarray  # (units, n)
    widths2: np.ndarray  # (units,): sigma_i^2, as `log_activations_one` forms it
    weights: np.ndarray  # (units, m)
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, net: RBFNetwork) -> _Network:
        if net.n_units == 0:
            raise ValueError("RBFNetwork has no units; insert one or build it from data")
        w = net.widths.detach().numpy()
        return cls(
            net.centers.detach().numpy(),
            w * w,
            net.weights.detach().numpy(),
            net.out_lo.numpy(),
            net.out_hi.numpy(),
        )

    def log_activations(self, x: np.ndarray) -> np.ndarray:
        """`RBFNetwork.log_activations_one` of each row of x (N, n): (N, units)."""
        d = x[:, None, :] - self.centers[None]
        return -np.einsum("kij,kij->ki", d, d) / self.widths2

    def forward(self, log_act: np.ndarray) -> np.ndarray:
        """`RBFNetwork.forward_one` of each row, from its log activations: (N, m)."""
        g = np.exp(log_act - log_act.max(axis=1, keepdims=True))
        g /= g.sum(axis=1, keepdims=True)
        out = np.matmul(g[:, None, :], self.weights)[:, 0, :]
        return np.minimum(np.maximum(out, self.lo), self.hi)


def _first_labels(regions: RegionList, p: np.ndarray) -> list[str | None]:
    """`regions.classify` of each row of p (N, dim)."""
    lo, hi = regions.lo, regions.hi
    inside = ((p[:, None, :] >= lo) & (p[:, None, :] <= hi)).all(axis=2)
    labels = regions.labels
    first = inside.argmax(axis=1).tolist()
    return [
        labels[k] if hit else regions.default
        for k, hit in zip(first, inside.any(axis=1).tolist(), strict=True)
    ]


class SkillBatch:
    """`skill`'s per-state functions on N states at once. The skill must not change while a
    batch uses it (its arrays are read once); a run that refines builds a new one."""

    def __init__(self, skill: Skill) -> None:
        self.skill = skill
        self._control = _Network.of(skill.control)
        self._critic = _Network.of(skill.critic)
        self._sensors = np.asarray(skill.sensors, dtype=np.intp)
        self._actions = np.asarray(skill.actions, dtype=np.intp)

    def perceptions(self, readings: np.ndarray) -> np.ndarray:
        """`Skill.perception` of each row of readings (N, n_sensors): (N, selected)."""
        skill = self.skill
        y = np.asarray(readings, dtype=np.float64)
        if y.ndim != 2 or y.shape[1] != skill.n_sensors:
            raise ValueError(
                f"readings: expected {skill.n_sensors} values per run, got shape {y.shape}"
            )
        if not all(map(math.isfinite, y.ravel().tolist())):
            raise ValueError(
                "readings: expected finite values (a lost echo reads the maximum range)"
            )
        p = y[:, self._sensors]
        if skill.echo_cap is not None:
            p = np.where(p >= skill.lost_echo, skill.echo_cap, p)
        return p

    def at_goal(self, perceptions: np.ndarray) -> list[bool]:
        """`Skill.at_goal` of each run, from its perception (t_S)."""
        return [label == GOAL for label in _first_labels(self.skill.goal, perceptions)]

    def in_error(self, perceptions: np.ndarray) -> list[bool]:
        """`Skill.in_error` of each run, from its perception (e_S)."""
        return [label == ERROR for label in _first_labels(self.skill.error, perceptions)]

    def step(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`Skill.act`, `Skill.activations` and `Skill.evaluate` of each row of states (N, n_x):
        the full-size actions (N, n_actions), C_S's activations (N, units), r_S's values (N,)."""
        x = np.asarray(states, dtype=np.float64)
        n_x = self._control.centers.shape[1]
        if x.ndim != 2 or x.shape[1] != n_x:
            raise ValueError(f"states: expected shape (runs, {n_x}), got {x.shape}")
        if not all(map(math.isfinite, x.ravel().tolist())):
            raise ValueError("x: expected finite inputs")
        log_act = self._control.log_activations(x)
        out = self._control.forward(log_act)
        skill = self.skill
        u = np.zeros((x.shape[0], skill.n_actions))
        u[:, self._actions] = out
        actions = np.clip(u, skill.action_lo, skill.action_hi)
        values = self._critic.forward(self._critic.log_activations(x))[:, 0]
        return actions, np.exp(log_act), values
