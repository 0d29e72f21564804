"""How refinement changes C_S and r_S (paper, Section 6): new units, adaptation, exploration.

What the paper says. Where every unit's activation is below r_min, a unit is inserted at x with
the width sigma = ||x - x_k|| / sqrt(-ln delta) (x_k the nearest centre) and the action (reward)
of the nearest unit, or one asked of the user. Known actions are adapted with the learning rate
eta = eta0 sgn(r_n - r), r the critic's expectation, exponentially discounted back in time; r_S is
adapted whenever C_S is. Exploration is Gullapalli's stochastic real-valued unit: the executed
action is drawn from N(C_S(x), s) on the relevant components, with s falling as the critic's
expectation r_S(x) rises.

What we chose. The adaptation step on C_S is a gradient step on the output weights of the
normalised network toward (or away from) the executed action, measured from the action C_S
proposed during the run (the SRV rule), clipped so that no weight leaves the output bounds. r_S
moves toward the evaluation at its own rate, discounted with the same gamma. s falls linearly
from `explore_max` to `explore_min` as r_S's expectation, scaled to [0, 1], rises.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch

from priamos.learning.rbf import RBFNetwork
from priamos.learning.refine_config import RefineConfig
from priamos.learning.skill import Skill
from priamos.learning.trial_record import TrialRecord


def adaptation_rates(
    expected: Sequence[float] | np.ndarray, evaluation: float, eta0: float, gamma: float
) -> np.ndarray:
    """eta_t = eta0 * sgn(evaluation - expected[t]) * gamma ** (T - 1 - t), t = 0..T-1."""
    r = np.asarray(expected, dtype=np.float64).reshape(-1)
    if not np.isfinite(r).all() or not math.isfinite(float(evaluation)):
        raise ValueError("expected, evaluation: expected finite values")
    T = r.size
    return eta0 * np.sign(float(evaluation) - r) * gamma ** (T - 1 - np.arange(T, dtype=float))


def exploration_spread(
    expected: float, config: RefineConfig, bounds: tuple[float, float], components: Sequence[int]
) -> np.ndarray:
    """SRV spread s per relevant component: largest when r_S expects the worst, zero with
    exploration off."""
    if not config.explore:
        return np.zeros(len(components))
    lo, hi = bounds
    r_hat = float(np.clip((expected - lo) / (hi - lo), 0.0, 1.0)) if hi > lo else 1.0
    s_max = np.asarray(config.explore_max, dtype=np.float64)[list(components)]
    s_min = np.asarray(config.explore_min, dtype=np.float64)[list(components)]
    return s_min + (s_max - s_min) * (1.0 - r_hat)


def _nearest_output(net: RBFNetwork, x: np.ndarray) -> np.ndarray:
    c = net.centers.detach().numpy()
    k = int(np.argmin(((c - x) ** 2).sum(axis=1)))
    return net.weights.detach().numpy()[k].copy()


def extend_if_novel(
    net: RBFNetwork, x: np.ndarray, r_min: float, delta: float, output: np.ndarray | None = None
) -> bool:
    """Insert a unit at x if every activation is below r_min (Section 6); True if inserted.

    Its output is `output` if given, else the nearest unit's (cloning); its width gives the
    nearest centre the activation delta.
    """
    # The same one-state activations the skill's step reads (`Skill.activations`), so that a
    # state refinement records as novel is the state that gets the unit.
    if not bool((net.activations_one(x) < r_min).all()):
        return False
    out = _nearest_output(net, x) if output is None else np.asarray(output, dtype=np.float64)
    out = np.clip(out, net.out_lo.numpy(), net.out_hi.numpy())
    net.insert(x, out, delta)
    return True


@torch.no_grad()
def adapt_network(
    net: RBFNetwork,
    states: np.ndarray,
    targets: np.ndarray,
    rates: np.ndarray,
    reference: np.ndarray | None = None,
) -> None:
    """Step t: w_i += rate_t * g_i(x_t) * (target_t - ref_t), g the normalised activations.

    ref_t is `reference[t]` if given (for C_S: the action C_S proposed during the run, so that
    target - ref is the exploration that was tried, as in Gullapalli's SRV rule), else the
    network's current output f(x_t). A positive rate moves f(x_t) toward target_t, a negative one
    away from it. With a fixed reference a step away cannot feed on itself (moving away from the
    current output, repeated over the steps of a run that all fall on one unit, would grow
    geometrically). No step carries a weight past the output bounds, so nothing can diverge.
    """
    states = np.asarray(states, dtype=np.float64).reshape(-1, net.n_inputs)
    targets = np.asarray(targets, dtype=np.float64).reshape(states.shape[0], net.n_outputs)
    rates = np.asarray(rates, dtype=np.float64).reshape(-1)
    ref = None if reference is None else np.asarray(reference, dtype=np.float64)
    if ref is not None:
        ref = ref.reshape(targets.shape)
    arrays = [states, targets, rates] + ([] if ref is None else [ref])
    if not all(np.isfinite(a).all() for a in arrays):
        raise ValueError("states, targets, rates, reference: expected finite values")
    lo, hi = net.out_lo, net.out_hi
    for t, (x, y, eta) in enumerate(zip(states, targets, rates, strict=True)):
        if eta == 0.0:
            continue
        g = torch.softmax(net.log_activations(x), dim=1)[0]
        base = g @ net.weights if ref is None else torch.as_tensor(ref[t], dtype=net.weights.dtype)
        err = torch.as_tensor(y, dtype=net.weights.dtype) - base
        w = net.weights.detach().clone()
        step = w + float(eta) * g[:, None] * err[None, :]
        # A step may not carry a weight past the output bounds; a weight that offline training
        # left outside them (a normalised fit may overshoot) is not pulled back, which would
        # change the learned function where nobody asked.
        net.weights.copy_(torch.clamp(step, torch.minimum(lo, w), torch.maximum(hi, w)))


def _adapt(skill: Skill, rec: TrialRecord, evaluation: float, config: RefineConfig) -> None:
    """C_S by the discounted sign rule, and (rule 3) r_S toward the evaluation."""
    arr = rec.arrays()
    rates = adaptation_rates(arr["expected"], evaluation, config.eta0, config.gamma)
    U = skill.actions
    adapt_network(skill.control, arr["states"], arr["actions"][:, U], rates, arr["greedy"][:, U])
    T = len(rec.actions)
    critic_rates = config.critic_rate * config.gamma ** (T - 1 - np.arange(T, dtype=float))
    adapt_network(skill.critic, arr["states"], np.full((T, 1), evaluation), critic_rates)
