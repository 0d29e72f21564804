"""`priamos compare`: the paper's method against what a researcher would use instead.

Per seed and task, from the same demonstration files (recorded as `priamos replicate` does: 10
in the T corner, 2 for docking; the corner skill serves corner_t and, unknown to it, corner_l):
- `rbf`: the skill as learned, no refinement;
- `rbf+refine`: after the refinement trials (4, the paper's) with the simulated user, as
  `priamos refine` runs them (`experiments.refine.refine_in_suite`), exploration off after;
- `bc-mlp`: a small torch MLP trained on C_S's training set (`learning.pipeline.training_set`:
  the same states x(t) = y(t-d) over the same selected sensors, the same relevant actions);
- `bc-mlp+dagger`: that MLP with DAgger relabelling by the scripted teacher over as many runs as
  the refinement had trials, from the same start poses (an upper reference: a teacher in the
  loop, which the paper's user is not);
- `ppo`: stable-baselines3's PPO from the user's evaluation alone (optional extra `[rl]`),
  measured after as many runs as the refinement used and at checkpoints up to a budget.

The same observation for all (the sonar, as x(t) over the skill's selected sensors), the same
1 s sample period, the same starts (`replicate.trial_seed(seed, 100 + j)`), the task not ending at
the goal. Termination: the skill's t_S and e_S for rbf; the MLPs and PPO are given the same
skill's t_S (an action regressor has no stop of its own) and no e_S, which can only end a run as
a failure; otherwise a collision or the time limit ends the run. Success: the method's own stop
(t_S) ended the run with the true pose in the goal region and no collision.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from contextlib import closing
from pathlib import Path
from typing import Any

import numpy as np

from experiments import interrupts
from experiments.anatomy import COLUMNS, count_columns
from experiments.backends import Backend, run_tasks
from experiments.baselines import ppo as ppo_baseline
from experiments.baselines.bc_mlp import BCPolicy, MLPConfig
from experiments.baselines.dagger import DAgger
from experiments.files import umask, write_json_atomic, write_text_atomic
from experiments.replicate import DEMONSTRATIONS, trial_seed, versions, wilson
from learning.pipeline import LearnConfig, TrainingSet, training_set
from learning.refine import RefineConfig
from learning.skill import Skill

METHODS = ("rbf", "rbf+refine", "bc-mlp", "bc-mlp+dagger", "ppo")
TASKS = ("corner_t", "corner_l", "docking")
LEARNED_IN = {"corner_t": "corner_t", "corner_l": "corner_t", "docking": "docking"}
START_OFFSET = 100  # evaluation start j of a seed: trial_seed(seed, 100 + j), as replicate's
PPO_OFFSET = 1000  # PPO's training runs past the refinement's trials: trial_seed(seed, 1000 + k)


@dataclasses.dataclass(frozen=True)
class CompareConfig:
    """Every setting of one comparison (per seed and task the same)."""

    tasks: tuple[str, ...] = TASKS
    methods: tuple[str, ...] = METHODS
    starts: int = 20
    trials: int = 4  # refinement trials = DAgger rounds = PPO's first checkpoint
    ppo_runs: int = 100  # PPO's budget of runs (the 2000 as an option)
    max_steps: int = 200
    learn: LearnConfig = dataclasses.field(default_factory=LearnConfig)
    refine: RefineConfig = dataclasses.field(default_factory=RefineConfig)
    mlp: MLPConfig = dataclasses.field(default_factory=MLPConfig)
    ppo: ppo_baseline.PPOConfig = dataclasses.field(default_factory=ppo_baseline.PPOConfig)

    def __post_init__(self) -> None:
        bad = [t for t in self.tasks if t not in LEARNED_IN]
        if bad or not self.tasks:
            raise ValueError(f"--tasks: expected some of {list(TASKS)}, got {list(self.tasks)}")
        bad = [m for m in self.methods if m not in METHODS]
        if bad or not self.methods:
            raise ValueError(
                f"--methods: expected some of {list(METHODS)}, got {list(self.methods)}"
            )
        for name in ("starts", "trials", "ppo_runs", "max_steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"--{name.replace('_', '-')}: expected an integer >= 1, got {v}")
        if self.ppo_runs < self.trials:
            raise ValueError(
                f"--ppo-runs: expected at least --trials ({self.trials}), got {self.ppo_runs}"
            )

    def checkpoints(self) -> list[int]:
        """PPO is measured after this many runs: the refinement's, then up to the budget."""
        b = self.ppo_runs
        return sorted({self.trials, max(self.trials, b // 4), max(self.trials, b // 2), b})


# --------------------------------------------------------------------------------------------
# Demonstrations, skill and training set


def demonstrations(task: str, seed: int, folder: Path, config: LearnConfig):
    """Record the skill's demonstrations, learn the skill and the training set from them.

    Returns (skill, training set, number of demonstrations); the training set is exactly what
    C_S was learned from (the same files, allowed sensors and settings).
    """
    from experiments.learn import allowed_sensors, learn_from_files
    from priamos_mj import demos
    from priamos_mj.recording import record

    learned_in = LEARNED_IN[task]
    path = folder / f"{learned_in}.hdf5"
    if not path.exists():
        list(record(learned_in, DEMONSTRATIONS[learned_in], seed, path))
    skill, _, _, _ = learn_from_files([path], "auto", config)
    demo_set = demos.load(path)
    A, _ = allowed_sensors([demo_set], "auto")
    pairs = [(e.sonar, e.actions) for e in demo_set.episodes]
    data = training_set(pairs, A, config)
    if data.sensors != skill.sensors or data.actions != skill.actions:
        raise RuntimeError("the training set and the skill disagree on sensors or actions")
    return skill, data, len(demo_set.episodes)


# --------------------------------------------------------------------------------------------
# Running a method from the starts


def _env(task: str, env_seed: int):
    from priamos_mj import suite

    return suite.load(task, {"random": int(env_seed), "end_at_goal": False})


def _outcome_row(
    env, outcome: str, steps: int, seen_goal: bool, side: dict[str, Any]
) -> dict[str, Any]:
    """One start's row; `end` is its failure anatomy (`experiments.anatomy`), `side` the
    skill's half of it."""
    from experiments.anatomy import end_object
    from priamos_mj import suite
    from priamos_mj.run_end import end_facts

    info = suite.privileged(env)
    in_goal, collision = bool(info["success"]), bool(info["collision"])
    return {
        "success": outcome == "goal" and in_goal and not collision,
        "reached": in_goal or seen_goal,
        "collision": collision,
        "steps": int(steps),
        "outcome": outcome,
        "end": end_object(outcome, steps, side, end_facts(env)),
    }


def _policy_side(skill: Skill, states: list[np.ndarray]) -> dict[str, Any]:
    """The skill's half of a policy's end: how new its states were to C_S (no e_S to fire)."""
    from learning.anatomy import known_distance

    x = np.asarray(states, dtype=np.float64).reshape(-1, skill.control.n_inputs)
    novel = int(skill.control.is_novel(x, 0.5).sum()) if len(x) else 0
    return {
        "novel_steps": novel,
        "known_distance": known_distance(skill.control.centers.detach().numpy(), x),
    }


def run_skill(skill: Skill, env, max_steps: int) -> dict[str, Any]:
    """The skill as `learning.apply.apply_skill` runs it (t_S, e_S, C_S), no exploration."""
    from learning.anatomy import skill_side
    from learning.apply import apply_skill
    from priamos_mj import suite

    seen = []

    def watch(step: int, y: np.ndarray) -> bool:
        seen.append(bool(suite.privileged(env)["success"]))
        return False

    record = apply_skill(skill, env, max_steps=max_steps, stop=watch)
    side = skill_side(
        skill, record.outcome, record.readings[-1], record.states, int(record.novel(0.5).sum())
    )
    return _outcome_row(env, record.outcome, record.steps, any(seen), side)


def run_policy(
    act: Callable[[np.ndarray], np.ndarray],
    skill: Skill,
    env,
    max_steps: int,
) -> dict[str, Any]:
    """A policy on x(t) = skill.state(history), stopped by the skill's t_S (or the episode)."""
    from priamos_mj import suite

    lo, hi = env.action_spec().minimum, env.action_spec().maximum
    ts = env.reset()
    history = [np.asarray(ts.observation["sonar"], dtype=np.float64)]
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
        history.append(np.asarray(ts.observation["sonar"], dtype=np.float64))
    return _outcome_row(env, outcome, steps, seen, _policy_side(skill, states))


def evaluate(task: str, seed: int, config: CompareConfig, run: Callable) -> list[dict]:
    """`run(env)` from each of the seed's evaluation starts."""
    return [run(_env(task, trial_seed(seed, START_OFFSET + j))) for j in range(config.starts)]


def evaluate_policy(task: str, seed: int, config: CompareConfig, act: Callable, skill: Skill):
    """`run_policy` with `act` (stopped by the skill's t_S) from each evaluation start."""
    return evaluate(task, seed, config, lambda env: run_policy(act, skill, env, config.max_steps))


# --------------------------------------------------------------------------------------------
# The methods


def bc_policy(data: TrainingSet, config: MLPConfig) -> BCPolicy:
    return BCPolicy(
        data.states.shape[1], data.actions, data.n_actions, data.action_lo, data.action_hi, config
    )


def expert(task: str) -> Callable[[Any], np.ndarray]:
    """The scripted teacher as an expert (no hesitation, wrong key or reaction time), reading
    the privileged pose; reset at the first call of each new run."""
    from priamos_mj.teacher import TEACHERS, ScriptedTeacher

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
    runs = evaluate(task, seed, config, lambda env: run_skill(skill, env, config.max_steps))
    return {"runs": runs, "demonstrations": n_demos, "teacher_labels": 0, "user_evaluations": 0}


def method_rbf_refine(skill, data, task, seed, config, n_demos) -> dict:
    from experiments.refine import refine_in_suite
    from priamos_mj.user import SimulatedUser, UserConfig

    rcfg = dataclasses.replace(config.refine, seed=int(seed))
    refined, trials = refine_in_suite(
        copy.deepcopy(skill), task, config.trials, seed, SimulatedUser(UserConfig()), rcfg
    )
    runs = evaluate(task, seed, config, lambda env: run_skill(refined, env, config.max_steps))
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
    from learning.preprocess import action_norm

    weights = np.asarray(skill.action_weights)
    delta_R = config.learn.delta_R

    def keep(u: np.ndarray) -> bool:  # the filter C_S's targets passed: no null actions
        return bool(action_norm(u[None], weights, skill.actions)[0] > delta_R)

    learner = DAgger(bc_policy(data, _mlp_config(config, seed)), data.states, data.control_targets)
    learner.build()
    label = expert(task)
    for k in range(config.trials):  # the refinement trials' starts
        learner.rollout(
            _env(task, trial_seed(seed, k)),
            skill.state,
            label,
            skill.at_goal,
            config.max_steps,
            keep,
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
    from priamos_mj.user import SimulatedUser, UserConfig

    missing = ppo_baseline.available()
    if missing is not None:
        return {"skipped": missing}

    def episode_seed(k: int) -> int:
        return trial_seed(seed, k if k < config.trials else PPO_OFFSET + k)

    env = ppo_baseline.make_env(
        task, skill, lambda: SimulatedUser(UserConfig()), episode_seed, config.max_steps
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
    import torch

    torch.set_num_threads(1)  # small tensors; one thread keeps sums in one order everywhere
    out: dict[str, Any] = {"seed": int(seed), "task": task, "methods": {}}
    with tempfile.TemporaryDirectory(prefix="priamos-compare-") as tmp:
        skill, data, n_demos = demonstrations(task, seed, Path(tmp), config.learn)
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


# --------------------------------------------------------------------------------------------
# Statistics


def pooled(runs: Sequence[dict]) -> dict[str, Any]:
    """Success with its Wilson interval over the runs, reached, collisions, mean steps."""
    n = len(runs)
    succ = sum(bool(r["success"]) for r in runs)
    return {
        "n": n,
        "successes": succ,
        "success": wilson(succ, n),
        "reached": sum(bool(r["reached"]) for r in runs) / n if n else float("nan"),
        "collisions": sum(bool(r["collision"]) for r in runs),
        "mean_steps": float(np.mean([r["steps"] for r in runs])) if n else float("nan"),
        # How the runs ended (experiments.anatomy.COLUMNS), where the rows record it.
        "ends": count_columns(r["end"] for r in runs) if all("end" in r for r in runs) else None,
    }


def summarize(results: Sequence[dict], config: CompareConfig) -> dict[str, Any]:
    """Per task and method, over seeds x starts; PPO's curve and the runs it needed to match."""
    summary: dict[str, Any] = {}
    for task in config.tasks:
        rows = [r for r in results if r["task"] == task]
        per: dict[str, Any] = {}
        for name in config.methods:
            ms = [r["methods"][name] for r in rows]
            if any("skipped" in m for m in ms):
                per[name] = {"skipped": next(m["skipped"] for m in ms if "skipped" in m)}
                continue
            s = pooled([run for m in ms for run in m["runs"]])
            for key in ("demonstrations", "teacher_labels", "user_evaluations"):
                s[key] = float(np.mean([m[key] for m in ms]))
            s["seconds_per_seed"] = float(np.mean([m["seconds"] for m in ms]))
            if name == "ppo":
                s["curve"] = [
                    {
                        "runs_used": ms[0]["curve"][k]["runs_used"],
                        "user_evaluations": float(ms[0]["curve"][k]["runs_used"]),
                        **pooled([run for m in ms for run in m["curve"][k]["runs"]]),
                    }
                    for k in range(len(ms[0]["curve"]))
                ]
            per[name] = s
        if "ppo" in per and "curve" in per["ppo"] and "rbf+refine" in per:
            target = per["rbf+refine"]["success"]["rate"]
            match = [c["runs_used"] for c in per["ppo"]["curve"] if c["success"]["rate"] >= target]
            # Matching a method that never succeeded says nothing: no count then.
            per["ppo"]["runs_to_match_rbf_refine"] = match[0] if match and target > 0 else None
            per["ppo"]["target_rate"] = target
        summary[task] = per
    return summary


# --------------------------------------------------------------------------------------------
# Reports


def _rows(per: dict, config: CompareConfig) -> list[tuple[str, dict]]:
    """(label, pooled stats) per table row; PPO gives one row per checkpoint."""
    rows = []
    for name in config.methods:
        s = per[name]
        if "skipped" in s:
            rows.append((name, s))
        elif name == "ppo":
            for c in s["curve"]:
                rows.append((f"ppo ({c['runs_used']} runs)", {**s, **c}))
        else:
            rows.append((name, s))
    return rows


_WHAT = {"corner_l": " (the corner skill in the unknown L corner)"}


def _ends_markdown(per: dict, config: CompareConfig) -> list[str]:
    """How each method's runs ended (the failure anatomy's columns), one row per method."""
    rows = [(label, s["ends"]) for label, s in _rows(per, config) if s.get("ends") is not None]
    if not rows:
        return []
    lines = [
        "",
        "How the runs ended:",
        "",
        "| method | " + " | ".join(name for _, name in COLUMNS) + " |",
        "|---|" + "---|" * len(COLUMNS),
    ]
    for label, counts in rows:
        lines.append(f"| {label} | " + " | ".join(str(counts[c]) for c, _ in COLUMNS) + " |")
    return lines


def markdown(summary: dict, config: CompareConfig, seeds: Sequence[int], wall: float) -> str:
    lines = [
        "# The paper's method against behaviour cloning, DAgger and PPO",
        "",
        f"{len(seeds)} seeds x {config.starts} starts per task; wall time {wall:.0f} s. "
        f"Success: the method's own stop (t_S) ended the run with the true pose in the goal "
        f"region and no collision; 95% Wilson interval over seeds x starts. Refinement: "
        f"{config.trials} trials; DAgger: {config.trials} relabelled runs from the same starts; "
        f"PPO: measured after {', '.join(map(str, config.checkpoints()))} runs.",
        "",
    ]
    for task in config.tasks:
        per = summary[task]
        lines += [
            f"## {task}{_WHAT.get(task, '')}",
            "",
            "| method | success [95% CI] | reached | collisions | mean steps | demos | "
            "teacher labels | user evaluations |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for label, s in _rows(per, config):
            if "skipped" in s:
                lines.append(f"| {label} | {s['skipped']} | | | | | | |")
                continue
            w = s["success"]
            lines.append(
                f"| {label} | {w['rate']:.2f} [{w['lo']:.2f}, {w['hi']:.2f}] | "
                f"{s['reached']:.2f} | {s['collisions']}/{s['n']} | {s['mean_steps']:.1f} | "
                f"{s['demonstrations']:.0f} | {s['teacher_labels']:.0f} | "
                f"{s['user_evaluations']:.0f} |"
            )
        if "ppo" in per and "runs_to_match_rbf_refine" in per["ppo"]:
            m = per["ppo"]["runs_to_match_rbf_refine"]
            target = per["ppo"]["target_rate"]
            if target == 0:
                said = "rbf+refine succeeded in no run here: there is nothing for PPO to match."
            elif m is not None:
                said = f"PPO matched rbf+refine's success ({target:.2f}) after {m} runs."
            else:
                said = (
                    f"PPO did not match rbf+refine's success ({target:.2f}) within "
                    f"{config.ppo_runs} runs."
                )
            lines += ["", said]
        lines += _ends_markdown(per, config)
        lines.append("")
    lines += [
        "Columns per seed (means): demos = demonstrations recorded (PPO uses them only for the "
        "sensors of its state and for t_S, no actions); teacher labels = the scripted teacher's "
        "actions asked at states the learner visited; user evaluations = runs judged by the "
        "simulated user. The MLPs and PPO stop by the skill's t_S (no e_S) or the time limit.",
        "",
    ]
    return "\n".join(lines)


def plot(summary: dict, config: CompareConfig, path: Path) -> None:
    """Bars of success per task and method with their Wilson intervals."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    labels = []
    for task in config.tasks:
        for label, s in _rows(summary[task], config):
            if "skipped" not in s and label not in labels:
                labels.append(label)
    fig = Figure(figsize=(max(7, 2.2 * len(config.tasks) + 1), 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(1, len(labels))
    cmap = ["tab:blue", "tab:cyan", "tab:orange", "tab:red"]
    cmap += ["tab:olive", "tab:green", "tab:purple", "tab:gray", "tab:brown"]
    for i, label in enumerate(labels):
        xs, rates, lo, hi = [], [], [], []
        for t, task in enumerate(config.tasks):
            rows = dict(_rows(summary[task], config))
            if label in rows and "skipped" not in rows[label]:
                w = rows[label]["success"]
                xs.append(t + (i - (len(labels) - 1) / 2) * width)
                rates.append(w["rate"])
                lo.append(w["rate"] - w["lo"])
                hi.append(w["hi"] - w["rate"])
        ax.bar(xs, rates, width, yerr=[lo, hi], capsize=2, label=label, color=cmap[i % len(cmap)])
    ax.set_xticks(range(len(config.tasks)), list(config.tasks))
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success (95% Wilson interval)")
    ax.set_title(f"Success from {config.starts} starts per seed")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~umask())  # the mode an ordinary new file gets
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format="png", dpi=100)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_outputs(
    out: Path, results: list[dict], config: CompareConfig, seeds: Sequence[int], wall: float
) -> dict:
    """compare.json, compare.md and compare.png from the per-(seed, task) results."""
    summary = summarize(results, config)
    data = {
        "config": {**json.loads(json.dumps(dataclasses.asdict(config))), "seeds": list(seeds)},
        "checkpoints": config.checkpoints(),
        "ppo_available": ppo_baseline.available() is None,
        "versions": versions(),
        "wall_time_s": round(wall, 1),
        "summary": summary,
        "runs": results,
    }
    write_json_atomic(out / "compare.json", data)
    write_text_atomic(out / "compare.md", markdown(summary, config, seeds, wall))
    plot(summary, config, out / "compare.png")
    return data


# --------------------------------------------------------------------------------------------
# Many seeds


def run_jobs(
    jobs: Sequence[tuple[int, str]],
    config: CompareConfig,
    backend: Backend | int = 1,
    progress=None,
) -> list[dict]:
    """Every (seed, task) job on `backend` (a number: local workers); results in job order."""
    if isinstance(backend, int):
        backend = Backend("local", backend)
    done: dict[tuple[int, str], dict] = {}
    with closing(run_tasks(compare_task, {j: (*j, config) for j in jobs}, backend)) as outcomes:
        for outcome in outcomes:
            done[outcome.key] = outcome.result()
            if progress is not None:
                progress.update(1)
            interrupts.check()  # a Ctrl-C Python dropped stops the comparison here
    return [done[j] for j in jobs]


def compare(
    out: Path,
    seeds: Sequence[int],
    config: CompareConfig,
    backend: Backend | int = 1,
    progress=None,
) -> dict:
    """The whole comparison: run every job, write the three files; returns compare.json's data."""
    start = time.perf_counter()
    jobs = [(int(s), t) for s in seeds for t in config.tasks]
    results = run_jobs(jobs, config, backend, progress)
    return write_outputs(out, results, config, seeds, time.perf_counter() - start)


# --------------------------------------------------------------------------------------------
# The command


def _list(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def add_parser(commands: argparse._SubParsersAction) -> None:
    from experiments.backends import add_arguments as add_backend_arguments

    p = commands.add_parser(
        "compare",
        help="the paper's method against BC-MLP, DAgger and PPO on the same demonstrations",
        description="Per seed and task: record the demonstrations, learn the skill and the "
        "baselines from them, and run each method from the same random starts; writes "
        "compare.json, compare.md and compare.png.",
    )
    p.add_argument(
        "--out", default="outputs/compare", help="output folder (default outputs/compare)"
    )
    # Defaults measured at about 4 minutes on 2 cores (see the README).
    p.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (default 3)")
    p.add_argument(
        "--starts", type=int, default=20, help="evaluation starts per seed and task (default 20)"
    )
    p.add_argument(
        "--tasks", default=",".join(TASKS), help=f"some of {','.join(TASKS)} (default: all)"
    )
    p.add_argument(
        "--methods", default=",".join(METHODS), help=f"some of {','.join(METHODS)} (default: all)"
    )
    p.add_argument(
        "--trials", type=int, default=4, help="refinement trials (default 4, the paper's)"
    )
    p.add_argument(
        "--ppo-runs",
        type=int,
        default=100,
        help="PPO's budget of training runs (default 100; 2000 takes hours on 2 cores)",
    )
    add_backend_arguments(p)
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's comparison first (needed to change the settings of a folder)",
    )


OUTPUTS = ("compare.json", "compare.md", "compare.png")  # what --overwrite clears


def _found_settings(out: Path) -> dict | None:
    """The settings of a compare.json already in `out` (folders written before run.json)."""
    try:
        config = json.loads((out / "compare.json").read_text())["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return config if isinstance(config, dict) else None


def run(args: argparse.Namespace) -> int:
    from experiments.backends import from_args
    from experiments.outfolder import check_folder, claim
    from experiments.replicate import MAX_SEED

    if not 1 <= args.seeds <= MAX_SEED + 1:
        raise ValueError(
            f"--seeds: expected an integer from 1 to {MAX_SEED + 1} (seeds 0..N-1), "
            f"got {args.seeds}"
        )
    backend = from_args(args)
    config = CompareConfig(
        tasks=_list(args.tasks),
        methods=_list(args.methods),
        starts=args.starts,
        trials=args.trials,
        ppo_runs=args.ppo_runs,
    )
    out = check_folder(args.out)
    seeds = list(range(args.seeds))
    settings = {**json.loads(json.dumps(dataclasses.asdict(config))), "seeds": seeds}
    found = _found_settings(out) if out.is_dir() else None
    with claim(out, "compare", settings, args.overwrite, OUTPUTS, found):
        return _compare(out, seeds, config, backend)


def _compare(out: Path, seeds: list[int], config: CompareConfig, backend: Backend) -> int:
    from tqdm import tqdm

    if "ppo" in config.methods and ppo_baseline.available() is not None:
        print(ppo_baseline.MISSING)
    print(
        f"comparing {', '.join(config.methods)} in {', '.join(config.tasks)} over "
        f"{len(seeds)} seeds x {config.starts} starts on {backend.describe()} into {out}"
    )
    progress = tqdm(total=len(seeds) * len(config.tasks), desc="seeds x tasks", unit="job")
    try:
        data = compare(out, seeds, config, backend, progress)
    except KeyboardInterrupt:
        progress.close()
        print("interrupted: nothing written (a comparison is written whole)", file=sys.stderr)
        return 130
    progress.close()
    print((out / "compare.md").read_text())
    print(
        f"wrote {out / 'compare.json'}, {out / 'compare.md'} and {out / 'compare.png'} "
        f"in {data['wall_time_s']:.0f} s"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m experiments.compare [options]`, the same as `priamos compare`."""
    parser = argparse.ArgumentParser(prog="priamos")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return run(parser.parse_args(["compare", *(sys.argv[1:] if argv is None else argv)]))


if __name__ == "__main__":
    sys.exit(main())
