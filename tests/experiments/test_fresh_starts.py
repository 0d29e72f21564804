"""Fresh starts stepped as one batch, on MuJoCo's physics with the slipping base: every run's
readings, states, actions, activations, evaluations, rewards and end are those of the same run
alone (`apply_skill_batch` against `apply_skill`, `apply_in_suite_batch` against
`apply_in_suite`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from priamos.experiments.comparison.methods import run_skill, run_skills
from priamos.experiments.replication.fresh_starts import apply_in_suite_batch
from priamos.experiments.suite_skills import apply_in_suite, learn_from_files
from priamos.learning.apply import OUTCOMES, apply_skill
from priamos.learning.apply_batch import apply_skill_batch
from priamos.learning.learn_config import LearnConfig, RBFConfig
from priamos.sim import suite
from priamos.sim.demo_recording import record
from priamos.sim.slip import MECANUM, task_settings

SLIP = task_settings(MECANUM)  # the commands' default base: its draws must repeat too
SEEDS = list(range(40, 52))


@pytest.fixture(scope="module")
def corner_skill(tmp_path_factory):
    path = tmp_path_factory.mktemp("fresh_starts") / "corner_t.hdf5"
    list(record("corner_t", 3, 7, path, task_kwargs=SLIP))
    skill, *_ = learn_from_files([path], "auto", LearnConfig(rbf=RBFConfig(epochs=20)))
    return skill


def _env(seed: int):
    return suite.load("corner_t", {**SLIP, "random": seed, "end_at_goal": False})


def _same_record(a, b) -> None:
    assert a.outcome == b.outcome and a.rewards == b.rewards
    for name in ("readings", "states", "actions", "activations", "evaluations", "final_state"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert a.last_timestep.step_type == b.last_timestep.step_type


@pytest.mark.parametrize("max_steps", [200, 6])
def test_a_batch_of_runs_is_each_run_alone(corner_skill, max_steps):
    # Run 3 is stopped after 4 actions, as a user pressing stop would.
    def stop(run: int, step: int, y: np.ndarray) -> bool:
        return run == 3 and step == 4

    alone = [
        apply_skill(
            corner_skill, _env(s), max_steps=max_steps, stop=lambda k, y, r=r: stop(r, k, y)
        )
        for r, s in enumerate(SEEDS)
    ]
    together = apply_skill_batch(
        corner_skill, [_env(s) for s in SEEDS], max_steps=max_steps, stop=stop
    )
    assert len(together) == len(SEEDS)
    for a, b in zip(alone, together, strict=True):
        _same_record(a, b)
    outcomes = [r.outcome for r in together]
    assert set(outcomes) <= set(OUTCOMES) and "stopped" in outcomes
    assert len({r.steps for r in together}) > 1  # runs dropped out at different passes
    if max_steps == 6:
        assert "step_limit" in outcomes


def test_fresh_starts_give_the_same_results_as_one_at_a_time(corner_skill):
    kwargs = dict(r_min=0.5, paths=True, readings=True, task_kwargs=SLIP)
    alone = apply_in_suite(corner_skill, "corner_t", SEEDS, **kwargs)
    together = apply_in_suite_batch(corner_skill, "corner_t", SEEDS, **kwargs)
    for a, b in zip(alone, together, strict=True):
        assert a.pop("readings").tobytes() == b.pop("readings").tobytes()
    assert json.dumps(alone) == json.dumps(together)
    assert len({r["end"]["kind"] for r in together}) > 1, [r["end"] for r in together]


def test_no_starts_and_a_wrong_sample_period(corner_skill):
    assert apply_in_suite_batch(corner_skill, "corner_t", []) == []
    corner_skill.info["sample_period"], period = 0.5, corner_skill.info["sample_period"]
    try:
        with pytest.raises(ValueError, match="sample period"):
            apply_in_suite_batch(corner_skill, "corner_t", [1])
    finally:
        corner_skill.info["sample_period"] = period


def test_compares_skill_rows_are_the_same_stepped_together(corner_skill):
    alone = [run_skill(corner_skill, _env(s), 60) for s in SEEDS[:6]]
    together = run_skills(corner_skill, [_env(s) for s in SEEDS[:6]], 60)
    assert json.dumps(alone) == json.dumps(together)
