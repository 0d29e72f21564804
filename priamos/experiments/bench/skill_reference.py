"""A skill's per-step network calls as they were before the numpy path, kept for the bench.

`Skill.act`, `Skill.activations` and `Skill.evaluate` forwarded one state through torch until
2026-12-18; they now use `RBFNetwork.forward_one` and `activations_one` (numpy, the same float64
arithmetic, sums possibly in another order). `priamos bench` times both on the same states in
the same run (`skill_step_over_physics`); `tests/experiments/test_bench.py` checks that they
agree to rounding. Not for use outside the benchmark and its tests.
"""

from __future__ import annotations

import numpy as np
import torch

from priamos.learning.skill import Skill


def skill_step_torch(skill: Skill, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """What a skill computes at one control step, through torch: (action, C_S's activations,
    r_S's evaluation), as `priamos.learning.apply.apply_skill` asks for them."""
    x = np.asarray(x, dtype=np.float64)
    with torch.no_grad():
        out = skill.control(x)[0].numpy()
        u = np.zeros(skill.n_actions)
        u[skill.actions] = out
        action = np.clip(u, skill.action_lo, skill.action_hi)
        activations = skill.control.activations(x)[0].numpy()
        evaluation = float(skill.critic(x)[0, 0])
    return action, activations, evaluation


def skill_step_numpy(skill: Skill, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The same three through the skill as it is (numpy on one state)."""
    return skill.act(x), skill.activations(x), skill.evaluate(x)
