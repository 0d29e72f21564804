"""Online skill refinement from a scalar evaluation (paper, Section 6), against any dm_env.

What the paper says. A skill is applied; the user may abort it; after it ends the user answers a
question or two and gives one evaluation r_n. The refinement then
- extends C_S (and r_S, footnote 4) toward new situations: where every unit's activation is below
  r_min, a unit is inserted at x with the width sigma = ||x - x_k|| / sqrt(-ln delta) (x_k the
  nearest centre) and the action (reward) of the nearest unit, or one asked of the user;
- adapts known actions with the learning rate eta = eta0 sgn(r_n - r), r the critic's
  expectation, exponentially discounted back in time (the temporal credit assignment);
- applies rules 1-3: after an abort the user labels the state (goal or error) and a region with
  that label is inserted into t_S resp. e_S; otherwise the user says whether the criterion that
  fired was right: right, C_S is adapted; wrong, the criterion is corrected (an unlabelled region
  excludes the final state) and the evaluation may still adapt C_S; r_S is adapted whenever C_S is.
Exploration is Gullapalli's stochastic real-valued unit: the executed action is drawn from
N(C_S(x), s) on the relevant components, with s falling as the critic's expectation r_S(x) rises.

What we do where the paper is silent (each a `RefineConfig` setting, documented there):
- A wrong e_S ("the robot was fine here") grows the known hyperinterval of e_S to include the final
  state (plus the margin e_S was built with) instead of inserting a cube around one state: a cube
  the robot leaves one 0.2 m step later would fire e_S again at once. Error regions inserted by
  rule 1 keep precedence over the grown interval.
- C_S is adapted after an abort too (`adapt_after_abort`): every run ends with the user's
  evaluation, the minimum feedback the paper assumes, and an abort before a collision is exactly
  the worse-than-expected run that the sign rule exists for. Rules 1-3 alone would teach the
  control function nothing from a collision.
- The adaptation step on C_S is a gradient step on the output weights of the normalised network
  toward (or away from) the executed action, measured from the action C_S proposed during the run
  (the SRV rule: what moves is the exploration that was tried, scaled by the sign of r_n - r),
  clipped to the action bounds, so that no weight can leave the range the robot can execute.
Nothing here imports MuJoCo: the user (which may know the true pose) is behind the `User` protocol.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol, runtime_checkable

import dm_env
import numpy as np
import torch

from learning import anatomy
from learning.apply import EPISODE_END, ERROR, GOAL, STEP_LIMIT
from learning.preprocess import goal_region
from learning.rbf import RBFNetwork
from learning.regions import ERROR as ERROR_LABEL
from learning.regions import GOAL as GOAL_LABEL
from learning.skill import Skill

ABORTED = "aborted"  # the user stopped the run
OUTCOMES = (GOAL, ERROR, ABORTED, EPISODE_END, STEP_LIMIT)


def _finite(name: str, v: float, lo: float = -math.inf, hi: float = math.inf) -> None:
    if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name}: expected a finite number in [{lo}, {hi}], got {v!r}")


@dataclass(frozen=True)
class RefineConfig:
    """Every setting of refinement, with the principle each default follows.

    r_min: novelty threshold on C_S's (and r_S's) raw activations. Default = delta: a state is
        new when it lies farther from every centre than that centre's own neighbour does (each
        unit gives its nearest neighbour the activation delta after offline learning).
    delta: overlap of a new unit with its nearest centre; the offline construction's 0.5.
    eta0: the adaptation rate at the last step; 0.5 moves C_S halfway toward the executed action
        there (a full step would copy one noisy action).
    gamma: discount of the rate back in time; 0.95 halves it over 13.5 samples, about 2.7 m at the
        demonstrations' 0.2 m steps: the length of the corner manoeuvre.
    critic_rate: r_S's rate toward the evaluation, discounted with gamma as well.
    explore_max, explore_min: spread s of the SRV unit per relevant component in action units
        (m, m, rad); s = explore_min + (explore_max - explore_min) * (1 - r_hat), r_hat the
        critic's expectation scaled to [0, 1]. 5 cm and 5 degrees: the teacher's smallest
        deliberate key steps (6 cm, 5 degrees), so exploration tries corrections of that size.
    explore, extend, adapt: switch exploration, insertion of units, adaptation on or off.
    adapt_after_abort: adapt C_S and r_S after an abort too (see the module docstring).
    ask_user_action: a new unit's action is asked of the user instead of cloned (reported apart).
    max_resumes: how many wrong criteria one trial may correct and go on from.
    max_steps: actions per trial at most (the user's patience is the real limit).
    goal_half_width: half-width of a goal region inserted by rule 1, in metres of reading.
        None: the skill's own t_S cube's (sensor resolution + the task's positioning accuracy,
        `skill.info["criteria"]`). It bounds the dimensions t_S describes goals by
        (`goal_dimensions`).
    error_half_width: half-width of an error region inserted by rule 1, on every dimension.
        None: the sensor resolution, as for an exclusion: the state the user called an error,
        and what the sensors cannot tell from it, and no more (an error region as wide as a
        goal cube reaches across a docking bay's 12 cm of play into the goal itself).
    exclusion_half_width: half-width of an unlabelled region that corrects a wrong t_S, on the
        dimensions t_S describes goals by: the sensor resolution, the smallest difference in a
        reading that tells two states apart.
    known_margin: how far past the final state a wrong e_S grows the known interval. None:
        e_S's own margin (`skill.info["criteria"]`).
    goal_from_run: a rule-1 goal region is built from the whole run as Section 5 builds t_S from a
        demonstration (dimensions chosen to tell the final state from the run's other states),
        instead of a cube on the dimensions of the initial t_S.
    seed: seeds the exploration.
    """

    r_min: float = 0.5
    delta: float = 0.5
    eta0: float = 0.5
    gamma: float = 0.95
    critic_rate: float = 0.5
    explore_max: tuple[float, ...] = (0.05, 0.05, math.radians(5.0))
    explore_min: tuple[float, ...] = (0.0, 0.0, 0.0)
    explore: bool = True
    extend: bool = True
    adapt: bool = True
    adapt_after_abort: bool = True
    ask_user_action: bool = False
    max_resumes: int = 5
    max_steps: int = 200
    goal_half_width: float | None = None
    error_half_width: float | None = None
    exclusion_half_width: float = 0.05
    known_margin: float | None = None
    goal_from_run: bool = False
    # What a region t_S gains in refinement (a rule-1 goal region, an exclusion) bounds: "goal",
    # the dimensions t_S describes goals by (the terms of its initial cubes); "all", every
    # selected sensor, a region around the final state as a whole.
    region_dims: str = "goal"
    seed: int = 0

    def __post_init__(self) -> None:
        _finite("r_min", self.r_min, 0.0, 1.0)
        if not 0.0 < self.delta < 1.0:
            raise ValueError(f"delta: expected 0 < delta < 1, got {self.delta!r}")
        _finite("eta0", self.eta0, 0.0, 1.0)
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma: expected 0 < gamma <= 1, got {self.gamma!r}")
        _finite("critic_rate", self.critic_rate, 0.0, 1.0)
        for name in ("explore_max", "explore_min"):
            v = getattr(self, name)
            if not all(isinstance(s, int | float) and math.isfinite(s) and s >= 0 for s in v):
                raise ValueError(f"{name}: expected finite spreads >= 0, got {v!r}")
        if len(self.explore_max) != len(self.explore_min) or any(
            a < b for a, b in zip(self.explore_max, self.explore_min, strict=True)
        ):
            raise ValueError(
                f"explore_max, explore_min: expected equal lengths and max >= min, got "
                f"{self.explore_max!r}, {self.explore_min!r}"
            )
        for name in ("max_resumes", "max_steps", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name}: expected an integer >= 0, got {v!r}")
        if self.region_dims not in ("goal", "all"):
            raise ValueError(f"region_dims: expected 'goal' or 'all', got {self.region_dims!r}")
        for name in ("goal_half_width", "error_half_width", "exclusion_half_width", "known_margin"):
            v = getattr(self, name)
            if v is None and name != "exclusion_half_width":
                continue
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a finite value > 0 (m), got {v!r}")

    def widths(self, skill: Skill) -> dict[str, float]:
        """The half-widths and margin in use for `skill`: set here, else the skill's own."""
        built = skill.info.get("criteria", {})
        resolution = float(built.get("sensor_resolution", self.exclusion_half_width))
        pick = {
            "goal": (self.goal_half_width, built.get("goal_half_width", 0.15)),
            "error": (self.error_half_width, resolution),
            "known": (self.known_margin, built.get("error_margin", 0.1)),
        }
        out = {k: float(default if v is None else v) for k, (v, default) in pick.items()}
        return {**out, "exclusion": float(self.exclusion_half_width)}


# --------------------------------------------------------------------------------------------
# The user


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
    the run goes on, it is the next action executed.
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


# --------------------------------------------------------------------------------------------
# Pieces, each testable alone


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
    if not bool(net.is_novel(x, r_min)[0]):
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


def grow_known(skill: Skill, point: np.ndarray, margin: float) -> None:
    """e_S fired where the robot was fine: grow e_S's known interval to include `point`.

    The interval grown is the unlabelled region of lowest precedence (the one built from the
    demonstrations); regions inserted later keep their precedence over it.
    """
    labels = skill.error.labels
    known = [k for k, lab in enumerate(labels) if lab is None]
    if not known:
        skill.error.insert(point - margin, point + margin, None)
        return
    k = known[-1]
    lo = np.minimum(skill.error.lo[k], point - margin)
    hi = np.maximum(skill.error.hi[k], point + margin)
    skill.error.replace(k, lo, hi)


# --------------------------------------------------------------------------------------------
# One trial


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
    # What the skill knew of how the run ended (`learning.anatomy.skill_side`): the e_S cause,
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


def _reading(ts: dm_env.TimeStep, skill: Skill, key: str) -> np.ndarray:
    obs = ts.observation
    if not isinstance(obs, dict) or key not in obs:
        keys = list(obs) if isinstance(obs, dict) else type(obs).__name__
        raise KeyError(f"observation: expected key {key!r}, found {keys}")
    y = np.array(obs[key], dtype=np.float64).reshape(-1)
    skill.perception(y)  # checks shape and finiteness
    return y


def _cube(
    center: np.ndarray, half: float, dims: Sequence[int] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """A hypercube around `center`; with `dims`, bounded on those dimensions only."""
    lo, hi = center - half, center + half
    if dims is not None:
        free = np.ones(center.shape, dtype=bool)
        free[list(dims)] = False
        lo[free], hi[free] = -np.inf, np.inf
    return lo, hi


def goal_dimensions(skill: Skill) -> list[int]:
    """The dimensions t_S describes a goal by: those any goal region of it bounds.

    Regions that t_S gains are described in the same terms as its initial cubes (Section 5
    chose those dimensions to tell the goal apart from everything else demonstrated); e_S,
    which uses every relevant sensor, keeps all dimensions.
    """
    lo, hi = skill.goal.lo, skill.goal.hi
    goal = np.array([lab == GOAL_LABEL for lab in skill.goal.labels], dtype=bool)
    if not goal.any():
        return list(range(skill.goal.dim))
    bounded = (np.isfinite(lo[goal]) | np.isfinite(hi[goal])).any(axis=0)
    return [int(i) for i in np.flatnonzero(bounded)] or list(range(skill.goal.dim))


def _region_dims(skill: Skill, config: RefineConfig) -> list[int] | None:
    """The dimensions a region t_S gains bounds: t_S's goal dimensions, or all (None)."""
    return goal_dimensions(skill) if config.region_dims == "goal" else None


def _run(
    skill: Skill,
    env: dm_env.Environment,
    ts: dm_env.TimeStep,
    user: User,
    config: RefineConfig,
    rng: np.random.Generator,
    rec: TrialRecord,
    counts: dict[str, int],
    observation_key: str,
) -> tuple[str, int]:
    """Apply the skill with exploration and extension until something ends the run.

    Returns (outcome, resumes). A criterion the user calls wrong is corrected (rule 2) and the
    run goes on from the same state, up to `config.max_resumes` times.
    """
    spec = env.action_spec()
    a_lo = np.broadcast_to(np.asarray(spec.minimum, np.float64), (skill.n_actions,))
    a_hi = np.broadcast_to(np.asarray(spec.maximum, np.float64), (skill.n_actions,))
    critic_bounds = (float(skill.critic.out_lo[0]), float(skill.critic.out_hi[0]))
    resumes = 0
    corrective = None  # rule 2's additional feedback: the next action, driven by the user
    while True:
        y = rec.readings[-1]
        p = skill.perception(y)
        x = skill.state(rec.readings)
        fired = GOAL if skill.at_goal(y) else ERROR if skill.in_error(y) else None
        greedy = skill.act(x)
        if fired is not None:
            if fired == ERROR:
                rec.error_cause = anatomy.error_cause(skill, y)
            right = user.criterion_correct(fired, greedy)
            rec.events.append(
                {"step": len(rec.actions), "kind": f"{fired}_fired", "correct": bool(right)}
            )
            if not right:
                _correct(skill, fired, p, config, counts, rec)
                corrective = _corrective_step(skill, user, fired, x, greedy, config, rec)
            if right or resumes >= config.max_resumes or not user.resume(fired):
                return fired, resumes
            resumes += 1
            continue  # the same state, judged again by the corrected criterion
        if ts.last():
            return EPISODE_END, resumes
        if len(rec.actions) >= config.max_steps:
            return STEP_LIMIT, resumes
        with torch.no_grad():
            novel = bool(skill.control.is_novel(x, config.r_min)[0])
        if config.extend:  # toward new situations, C_S and r_S each by its own activations
            asked = corrective
            if asked is None and config.ask_user_action:
                asked = _ask_action(skill, user, x, novel)
            out = None if asked is None else np.asarray(asked, np.float64)[skill.actions]
            if extend_if_novel(skill.control, x, config.r_min, config.delta, out):
                counts["C_S"] += 1
                rec.events.append({"step": len(rec.actions), "kind": "unit_C_S"})
                greedy = skill.act(x)
            if extend_if_novel(skill.critic, x, config.r_min, config.delta):
                counts["r_S"] += 1
                rec.events.append({"step": len(rec.actions), "kind": "unit_r_S"})
        expected = skill.evaluate(x)
        s = exploration_spread(expected, config, critic_bounds, skill.actions)
        u = greedy.copy() if corrective is None else corrective
        if s.any() and corrective is None:
            u[skill.actions] = u[skill.actions] + rng.normal(0.0, 1.0, len(s)) * s
        corrective = None
        u = np.clip(np.clip(u, skill.action_lo, skill.action_hi), a_lo, a_hi)
        follow = getattr(user, "follow", None)
        if follow is not None:
            follow(len(rec.actions), u, expected)
        if user.abort(len(rec.actions), u):
            return ABORTED, resumes
        with torch.no_grad():
            act_max = float(skill.control.activations(x).max())
        rec.states.append(x)
        rec.actions.append(u)
        rec.greedy.append(greedy)
        rec.expected.append(expected)
        rec.activation_max.append(act_max)
        rec.novel.append(novel)
        ts = env.step(u.astype(np.dtype(spec.dtype)))
        rec.readings.append(_reading(ts, skill, observation_key))


def _ask_action(skill: Skill, user: User, x: np.ndarray, novel: bool) -> Any:
    """A new unit's action from the user: `action_for` at every step, or, from a user who has
    it, `new_situation` only where x is new (`novel`), told the action cloning would give."""
    ask_new = getattr(user, "new_situation", None)
    if ask_new is None:
        return user.action_for(x)
    if not novel:
        return None
    cloned = np.zeros(skill.n_actions)
    cloned[skill.actions] = _nearest_output(skill.control, x)
    return ask_new(x, np.clip(cloned, skill.action_lo, skill.action_hi))


def _corrective_step(
    skill: Skill,
    user: User,
    fired: str,
    x: np.ndarray,
    greedy: np.ndarray,
    config: RefineConfig,
    rec: TrialRecord,
) -> np.ndarray | None:
    """Rule 2's additional feedback: an action the user gives where a criterion was wrong.

    C_S moves toward it at x at the rate of the last step of a run (eta0), measured from what
    C_S proposed there, as the end-of-run adaptation does; the action is returned so that the
    run, if it goes on, executes it next.
    """
    ask = getattr(user, "correction", None)
    given = None if ask is None else ask(fired)
    if given is None:
        return None
    u = np.asarray(given, dtype=np.float64).reshape(-1)
    if u.shape != (skill.n_actions,) or not np.isfinite(u).all():
        raise ValueError(
            f"user.correction(): expected {skill.n_actions} finite action components, got {given!r}"
        )
    U = skill.actions
    adapt_network(skill.control, x[None], u[None, U], np.array([config.eta0]), greedy[None, U])
    rec.events.append(
        {"step": len(rec.actions), "kind": "correction", "action": [float(v) for v in u]}
    )
    return u


def _rule_1(
    skill: Skill, user: User, config: RefineConfig, rec: TrialRecord, counts: dict[str, int]
) -> None:
    """Rule 1: the user labels the state where the run was stopped; a region is inserted."""
    final = skill.perception(rec.readings[-1])
    widths = config.widths(skill)
    label = user.abort_label()
    rec.events.append({"step": len(rec.actions), "kind": "abort", "label": label})
    if label == GOAL_LABEL:
        if config.goal_from_run and len(rec.readings) >= 2:
            # The run the user confirmed ended at the goal is one more demonstration of the
            # goal: described as Section 5 describes goals, over the dimensions that tell its
            # final state apart from everything else in the run.
            percepts = np.stack([skill.perception(y) for y in rec.readings])
            g = goal_region([percepts], resolution=widths["goal"], accuracy=0.0)
            lo, hi = g.lo[0], g.hi[0]
        else:
            lo, hi = _cube(final, widths["goal"], _region_dims(skill, config))
        skill.goal.insert(lo, hi, GOAL_LABEL)
        counts["t_S"] += 1
    elif label == ERROR_LABEL:
        skill.error.insert(*_cube(final, widths["error"]), ERROR_LABEL)
        counts["e_S"] += 1


def _adapt(skill: Skill, rec: TrialRecord, evaluation: float, config: RefineConfig) -> None:
    """C_S by the discounted sign rule, and (rule 3) r_S toward the evaluation."""
    arr = rec.arrays()
    rates = adaptation_rates(arr["expected"], evaluation, config.eta0, config.gamma)
    U = skill.actions
    adapt_network(skill.control, arr["states"], arr["actions"][:, U], rates, arr["greedy"][:, U])
    T = len(rec.actions)
    critic_rates = config.critic_rate * config.gamma ** (T - 1 - np.arange(T, dtype=float))
    adapt_network(skill.critic, arr["states"], np.full((T, 1), evaluation), critic_rates)


def refine_trial(
    skill: Skill,
    env: dm_env.Environment,
    user: User,
    config: RefineConfig,
    rng: np.random.Generator,
    timestep: dm_env.TimeStep | None = None,
    observation_key: str = "sonar",
) -> TrialResult:
    """One trial of Section 6 on `skill`, which is modified in place (see `refine`)."""
    if not isinstance(config, RefineConfig):
        raise TypeError(f"config: expected a RefineConfig, got {type(config).__name__}")
    if not isinstance(user, User):
        raise TypeError(f"user: expected a refine.User, got {type(user).__name__}")
    if len(config.explore_max) != skill.n_actions:
        raise ValueError(
            f"config.explore_max: expected {skill.n_actions} spreads, got {len(config.explore_max)}"
        )
    ts = env.reset() if timestep is None else timestep
    user.begin(env)
    rec = TrialRecord()
    rec.readings.append(_reading(ts, skill, observation_key))
    counts = {"C_S": 0, "r_S": 0, "t_S": 0, "e_S": 0}
    known = skill.control.centers.detach().numpy().copy()  # what C_S knew as the trial began
    outcome, resumes = _run(skill, env, ts, user, config, rng, rec, counts, observation_key)
    if outcome in (ABORTED, EPISODE_END, STEP_LIMIT):
        _rule_1(skill, user, config, rec, counts)
    evaluation = float(np.clip(user.evaluate(), -1.0, 1.0))
    if not math.isfinite(evaluation):
        raise ValueError("user.evaluate(): expected a finite evaluation in [-1, 1]")
    rec.events.append({"step": len(rec.actions), "kind": "evaluation", "value": evaluation})
    adapt = config.adapt and rec.actions and (outcome in (GOAL, ERROR) or config.adapt_after_abort)
    if adapt:
        _adapt(skill, rec, evaluation, config)
    return TrialResult(
        C_S=counts["C_S"],
        r_S=counts["r_S"],
        t_S=counts["t_S"],
        e_S=counts["e_S"],
        success=bool(user.succeeded(outcome)),
        reached=bool(user.reached()),
        evaluation=evaluation,
        outcome=outcome,
        steps=len(rec.actions),
        resumes=resumes,
        record=rec,
        anatomy=_anatomy(skill, outcome, rec, known),
    )


def _anatomy(skill: Skill, outcome: str, rec: TrialRecord, known: np.ndarray) -> dict[str, Any]:
    """The skill's half of how the trial ended; novelty counted before any insertion."""
    n_x = known.shape[1]
    return anatomy.skill_side(
        skill,
        outcome,
        rec.readings[-1],
        np.asarray(rec.states).reshape(-1, n_x),
        sum(rec.novel),
        centers=known,
        error=rec.error_cause,
    )


def _correct(
    skill: Skill,
    fired: str,
    p: np.ndarray,
    config: RefineConfig,
    counts: dict[str, int],
    rec: TrialRecord,
) -> None:
    """Rule 2, criterion wrong: exclude the state from t_S, or make it known to e_S."""
    if fired == GOAL:
        dims = _region_dims(skill, config)
        skill.goal.insert(*_cube(p, config.widths(skill)["exclusion"], dims), None)
        counts["t_S"] += 1
    else:
        grow_known(skill, p, config.widths(skill)["known"])
        counts["e_S"] += 1
    rec.events.append({"step": len(rec.actions), "kind": f"{fired}_corrected"})


# --------------------------------------------------------------------------------------------
# Several trials


def refine(
    skill: Skill,
    make_env: Callable[[int], dm_env.Environment],
    user: User,
    trials: int,
    config: RefineConfig | None = None,
    after_trial: Callable[[int, TrialResult], None] | None = None,
) -> tuple[Skill, list[TrialResult]]:
    """`trials` trials in sequence, trial k in `make_env(k)` (each from a new start).

    Returns the refined skill (a copy: the input is never modified) and the per-trial results.
    `after_trial(k, result)` is called as each trial ends (e.g. to keep what the user saw).
    Deterministic for `config.seed` and deterministic environments.
    """
    cfg = RefineConfig() if config is None else config
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 0:
        raise ValueError(f"trials: expected an integer >= 0, got {trials!r}")
    refined = copy.deepcopy(skill)
    rng = np.random.default_rng(cfg.seed)
    results = []
    for k in range(trials):
        results.append(refine_trial(refined, make_env(k), user, cfg, rng))
        if after_trial is not None:
            after_trial(k, results[-1])
    refined.info = {**refined.info, "refined": {"config": asdict(cfg), "trials": trials}}
    return refined, results
