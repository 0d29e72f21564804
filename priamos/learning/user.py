"""What refinement asks of the user (the `User` protocol), and how a refinement trial can end."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import dm_env
import numpy as np

from priamos.learning.apply import EPISODE_END, ERROR, GOAL, STEP_LIMIT

ABORTED = "aborted"  # the user stopped the run
OUTCOMES = (GOAL, ERROR, ABORTED, EPISODE_END, STEP_LIMIT)


@runtime_checkable
class User(Protocol):
    """What refinement asks of the user, and when.

    `begin(env)` at the start of a trial; `abort(step, action)` before each action is executed
    (True stops the run); after an abort `abort_label()`: GOAL, ERROR or None (neither); after a
    criterion fired `criterion_correct(criterion, action)` (the action C_S would take next) and,
    if it was wrong, `resume(criterion)`; at the end `evaluate()` in [-1, 1], `reached()` and
    `succeeded(outcome)`; `action_for(state)` only when a new unit's action is asked for.

    Optional, called only on users that have them (a person, who sees and drives):
    `new_situation(state, cloned)` replaces `action_for` and is asked only where `state` is new
    (every activation of C_S below r_min), `cloned` being the action cloning would give; None
    keeps it. `follow(step, action, expected)` before each action: what is executed next and
    r_S's expectation. `correction(criterion)` after a criterion was called wrong: an action at
    that state (rule 2's additional feedback) or None; C_S is adapted toward it there and, if
    the run goes on, it is the next action executed. `watch(policy)` once per trial, after
    `begin`: the skill's policy for a user who looks ahead, `policy(scans)` being C_S's action
    after the run's readings so far followed by `scans` (raw readings, oldest first; none: the
    action it proposes now), the state built as the run builds it.
    """

    def begin(self, env: dm_env.Environment) -> None: ...
    def abort(self, step: int, action: np.ndarray) -> bool: ...
    def abort_label(self) -> str | None: ...
    def criterion_correct(self, criterion: str, action: np.ndarray) -> bool: ...
    def resume(self, criterion: str) -> bool: ...
    def evaluate(self) -> float: ...
    def reached(self) -> bool: ...
    def succeeded(self, outcome: str) -> bool: ...
    def action_for(self, state: np.ndarray) -> np.ndarray | None: ...
