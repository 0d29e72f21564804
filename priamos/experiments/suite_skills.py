"""Skills from demonstration files and back into the suite: `learn_from_files` (the operator's
sensors detected, the task's positioning accuracy for t_S), `apply_in_suite` (runs from fresh
starts, and how each ended) and `summarize_runs`. `priamos learn`, `apply`, `replicate`,
`compare` and `diagnose` all learn and apply through here."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from priamos.data import demos
from priamos.data.demos.impairment import agreement, detect_impaired_sensors
from priamos.data.sensors import DEFAULT_SENSOR, sensor_setting, sensor_spec
from priamos.experiments.anatomy.ends import breakdown_markdown, end_object, notes
from priamos.learning.apply import apply_skill
from priamos.learning.pipeline import LearnConfig, LearnReport, learn_skill, training_set
from priamos.learning.skill import Skill, sensor_of
from priamos.learning.skill_anatomy import skill_side
from priamos.sim import env_pool, suite
from priamos.sim.run_end import end_facts, succeeded
from priamos.sim.sonar import NUM_SENSORS


def allowed_sensors(
    demo_sets: Sequence[demos.DemoSet], allowed: str, sensor: str = DEFAULT_SENSOR
) -> tuple[list[int], str]:
    """The set A of allowed sensors: `all`, `auto` (detect the operator in `sensor`'s readings)
    or a list `0,1,5`.

    Returns the set and one line that says how it was chosen.
    """
    if allowed == "all":
        return list(range(NUM_SENSORS)), "allowed sensors: all 24"
    if allowed == "auto":
        readings = [e.readings(sensor) for s in demo_sets for e in s.episodes]
        try:
            impaired = detect_impaired_sensors(readings)
        except ValueError as e:
            files = ", ".join(str(s.path) for s in demo_sets)
            detail = str(e).removeprefix("readings_list: ")
            raise ValueError(
                f"--allowed auto: cannot find the operator's sensors in {files}: {detail}. "
                "Give the sensors to use (--allowed 0,1,2,...) or allow all (--allowed all)"
            ) from None
        truth = sorted({i for s in demo_sets for e in s.episodes for i in e.operator_sensors})
        line = f"operator-impaired sensors detected from the readings: {impaired}"
        if truth:
            scores = agreement(impaired, truth)
            line += (
                f" (recorded ground truth {truth}: precision {scores['precision']:.2f}, "
                f"recall {scores['recall']:.2f})"
            )
        return [i for i in range(NUM_SENSORS) if i not in impaired], line
    try:
        chosen = sorted({int(v) for v in allowed.split(",") if v.strip()})
    except ValueError:
        raise ValueError(
            f"--allowed: expected 'auto', 'all' or comma-separated sensor numbers, got {allowed!r}"
        ) from None
    if not chosen or any(not 0 <= i < NUM_SENSORS for i in chosen):
        raise ValueError(f"--allowed: sensor numbers must lie in 0..{NUM_SENSORS - 1}: {allowed!r}")
    return chosen, f"allowed sensors (given): {chosen}"


def with_task_accuracy(config: LearnConfig | None, task: str) -> LearnConfig:
    """`config` with the task's positioning accuracy for t_S, unless it gives its own.

    A task the suite does not know (a real robot's logs) keeps the config's value."""
    cfg = config or LearnConfig()
    if cfg.goal_accuracy is not None or task not in suite.ALL_TASKS:
        return cfg
    return dataclasses.replace(cfg, goal_accuracy=suite.positioning_accuracy(task))


def with_sensor_bounds(config: LearnConfig, sensor: str) -> LearnConfig:
    """`config` with the validity bounds and resolution of `sensor` (`priamos.data.sensors`).

    The sonar's are the learner's defaults, so a sonar config is returned as it is (and a
    setting the caller changed stays); another sensor's replace them."""
    spec = sensor_spec(sensor)
    if spec.name == DEFAULT_SENSOR:
        return config
    return dataclasses.replace(
        config,
        valid_lo=spec.valid_lo,
        valid_hi=spec.valid_hi,
        sensor_resolution=spec.resolution,
    )


def sensor_task_kwargs(skill: Skill, task_kwargs: dict | None) -> dict:
    """`task_kwargs` with the skill's sensor, so that the task observes what the skill reads
    (nothing is added for the sonar, which every task carries)."""
    kwargs = dict(task_kwargs or {})
    sensor = sensor_of(skill)
    for key, value in sensor_setting(sensor).items():
        given = kwargs.setdefault(key, value)
        if given != value:
            raise ValueError(
                f"sensor: the skill was learned from the {sensor}, but the task is set to {given}"
            )
    return kwargs


def check_skill_sensor(skill: Skill, sensor: str | None, name: str = "the skill") -> str:
    """The sensor a command runs `skill` with: its own, or `sensor` where given and the same;
    another is refused, since the skill's regions and networks are in its own sensor's metres."""
    own = sensor_of(skill)
    if sensor is not None and sensor != own:
        raise ValueError(
            f"--sensor {sensor}: {name} was learned from the {own}'s readings and cannot act on "
            f"the {sensor}'s; learn one from {sensor} demonstrations (priamos demo record "
            f"--sensor {sensor}, then priamos learn --sensor {sensor}), or drop --sensor"
        )
    return own


def learn_from_files(
    paths: Sequence[str | Path],
    allowed: str = "auto",
    config: LearnConfig | None = None,
    progress: Callable[[str], None] | None = None,
    sensor: str = DEFAULT_SENSOR,
    resolution: float | None = None,
) -> tuple[Skill, LearnReport, str, str]:
    """Learn one skill from every episode of the given demonstration files.

    Returns the skill, the learning report, the line on the allowed sensors, and the task.
    `progress(stage)` is called as each stage ends: reading, preprocessing, networks.
    `sensor`: whose readings to learn from ("sonar", or "laser" where the files hold it); the
    skill's info names it, and its validity bounds are the sensor's (`with_sensor_bounds`);
    `resolution` (m), where given, replaces the sensor's (to measure what it decides).
    """
    sensor = sensor_spec(sensor).name
    if not paths:
        raise ValueError("expected at least one demonstration file")
    resolved = [Path(p).resolve() for p in paths]
    if len(set(resolved)) != len(resolved):
        twice = sorted(
            {str(p) for p, r in zip(paths, resolved, strict=True) if resolved.count(r) > 1}
        )
        raise ValueError(f"demonstration files: each may be given once; given twice: {twice}")
    progress = progress or (lambda stage: None)
    demo_sets = [demos.load(p) for p in paths]
    tasks = {s.task for s in demo_sets}
    if len(tasks) != 1:
        raise ValueError(f"demonstration files of one skill must share a task, got {sorted(tasks)}")
    for s in demo_sets:
        recorded = s.env_kwargs.get("sensor", DEFAULT_SENSOR)
        missing = any(e.laser is None for e in s.episodes)
        if sensor != DEFAULT_SENSOR and (missing or recorded != sensor):
            held = (
                "no laser readings" if missing else f"the {recorded}'s readings, not the {sensor}'s"
            )
            raise ValueError(
                f"{s.path}: holds {held}; record it with --sensor {sensor}, "
                f"or learn from the sonar (--sensor sonar)"
            )
    A, allowed_line = allowed_sensors(demo_sets, allowed, sensor)
    config = with_sensor_bounds(with_task_accuracy(config, next(iter(tasks))), sensor)
    if resolution is not None:
        config = dataclasses.replace(config, sensor_resolution=float(resolution))
    pairs = [(e.readings(sensor), e.actions) for s in demo_sets for e in s.episodes]
    names = [f"{Path(s.path).name}#{k}" for s in demo_sets for k in range(len(s.episodes))]
    progress("read the files; preprocessing")
    # Preprocessing alone first (fast), so that its errors come before the long part and the
    # progress shows it; learn_skill repeats it, deterministically, before the networks.
    training_set(pairs, allowed=A, config=config, names=names)
    progress("preprocessed; building and training C_S and r_S, then t_S and e_S")
    skill, report = learn_skill(pairs, allowed=A, config=config, names=names)
    progress("learned C_S, r_S, t_S and e_S")
    periods = {s.sample_period for s in demo_sets}
    if len(periods) != 1:
        raise ValueError(f"demonstration files of one skill must share a sample period: {periods}")
    task = tasks.pop()
    # What applying the skill needs to know besides its functions: a (Dx, Dy, Dalpha) offset
    # only means something for the sample period it was demonstrated with.
    skill.info.update(
        task=task,
        sample_period=periods.pop(),
        demonstrations=[str(p) for p in paths],
        sensor=sensor,
    )
    return skill, report, allowed_line, task


def apply_in_suite(
    skill: Skill,
    task: str,
    seeds: Sequence[int],
    max_steps: int = 200,
    r_min: float = 0.5,
    paths: bool = False,
    task_kwargs: dict | None = None,
    readings: bool = False,
) -> list[dict]:
    """Apply `skill` (no refinement) in a suite task once per seed; one result dict per run.

    The task does not end the episode at the goal: the skill's own t_S must. `reached`: the
    robot's true pose was in the goal region at some sample; `success`: t_S ended the run with
    the robot in the goal region, without a collision. `start`: the true start pose; `end`: how
    the run ended (`priamos.experiments.anatomy.ends`), new situations counted with `r_min`
    (refinement's).
    `paths`: keep each run's true (x, y) per sample as `path`; `readings`: every reading the
    skill saw as `readings` (an array, not JSON); `task_kwargs`: more task settings (e.g.
    `{"wide_start": True}` for docking).
    """
    results = []
    for seed in seeds:
        # A kept environment of these settings, seeded anew: the same run as a fresh one.
        kwargs = {**sensor_task_kwargs(skill, task_kwargs), "random": int(seed)}
        kwargs["end_at_goal"] = False
        with env_pool.lease(task, kwargs) as env:
            check_sample_period(skill, task, env)
            seen_goal, path = [], []
            first = env.reset()
            start = suite.privileged(env)["pose"]

            def watch(step: int, y: np.ndarray, env=env, seen_goal=seen_goal, path=path) -> bool:
                info = suite.privileged(env)
                seen_goal.append(bool(info["success"]))
                path.append([float(v) for v in info["pose"][:2]])
                return False

            record = apply_skill(skill, env, max_steps=max_steps, stop=watch, timestep=first)
            results.append(
                run_result(skill, env, record, seed, start, seen_goal, path, r_min, readings, paths)
            )
    return results


def check_sample_period(skill: Skill, task: str, env) -> None:
    """Refuse a skill demonstrated at another sample period than `env`'s: its offsets would
    mean other motions."""
    period = skill.info.get("sample_period")
    if period is not None and period != env.control_timestep():
        raise ValueError(
            f"the skill was demonstrated with a {period} s sample period, but {task} runs "
            f"at {env.control_timestep()} s: its offsets would mean other motions"
        )


def run_result(
    skill: Skill,
    env,
    record,
    seed: int,
    start: Sequence[float],
    seen_goal: Sequence[bool],
    path: Sequence[list[float]],
    r_min: float,
    readings: bool,
    paths: bool,
) -> dict:
    """One run's result dict (`apply_in_suite`'s keys) from its record and its environment as
    the run left it; `seen_goal` and `path` what its watch saw before each action."""
    privileged = suite.privileged(env)
    known = skill_side(
        skill, record.outcome, record.readings[-1], record.states, int(record.novel(r_min).sum())
    )
    miss = np.linalg.norm(privileged["pose"][:2] - privileged["goal"][:2])
    in_goal = bool(privileged["success"])
    collision = bool(privileged["collision"])
    result = {
        "seed": int(seed),
        "outcome": record.outcome,
        "steps": record.steps,
        "success": succeeded(record.outcome, in_goal, collision),
        "reached": in_goal or any(seen_goal),
        "collision": collision,
        "final_distance": float(miss),
        "start": [float(v) for v in start],
        "end": end_object(record.outcome, record.steps, known, end_facts(env)),
    }
    if readings:
        result["readings"] = record.readings
    if paths:  # the poses before each action, and the final one
        result["path"] = [*path[: record.steps], [float(v) for v in privileged["pose"][:2]]]
    return result


def summarize_runs(task: str, results: Sequence[dict]) -> str:
    """One line per run and the success rate."""
    lines = [f"{len(results)} runs of the skill in {task} (no refinement):"]
    for r in results:
        lines.append(
            f"  seed {r['seed']:3d}: {r['end']['kind']:<11} after {r['steps']:3d} steps, "
            f"{'success' if r['success'] else 'no success'}"
            f"{', reached the goal' if r['reached'] and not r['success'] else ''}"
            f"{', collision' if r['collision'] else ''}, {r['final_distance']:.2f} m from goal"
        )
    rate = np.mean([r["success"] for r in results]) if results else 0.0
    reached = np.mean([r["reached"] for r in results]) if results else 0.0
    lines.append(f"success rate: {rate:.2f} (t_S stopped the robot in the goal region)")
    lines.append(f"reached the goal region: {reached:.2f}")
    ends = [r["end"] for r in results]
    lines += ["", breakdown_markdown([("runs", ends)]), *notes(ends)]
    return "\n".join(lines)
