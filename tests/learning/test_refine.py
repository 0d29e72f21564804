"""Refinement (Section 6) on the corridor task with scripted users: each rule, by hand."""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np
import pytest
import torch
from _corridor import Corridor

from priamos.learning import refine as rf
from priamos.learning.adaptation import (
    adapt_network,
    adaptation_rates,
    exploration_spread,
    extend_if_novel,
)
from priamos.learning.criteria import goal_dimensions
from priamos.learning.rbf import RBFNetwork
from priamos.learning.regions import ERROR, GOAL
from priamos.learning.skill import Skill
from priamos.learning.user import ABORTED


class ScriptedUser:
    """Answers from a script; records what it was asked."""

    def __init__(
        self,
        evaluation: float = 0.5,
        abort_at: int | None = None,
        label: str | None = None,
        correct: bool = True,
        resume: bool = True,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.evaluation, self.abort_at, self.label = evaluation, abort_at, label
        self.correct, self.resume_answer, self.rng = correct, resume, rng
        self.asked: list[str] = []

    def begin(self, env):
        self.asked.append("begin")

    def abort(self, step, action):
        return self.abort_at is not None and step >= self.abort_at

    def abort_label(self):
        self.asked.append("label")
        return self.label

    def criterion_correct(self, criterion, action):
        self.asked.append(f"correct:{criterion}")
        return self.correct

    def resume(self, criterion):
        self.asked.append("resume")
        return self.resume_answer

    def evaluate(self):
        self.asked.append("evaluate")
        if self.rng is not None:
            return float(self.rng.choice([-1.0, 1.0, self.rng.uniform(-1, 1), 0.0]))
        return self.evaluation

    def reached(self):
        return False

    def succeeded(self, outcome):
        return outcome == "goal"

    def action_for(self, state):
        return None


def test_adaptation_rates_by_hand():
    rates = adaptation_rates([0.2, 0.7, 0.5], 0.6, eta0=0.5, gamma=0.5)
    # T = 3: gamma^(2, 1, 0); signs of 0.6 - (0.2, 0.7, 0.5) = (+, -, +).
    np.testing.assert_allclose(rates, [0.5 * 0.25, -0.5 * 0.5, 0.5])
    assert adaptation_rates([0.6], 0.6, 0.5, 0.9).tolist() == [0.0]
    with pytest.raises(ValueError, match="finite"):
        adaptation_rates([np.nan], 0.1, 0.5, 0.9)


def test_config_names_the_bad_setting():
    with pytest.raises(ValueError, match=r"r_min.*1.5"):
        rf.RefineConfig(r_min=1.5)
    with pytest.raises(ValueError, match="gamma"):
        rf.RefineConfig(gamma=0.0)
    with pytest.raises(ValueError, match="explore_max"):
        rf.RefineConfig(explore_max=(0.1, 0.1, 0.1), explore_min=(0.2, 0, 0))
    with pytest.raises(ValueError, match="max_resumes"):
        rf.RefineConfig(max_resumes=-1)


def test_known_state_inserts_nothing_far_state_one_unit_with_the_paper_width():
    net = RBFNetwork([[0.0, 0.0], [1.0, 0.0]], [0.5, 0.5], [[0.1], [0.3]])
    assert not extend_if_novel(net, np.array([0.9, 0.0]), r_min=0.5, delta=0.5)
    assert net.n_units == 2
    x = np.array([3.0, 0.0])  # 2 from the nearest centre (1, 0)
    assert extend_if_novel(net, x, r_min=0.5, delta=0.5)
    assert net.n_units == 3
    np.testing.assert_allclose(net.widths[-1].item(), 2.0 / math.sqrt(-math.log(0.5)))
    np.testing.assert_allclose(net.weights[-1].detach().numpy(), [0.3])  # the nearest unit's
    with torch.no_grad():  # the nearest centre sees the new unit with activation delta
        np.testing.assert_allclose(net.activations([1.0, 0.0])[0, -1].item(), 0.5)
    assert not extend_if_novel(net, x + 0.01, r_min=0.5, delta=0.5)  # now known


def test_adaptation_moves_toward_a_better_action_and_away_after_a_worse_one():
    net = RBFNetwork([[0.0], [1.0]], [0.4, 0.4], [[0.0], [0.0]], [-1.0], [1.0])
    x, u = np.array([[0.0]]), np.array([[0.2]])
    better = copy.deepcopy(net)
    adapt_network(better, x, u, adaptation_rates([0.3], 0.8, 0.5, 0.9))
    worse = copy.deepcopy(net)
    adapt_network(worse, x, u, adaptation_rates([0.3], -0.5, 0.5, 0.9))
    with torch.no_grad():
        before, up, down = (float(n(x)[0, 0]) for n in (net, better, worse))
    assert before < up < 0.2 and down < before
    with torch.no_grad():  # local: the far unit hardly moves
        assert abs(float(better(np.array([[1.0]]))[0, 0])) < 0.01


def test_exploration_spread_falls_as_the_critic_rises():
    cfg = rf.RefineConfig()
    spreads = [exploration_spread(r, cfg, (-1.0, 1.0), [0, 1, 2]) for r in (-1, 0, 0.5, 1)]
    for a, b in itertools.pairwise(spreads):
        assert (b <= a).all() and (b < a).any()
    np.testing.assert_allclose(spreads[0], cfg.explore_max)
    np.testing.assert_allclose(spreads[-1], cfg.explore_min)
    off = rf.RefineConfig(explore=False)
    assert not exploration_spread(-1.0, off, (-1.0, 1.0), [0, 2]).any()


def run(skill, user, seed=0, **kw):
    cfg = rf.RefineConfig(seed=seed, **kw)
    refined = copy.deepcopy(skill)
    result = rf.refine_trial(refined, Corridor(seed=seed), user, cfg, np.random.default_rng(seed))
    return refined, result


def test_rule_1_abort_labels_insert_goal_and_error_regions(corridor_skill):
    skill, _ = corridor_skill
    for label, rows in ((GOAL, "goal"), (ERROR, "error"), (None, None)):
        user = ScriptedUser(abort_at=3, label=label)
        refined, res = run(skill, user, explore=False)
        assert res.outcome == ABORTED and res.steps == 3 and "label" in user.asked
        final = refined.perception(res.record.readings[-1])
        assert res.t_S == (label == GOAL) and res.e_S == (label == ERROR)
        if rows == "goal":
            assert refined.at_goal(res.record.readings[-1])
            assert len(refined.goal) == len(skill.goal) + 1
        if rows == "error":
            assert refined.in_error(res.record.readings[-1])
            assert refined.error.classify(final) == ERROR and len(refined.error) == 2
        if rows is None:
            assert len(refined.goal) == len(skill.goal) and len(refined.error) == len(skill.error)


def test_rule_2_right_criterion_adapts_wrong_one_is_corrected_and_the_run_resumes(
    corridor_skill,
):
    skill, _ = corridor_skill
    _, right = run(skill, ScriptedUser(correct=True), explore=False, extend=False)
    assert right.outcome == "goal" and right.t_S == 0 and right.resumes == 0
    user = ScriptedUser(correct=False, resume=True)
    refined, wrong = run(skill, user, explore=False, extend=False, max_resumes=2)
    # Every wrong firing of t_S got an exclusion and the run went on, until the resumes ran out.
    assert wrong.t_S == 3 and wrong.resumes == 2 and user.asked.count("resume") == 2
    assert wrong.steps > right.steps
    stopped = [e for e in wrong.record.events if e["kind"] == "goal_fired"]
    assert len(stopped) == 3 and not any(e["correct"] for e in stopped)
    assert None in refined.goal.labels  # unlabelled regions exclude the states
    refused = ScriptedUser(correct=False, resume=False)
    _, no_resume = run(skill, refused, explore=False, extend=False)
    assert no_resume.t_S == 1 and no_resume.resumes == 0 and no_resume.steps == right.steps


def test_wrong_error_criterion_grows_the_known_states(corridor_skill):
    skill, _ = corridor_skill
    # Starting against the back wall: e_S fires at once (see test_apply).
    env = Corridor(seed=1, start=(0.2, 0.21))
    refined = copy.deepcopy(skill)
    user = ScriptedUser(correct=False, resume=False)
    cfg = rf.RefineConfig(known_region="grow")
    res = rf.refine_trial(refined, env, user, cfg, np.random.default_rng(0))
    assert res.outcome == "error" and res.e_S == 1
    y0 = res.record.readings[0]
    assert skill.in_error(y0) and not refined.in_error(y0)
    assert len(refined.error) == len(skill.error)  # grown, not a new cube


def test_wrong_error_criterion_with_the_papers_cube_makes_only_that_state_known(corridor_skill):
    skill, _ = corridor_skill
    grown, cubed = copy.deepcopy(skill), copy.deepcopy(skill)
    for refined, how in ((grown, "grow"), (cubed, "cube")):
        user = ScriptedUser(correct=False, resume=False)
        env = Corridor(seed=1, start=(0.2, 0.21))  # against the back wall: e_S fires at once
        cfg = rf.RefineConfig(known_region=how)
        res = rf.refine_trial(refined, env, user, cfg, np.random.default_rng(0))
        assert res.outcome == "error" and res.e_S == 1
    first = res.record.readings[0]
    assert skill.in_error(first) and not grown.in_error(first) and not cubed.in_error(first)
    assert len(grown.error) == len(skill.error)
    assert len(cubed.error) == len(skill.error) + 1 and cubed.error.labels[-1] is None
    # A state as the corrected one but, on one sensor, at the far edge of the demonstrated
    # interval: known once the interval grew over both, still an error beside the paper's cube.
    y0 = skill.perception(first)
    lo, hi = skill.error.lo[0], skill.error.hi[0]
    margin = cfg.widths(skill)["known"]
    inside = (y0 >= lo) & (y0 <= hi)
    far = np.where(y0 - lo > hi - y0, lo + 1e-6, hi - 1e-6)
    j = int(np.argmax(np.where(inside, np.abs(far - y0), -1.0)))
    assert inside[j] and abs(far[j] - y0[j]) > margin
    between = y0.copy()
    between[j] = far[j]
    assert grown.error.classify(between) is None
    assert cubed.error.classify(between) == ERROR


@pytest.mark.parametrize("bad", ["box", None])
def test_an_unknown_known_region_is_named(bad):
    with pytest.raises(ValueError, match="known_region"):
        rf.RefineConfig(known_region=bad)


def test_rule_3_critic_moves_toward_the_evaluation_when_control_is_adapted(corridor_skill):
    skill, _ = corridor_skill
    refined, res = run(skill, ScriptedUser(evaluation=1.0), extend=False)
    x = res.record.arrays()["states"][-1]
    assert refined.evaluate(x) > skill.evaluate(x)
    assert not torch.equal(refined.control.weights, skill.control.weights)
    kept, _ = run(skill, ScriptedUser(evaluation=1.0), extend=False, adapt=False)
    assert torch.equal(kept.critic.weights, skill.critic.weights)
    assert torch.equal(kept.control.weights, skill.control.weights)


def test_refine_is_reproducible_never_modifies_its_input_and_saves(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    before = copy.deepcopy(skill)

    def trials():
        return rf.refine(
            skill,
            lambda k: Corridor(seed=40 + k, start=(0.2, 1.6)),
            ScriptedUser(abort_at=6, label=GOAL),
            3,
            rf.RefineConfig(seed=5),
        )

    a, ra = trials()
    b, rb = trials()
    assert [r.row() for r in ra] == [r.row() for r in rb]
    for k, v in a.control.to_tensors().items():
        assert torch.equal(v, b.control.to_tensors()[k])
    assert torch.equal(skill.control.weights, before.control.weights)
    assert skill.goal == before.goal and skill.error == before.error
    aborted = sum(r.outcome == ABORTED for r in ra)
    assert aborted >= 1 and sum(r.t_S for r in ra) == aborted  # each labelled a goal state
    assert len(a.goal) == len(skill.goal) + aborted
    path = tmp_path / "refined.safetensors"
    a.save(path)
    loaded = Skill.load(path)
    assert loaded.control.n_units == a.control.n_units and loaded.goal == a.goal
    assert loaded.error == a.error and loaded.info["refined"]["trials"] == 3
    assert loaded.control.n_units == skill.control.n_units + sum(r.C_S for r in ra)


def test_far_start_inserts_units_in_both_networks(corridor_skill):
    skill, _ = corridor_skill
    # Sideways offset far off the demonstrated centre line: states no demonstration showed.
    env = Corridor(seed=3, start=(0.5, 0.6))
    env.reset = _offset_reset(env, y=0.4)
    refined = copy.deepcopy(skill)
    # e_S fires at once there; the user says the robot is fine, e_S learns the states between
    # (the grown interval: with the paper's cube e_S fires again a step later), it goes on.
    user = ScriptedUser(correct=False)
    cfg = rf.RefineConfig(known_region="grow")
    res = rf.refine_trial(refined, env, user, cfg, np.random.default_rng(0))
    assert res.e_S >= 1 and res.steps > 0
    assert res.C_S >= 1 and res.r_S >= 1
    assert refined.control.n_units == skill.control.n_units + res.C_S
    assert refined.critic.n_units == skill.critic.n_units + res.r_S
    assert sum(e["kind"] == "unit_C_S" for e in res.record.events) == res.C_S


def _offset_reset(env, y):
    original = env.reset

    def reset():
        original()
        env.y = y
        import dm_env

        return dm_env.restart(env._obs())

    return reset


def test_no_nan_after_many_trials_of_random_verdicts(corridor_skill):
    skill, _ = corridor_skill
    rng = np.random.default_rng(0)
    refined = copy.deepcopy(skill)
    cfg = rf.RefineConfig(max_steps=15, seed=0)
    for k in range(200):
        user = ScriptedUser(
            rng=rng,
            abort_at=int(rng.integers(1, 15)) if rng.random() < 0.3 else None,
            label=[GOAL, ERROR, None][int(rng.integers(3))],
            correct=bool(rng.random() < 0.5),
        )
        start = (0.2, 3.0) if k % 2 else (0.5, 1.0)
        rf.refine_trial(refined, Corridor(seed=k, start=start), user, cfg, rng)
    for net in (refined.control, refined.critic):
        for t in net.to_tensors().values():
            assert torch.isfinite(t).all()
        w = net.weights.detach()
        n0 = (skill.control if net is refined.control else skill.critic).n_units
        w0 = (skill.control if net is refined.control else skill.critic).weights.detach()
        # No step carried a weight past the bounds (or past where training had left it).
        assert (w[:n0] >= torch.minimum(net.out_lo, w0)).all()
        assert (w[:n0] <= torch.maximum(net.out_hi, w0)).all()
        assert (w[n0:] >= net.out_lo).all() and (w[n0:] <= net.out_hi).all()
    for regions in (refined.goal, refined.error):
        assert not np.isnan(regions.lo).any() and not np.isnan(regions.hi).any()


def test_regions_t_s_gains_use_its_own_dimensions(corridor_skill):
    skill, _ = corridor_skill
    dims = goal_dimensions(skill)
    assert dims and set(dims) < set(range(len(skill.sensors)))  # the greedy choice, not all
    user = ScriptedUser(abort_at=3, label=GOAL)
    refined, res = run(skill, user, explore=False)
    lo, hi = refined.goal.lo[0], refined.goal.hi[0]  # the newest region comes first
    free = [i for i in range(len(skill.sensors)) if i not in dims]
    assert np.isfinite(lo[dims]).all() and np.isinf(lo[free]).all() and np.isinf(hi[free]).all()
    final = refined.perception(res.record.readings[-1])
    np.testing.assert_allclose(hi[dims] - final[dims], 0.15)


def test_goal_region_from_the_run_tells_the_goal_from_the_run(corridor_skill):
    skill, _ = corridor_skill
    user = ScriptedUser(abort_at=6, label=GOAL)
    refined, res = run(skill, user, explore=False, extend=False, goal_from_run=True)
    assert res.t_S == 1
    percepts = [refined.perception(y) for y in res.record.readings]
    newest = refined.goal.lo[0], refined.goal.hi[0]
    inside = [bool(np.all((p >= newest[0]) & (p <= newest[1]))) for p in percepts]
    assert inside[-1]  # the state the user called a goal
    assert not any(inside[:-2])  # the run's earlier states, a noise step aside, are not


def test_regions_t_s_gains_bound_the_goal_dimensions_or_all(corridor_skill):
    import copy

    from priamos.learning.refine import RefineConfig, _region_dims

    skill = copy.deepcopy(corridor_skill[0])
    assert _region_dims(skill, RefineConfig()) == goal_dimensions(skill)
    assert _region_dims(skill, RefineConfig(region_dims="all")) is None
    with pytest.raises(ValueError, match="region_dims"):
        RefineConfig(region_dims="some")


def test_widths_come_from_the_skill_unless_set(corridor_skill):
    from priamos.learning.refine import RefineConfig

    skill = corridor_skill[0]
    built = skill.info["criteria"]
    w = RefineConfig().widths(skill)
    assert w["goal"] == built["goal_half_width"] and w["known"] == built["error_margin"]
    assert w["error"] == built["sensor_resolution"]  # the state the user named, and no more
    w = RefineConfig(goal_half_width=0.3, error_half_width=0.2, known_margin=0.4).widths(skill)
    assert (w["goal"], w["error"], w["known"]) == (0.3, 0.2, 0.4)
