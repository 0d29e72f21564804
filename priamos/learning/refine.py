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

The parts: the settings are `priamos.learning.refine_config`, the user and the outcomes
`priamos.learning.user`,
the network updates `priamos.learning.adaptation`, the regions `priamos.learning.criteria`, a
trial's record
`priamos.learning.trial_record`; this module runs the trials.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import Any

import dm_env
import numpy as np

from priamos.learning import skill_anatomy as anatomy
from priamos.learning.adaptation import (
    _adapt,
    _nearest_output,
    adapt_network,
    exploration_spread,
    extend_if_novel,
)
from priamos.learning.apply import EPISODE_END, ERROR, GOAL, STEP_LIMIT
from priamos.learning.criteria import _cube, goal_dimensions, goal_region, grow_known
from priamos.learning.refine_config import RefineConfig
from priamos.learning.regions import ERROR as ERROR_LABEL
from priamos.learning.regions import GOAL as GOAL_LABEL
from priamos.learning.skill import Skill, sensor_of
from priamos.learning.trial_record import TrialRecord, TrialResult
from priamos.learning.user import ABORTED, User

__all__ = [
    "STEP_LIMIT",
    "RefineConfig",
    "TrialRecord",
    "TrialResult",
    "User",
    "refine",
    "refine_trial",
]

# --------------------------------------------------------------------------------------------
# One trial


def _reading(ts: dm_env.TimeStep, skill: Skill, key: str) -> np.ndarray:
    obs = ts.observation
    if not isinstance(obs, dict) or key not in obs:
        keys = list(obs) if isinstance(obs, dict) else type(obs).__name__
        raise KeyError(f"observation: expected key {key!r}, found {keys}")
    y = np.array(obs[key], dtype=np.float64).reshape(-1)
    skill.perception(y)  # checks shape and finiteness
    return y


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
        novel = bool((skill.activations(x) < config.r_min).all())  # Section 6's novelty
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
        act_max = float(skill.activations(x).max())
        rec.states.append(x)
        rec.actions.append(u)
        rec.greedy.append(greedy)
        rec.expected.append(expected)
        rec.activation_max.append(act_max)
        rec.novel.append(novel)
        ts = env.step(u.astype(np.dtype(spec.dtype)))
        rec.readings.append(_reading(ts, skill, observation_key))


def _policy(skill: Skill, rec: TrialRecord) -> Callable[[Sequence[np.ndarray]], np.ndarray]:
    """The skill's policy for a user who looks ahead: C_S's action after the run's readings so
    far followed by `scans` (raw readings, oldest first), with the state built as the run
    builds it (`Skill.state`: reaction time d, perceptual history p). The skill as it is when
    asked: units inserted during the trial count."""

    def policy(scans: Sequence[np.ndarray]) -> np.ndarray:
        return skill.act(skill.state([*rec.readings, *scans]))

    return policy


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


def refine_trial(
    skill: Skill,
    env: dm_env.Environment,
    user: User,
    config: RefineConfig,
    rng: np.random.Generator,
    timestep: dm_env.TimeStep | None = None,
    observation_key: str | None = None,
) -> TrialResult:
    """One trial of Section 6 on `skill`, which is modified in place (see `refine`).

    `observation_key`: the readings the skill acts on; None, its own sensor's."""
    observation_key = observation_key or sensor_of(skill)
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
    watch = getattr(user, "watch", None)
    if watch is not None:
        watch(_policy(skill, rec))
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
        margin = config.widths(skill)["known"]
        if config.known_region == "cube":  # the paper's: the final state alone becomes known
            skill.error.insert(*_cube(p, margin), None)
        else:
            grow_known(skill, p, margin)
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
