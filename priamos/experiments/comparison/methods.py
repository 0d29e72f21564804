"""The methods of a comparison, from one seed's demonstrations: the skill as learned
(`rbf`), refined (`rbf+refine`), behaviour cloning (`bc-mlp`), with DAgger (`bc-mlp+dagger`)
and PPO (`ppo`), each run from the same evaluation starts; `compare_task` is one seed in one
task, every method from scratch."""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from priamos.data import demos
from priamos.data.sensors import sensor_setting
from priamos.experiments.anatomy.ends import end_object
from priamos.experiments.baselines import ppo as ppo_baseline
from priamos.experiments.baselines.bc_mlp import BCPolicy, MLPConfig
from priamos.experiments.baselines.dagger import DAgger
from priamos.experiments.comparison.config import (
    LEARNED_IN,
    PPO_OFFSET,
    START_OFFSET,
    CompareConfig,
)
from priamos.experiments.replication import DEMONSTRATIONS
from priamos.experiments.runs.scratch import scratch_folder
from priamos.experiments.suite_refinement import refine_in_suite, trial_seed
from priamos.experiments.suite_skills import (
    allowed_sensors,
    learn_from_files,
    sensor_task_kwargs,
    with_sensor_bounds,
)
from priamos.learning.apply import apply_skill
from priamos.learning.apply_batch import apply_skill_batch
from priamos.learning.pipeline import LearnConfig, TrainingSet, training_set
from priamos.learning.preprocess import action_norm
from priamos.learning.skill import Skill, sensor_of
from priamos.learning.skill_anatomy import known_distance, skill_side
from priamos.sim import demo_recording as recording
from priamos.sim import suite
from priamos.sim.run_end import end_facts, succeeded
from priamos.sim.teacher import TEACHERS, ScriptedTeacher
from priamos.sim.users import SimulatedUser, UserConfig
from priamos.sim.users.simulated import WATCHING_HORIZON

# --------------------------------------------------------------------------------------------
# Demonstrations, skill and training set


def demonstrations(
    task: str,
    seed: int,
    folder: Path,
    config: LearnConfig,
    sensor: str = "sonar",
    task_kwargs: dict | None = None,
):
    """Record the skill's demonstrations (in a task set by `task_kwargs` too), learn the skill
    and the training set from them.

    Returns (skill, training set, number of demonstrations); the training set is exactly what
    C_S was learned from (the same files, allowed sensors and settings).
    """
    learned_in = LEARNED_IN[task]
    path = folder / f"{learned_in}.hdf5"
    if not path.exists():
        count = DEMONSTRATIONS[learned_in]
        kwargs = {**(task_kwargs or {}), **sensor_setting(sensor)}
        list(recording.record(learned_in, count, seed, path, task_kwargs=kwargs))
    skill, _, _, _ = learn_from_files([path], "auto", config, sensor=sensor)
    demo_set = demos.load(path)
    A, _ = allowed_sensors([demo_set], "auto", sensor)
    pairs = [(e.readings(sensor), e.actions) for e in demo_set.episodes]
    data = training_set(pairs, A, with_sensor_bounds(config, sensor))
    if data.sensors != skill.sensors or data.actions != skill.actions:
        raise RuntimeError("the training set and the skill disagree on sensors or actions")
    return skill, data, len(demo_set.episodes)


# --------------------------------------------------------------------------------------------
# Running a method from the starts


def _env(task: str, env_seed: int, skill: Skill, config: CompareConfig):
    """The task from `env_seed`'s start, on the comparison's base, observing the skill's sensor."""
    kwargs = {
        **sensor_task_kwargs(skill, config.task_kwargs),
        "random": int(env_seed),
        "end_at_goal": False,
    }
    return suite.load(task, kwargs)


def _outcome_row(
    env, outcome: str, steps: int, seen_goal: bool, side: dict[str, Any]
) -> dict[str, Any]:
    """One start's row; `end` is its failure anatomy (`priamos.experiments.anatomy.ends`), `side`
    the
    skill's half of it."""
    info = suite.privileged(env)
    in_goal, collision = bool(info["success"]), bool(info["collision"])
    return {
        "success": succeeded(outcome, in_goal, collision),
        "reached": in_goal or seen_goal,
        "collision": collision,
        "steps": int(steps),
        "outcome": outcome,
        "end": end_object(outcome, steps, side, end_facts(env)),
    }


def _policy_side(skill: Skill, states: list[np.ndarray]) -> dict[str, Any]:
    """The skill's half of a policy's end: how new its states were to C_S (no e_S to fire)."""
    x = np.asarray(states, dtype=np.float64).reshape(-1, skill.control.n_inputs)
    novel = int(skill.control.is_novel(x, 0.5).sum()) if len(x) else 0
    return {
        "novel_steps": novel,
        "known_distance": known_distance(skill.control.centers.detach().numpy(), x),
    }


def run_skill(skill: Skill, env, max_steps: int) -> dict[str, Any]:
    """The skill as `priamos.learning.apply.apply_skill` runs it (t_S, e_S, C_S), no exploration."""
    seen = []

    def watch(step: int, y: np.ndarray) -> bool:
        seen.append(bool(suite.privileged(env)["success"]))
        return False

    record = apply_skill(skill, env, max_steps=max_steps, stop=watch)
    side = skill_side(
        skill, record.outcome, record.readings[-1], record.states, int(record.novel(0.5).sum())
    )
    return _outcome_row(env, record.outcome, record.steps, any(seen), side)


def run_skills(skill: Skill, envs: Sequence[Any], max_steps: int) -> list[dict[str, Any]]:
    """`run_skill` in each of `envs`, the runs stepped as one batch
    (`priamos.learning.apply_batch`): the same rows, at less cost."""
    seen: list[list[bool]] = [[] for _ in envs]

    def watch(run: int, step: int, y: np.ndarray) -> bool:
        seen[run].append(bool(suite.privileged(envs[run])["success"]))
        return False

    records = apply_skill_batch(skill, envs, max_steps=max_steps, stop=watch)
    rows = []
    for env, record, looked in zip(envs, records, seen, strict=True):
        novel = int(record.novel(0.5).sum())
        side = skill_side(skill, record.outcome, record.readings[-1], record.states, novel)
        rows.append(_outcome_row(env, record.outcome, record.steps, any(looked), side))
    return rows


def run_policy(
    act: Callable[[np.ndarray], np.ndarray],
    skill: Skill,
    env,
    max_steps: int,
) -> dict[str, Any]:
    """A policy on x(t) = skill.state(history), stopped by the skill's t_S (or the episode)."""
    lo, hi = env.action_spec().minimum, env.action_spec().maximum
    ts = env.reset()
    key = sensor_of(skill)
    history = [np.asarray(ts.observation[key], dtype=np.float64)]
    seen = False
    steps = 0
    states = []
    while True:
        if skill.at_goal(history[-1]):
            outcome = "goal"
        elif ts.last():
            outcome = "episode_end"
        elif steps >= max_steps:
            outcome = "step_limit"
        else:
            outcome = ""
        if outcome:
            break
        seen |= bool(suite.privileged(env)["success"])
        states.append(skill.state(history))
        ts = env.step(np.clip(act(states[-1]), lo, hi))
        steps += 1
        history.append(np.asarray(ts.observation[key], dtype=np.float64))
    return _outcome_row(env, outcome, steps, seen, _policy_side(skill, states))


def evaluate(
    task: str, seed: int, config: CompareConfig, run: Callable, skill: Skill
) -> list[dict]:
    """`run(env)` from each of the seed's evaluation starts (observing the skill's sensor)."""
    return [
        run(_env(task, trial_seed(seed, START_OFFSET + j), skill, config))
        for j in range(config.starts)
    ]


def evaluate_skill(task: str, seed: int, config: CompareConfig, skill: Skill) -> list[dict]:
    """`evaluate` with `run_skill`, the starts stepped as one batch (`run_skills`)."""
    envs = [
        _env(task, trial_seed(seed, START_OFFSET + j), skill, config) for j in range(config.starts)
    ]
    return run_skills(skill, envs, config.max_steps)


def evaluate_policy(task: str, seed: int, config: CompareConfig, act: Callable, skill: Skill):
    """`run_policy` with `act` (stopped by the skill's t_S) from each evaluation start."""
    return evaluate(
        task, seed, config, lambda env: run_policy(act, skill, env, config.max_steps), skill
    )


# --------------------------------------------------------------------------------------------
# The methods


def bc_policy(data: TrainingSet, config: MLPConfig) -> BCPolicy:
    return BCPolicy(
        data.states.shape[1], data.actions, data.n_actions, data.action_lo, data.action_hi, config
    )


def expert(task: str) -> Callable[[Any], np.ndarray]:
    """The scripted teacher as an expert (no hesitation, wrong key or reaction time), reading
    the privileged pose; reset at the first call of each new run."""
    config = dataclasses.replace(
        TEACHERS[task], hesitation_probability=0.0, wrong_move_probability=0.0, reaction_time=0
    )
    teacher = ScriptedTeacher(config, np.random.default_rng(0))
    current: list[Any] = [None]

    def label(env) -> np.ndarray:
        if current[0] is not env or env.physics.data.time == 0.0:
            teacher.reset(env)
            current[0] = env
        return teacher.act(env, env.action_spec().maximum)

    return label


def _mlp_config(config: CompareConfig, seed: int) -> MLPConfig:
    return dataclasses.replace(config.mlp, seed=int(seed))


def method_rbf(skill, data, task, seed, config, n_demos) -> dict:
    runs = evaluate_skill(task, seed, config, skill)
    return {"runs": runs, "demonstrations": n_demos, "teacher_labels": 0, "user_evaluations": 0}


def _watching_user() -> SimulatedUser:
    """The replication's simulated user: judges e_S over the skill's next seconds."""
    return SimulatedUser(UserConfig(horizon=WATCHING_HORIZON))


def method_rbf_refine(skill, data, task, seed, config, n_demos) -> dict:
    rcfg = dataclasses.replace(config.refine, seed=int(seed))
    refined, trials = refine_in_suite(
        copy.deepcopy(skill),
        task,
        config.trials,
        seed,
        SimulatedUser(UserConfig(horizon=WATCHING_HORIZON)),
        rcfg,
        task_kwargs=config.task_kwargs,
    )
    runs = evaluate_skill(task, seed, config, refined)
    return {
        "runs": runs,
        "demonstrations": n_demos,
        "teacher_labels": 0,
        "user_evaluations": len(trials),
        "trials": [t.row() for t in trials],
    }


def method_bc(skill, data, task, seed, config, n_demos) -> dict:
    policy = bc_policy(data, _mlp_config(config, seed))
    losses = policy.train(data.states, data.control_targets)
    runs = evaluate_policy(task, seed, config, policy.act, skill)
    return {
        "runs": runs,
        "demonstrations": n_demos,
        "teacher_labels": 0,
        "user_evaluations": 0,
        "training_samples": policy.samples,
        "final_loss": losses[-1] if losses else None,
    }


def method_dagger(skill, data, task, seed, config, n_demos) -> dict:
    weights = np.asarray(skill.action_weights)
    delta_R = config.learn.delta_R

    def keep(u: np.ndarray) -> bool:  # the filter C_S's targets passed: no null actions
        return bool(action_norm(u[None], weights, skill.actions)[0] > delta_R)

    learner = DAgger(bc_policy(data, _mlp_config(config, seed)), data.states, data.control_targets)
    learner.build()
    label = expert(task)
    for k in range(config.trials):  # the refinement trials' starts
        learner.rollout(
            _env(task, trial_seed(seed, k), skill, config),
            skill.state,
            label,
            skill.at_goal,
            config.max_steps,
            keep,
            sensor_of(skill),
        )
        learner.train()
    runs = evaluate_policy(task, seed, config, learner.act, skill)
    return {
        "runs": runs,
        "demonstrations": n_demos,
        "teacher_labels": learner.labels_asked,
        "teacher_labels_kept": learner.labels_kept,
        "user_evaluations": 0,
        "training_samples": learner.policy.samples,
    }


def method_ppo(skill, data, task, seed, config, n_demos) -> dict:
    missing = ppo_baseline.available()
    if missing is not None:
        return {"skipped": missing}

    def episode_seed(k: int) -> int:
        return trial_seed(seed, k if k < config.trials else PPO_OFFSET + k)

    env = ppo_baseline.make_env(
        task,
        skill,
        lambda: SimulatedUser(UserConfig(horizon=WATCHING_HORIZON)),
        episode_seed,
        config.max_steps,
        task_kwargs=config.task_kwargs,
    )
    learner = ppo_baseline.PPOLearner(env, dataclasses.replace(config.ppo, seed=int(seed)))
    learner.build()
    curve = []
    for c in config.checkpoints():
        used = learner.train(c)
        runs = evaluate_policy(task, seed, config, learner.act, skill)
        curve.append({"runs_used": used, "runs": runs})
    return {
        "runs": curve[-1]["runs"],
        "curve": curve,
        "demonstrations": n_demos,  # for the sensors of x(t) and for t_S only, no actions
        "teacher_labels": 0,
        "user_evaluations": curve[-1]["runs_used"],
        "mean_evaluation": float(np.mean(env.evaluations)) if env.evaluations else None,
    }


METHOD_FUNCTIONS: dict[str, Callable[..., dict]] = {
    "rbf": method_rbf,
    "rbf+refine": method_rbf_refine,
    "bc-mlp": method_bc,
    "bc-mlp+dagger": method_dagger,
    "ppo": method_ppo,
}


def compare_task(seed: int, task: str, config: CompareConfig) -> dict[str, Any]:
    """One seed in one task, every method from scratch; deterministic for (seed, task, config).

    Returns a JSON-safe dict: per method the per-start rows (success, reached, collision,
    steps, outcome), what it used (demonstrations, teacher labels, user evaluations) and the
    seconds it took.
    """
    torch.set_num_threads(1)  # small tensors; one thread keeps sums in one order everywhere
    out: dict[str, Any] = {"seed": int(seed), "task": task, "methods": {}}
    with scratch_folder("compare") as tmp:
        skill, data, n_demos = demonstrations(
            task, seed, Path(tmp), config.learn, config.sensor, config.task_kwargs
        )
    out["training_set"] = {
        "samples": data.n_samples,
        "sensors": data.sensors,
        "actions": data.actions,
        "demonstrations": n_demos,
    }
    for name in config.methods:
        start = time.perf_counter()
        torch.manual_seed(seed)  # PPO and anything else drawing from torch's global generator
        result = METHOD_FUNCTIONS[name](skill, data, task, seed, config, n_demos)
        result["seconds"] = round(time.perf_counter() - start, 2)
        out["methods"][name] = result
    return out
