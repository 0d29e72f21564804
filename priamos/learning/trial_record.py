"""What one refinement trial saw and did (`TrialRecord`), and how it ended (`TrialResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class TrialRecord:
    """What the learner saw and did in one trial, and what the user said."""

    readings: list[np.ndarray] = field(default_factory=list)  # y(0..T)
    states: list[np.ndarray] = field(default_factory=list)  # x(t) for each action
    actions: list[np.ndarray] = field(default_factory=list)  # executed, full size
    greedy: list[np.ndarray] = field(default_factory=list)  # C_S(x(t)), full size
    expected: list[float] = field(default_factory=list)  # r_S(x(t)) when acting
    activation_max: list[float] = field(default_factory=list)  # max_i phi_i(x(t)) of C_S
    events: list[dict[str, Any]] = field(default_factory=list)  # insertions, criteria, answers
    novel: list[bool] = field(default_factory=list)  # x(t) was new to C_S before any insertion
    error_cause: dict[str, Any] | None = None  # why e_S fired last (`anatomy.error_cause`)

    def arrays(self) -> dict[str, np.ndarray]:
        n_x = self.states[0].size if self.states else 0
        return {
            "readings": np.asarray(self.readings),
            "states": np.asarray(self.states).reshape(-1, n_x),
            "actions": np.asarray(self.actions).reshape(len(self.actions), -1),
            "greedy": np.asarray(self.greedy).reshape(len(self.greedy), -1),
            "expected": np.asarray(self.expected, dtype=np.float64),
            "activation_max": np.asarray(self.activation_max, dtype=np.float64),
        }


@dataclass
class TrialResult:
    """One trial: the insertions (the paper's table rows), how it ended, and its record."""

    C_S: int
    r_S: int
    t_S: int
    e_S: int
    success: bool
    reached: bool
    evaluation: float
    outcome: str
    steps: int
    resumes: int
    record: TrialRecord
    # What the skill knew of how the run ended (`priamos.learning.skill_anatomy.skill_side`): the
    # e_S cause,
    # novelty, the distance to the known states. The simulation's half is added by the caller.
    anatomy: dict[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        """The JSON-safe summary (no record)."""
        return {
            "C_S": int(self.C_S),
            "r_S": int(self.r_S),
            "t_S": int(self.t_S),
            "e_S": int(self.e_S),
            "success": bool(self.success),
            "reached": bool(self.reached),
            "evaluation": float(self.evaluation),
            "outcome": self.outcome,
            "steps": int(self.steps),
            "resumes": int(self.resumes),
        }
