"""What the suite, the sonar and the learner cost against the physics, figure by figure.

Every figure is a ratio of two things timed in the same run, one right after the other, so that
a busy machine slows both alike; each is the median over the repeats of the per-repeat ratio.
Absolute times are kept too, labelled as this machine's: they say nothing about another.

- `env_step_over_physics` (per task): one control step (set-points, physics, operator, sonar,
  reward, termination) over the bare `mj_step` calls of one control period, run on a copy of the
  same state of the same model. Target: at most 1.25. Beside it, `over_fine_physics`: the same
  step over a fixed reference, the fine 5 ms model's bare period from that state (the target
  was set when the model ran at 5 ms; a coarser step makes the step cheaper and this ratio
  smaller, the ratio over its own physics larger).
- `sonar_over_physics`: one `priamos.sim.sonar.scan` over those bare physics. Target: at most 0.15.
- `laser_over_physics`: one scan of both laser scanners (`priamos.sim.laser.scan`, with noise,
  reduced to 24 sectors) over those bare physics. Target: at most 0.3.

Those two, and `replicate_over_physics`, are also timed "before": the control step as it was
before the second speed step (`priamos.experiments.bench.step_reference`, which gives the same
trajectories
bit for bit) and the sonar scan as first written (`priamos.sim.sonar.reference`), in the same
run as the current ones (the control steps in alternating blocks, each block after an untimed
step of its own and each step over its own bare physics; the scans repeat by repeat on the same
states), so that both columns come from one run.
- `rbf_forward_batch_over_loop`: the corner skill's C_S on a batch of states, over one forward
  per state.
- `skill_step_over_physics`: what the corner skill computes at one control step (action, C_S's
  activations, r_S's evaluation; `Skill.act`, `.activations`, `.evaluate`) over the bare physics
  of one control period; "before" is the same through torch (`priamos.experiments.bench.
  skill_reference`), timed on the same states in the same run.
- `learn_over_physics`: `priamos.learning.pipeline.learn_skill` on the corner_t demonstrations over
the
  bare physics of all their control steps.
- `replicate_over_physics` and `parallel_speedup`: one seed of `priamos replicate` over its bare
  physics, and seeds per second with 2 workers over 1 (`replication_figures`).
- `replicate_over_fine_physics`: the same seed over a fixed reference, the fine 5 ms model's
  bare `mj_step` over the seed's simulated time, so that a coarser physics step is a gain.
"""

from __future__ import annotations

import copy
import cProfile
import dataclasses
import pstats
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch

from priamos.data.demos.impairment import detect_impaired_sensors
from priamos.experiments.bench import step_reference as bench_reference
from priamos.experiments.bench.skill_reference import skill_step_numpy, skill_step_torch
from priamos.experiments.replication import ReplicateConfig, replicate_seed
from priamos.experiments.runs.backends import timed_call
from priamos.experiments.runs.pool import WorkerPool
from priamos.learning.pipeline import learn_skill
from priamos.sim import laser, sonar, suite
from priamos.sim.demo_recording import record
from priamos.sim.sonar import reference as sonar_reference

REPLICATION_FIGURES = ("replicate_over_physics", "replicate_over_fine_physics", "parallel_speedup")
WARMUP = 3  # untimed repeats before the timed ones
_BLOCK = 5  # control steps of one implementation timed in a row (env_step_over_physics)
PROFILE_STEPS = 50
_PROFILE_TOP = 8


def _timed(fn: Callable[[], Any]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _figure(
    numerator: Sequence[float],
    denominator: Sequence[float],
    before: Sequence[float] | None = None,
    before_denominator: Sequence[float] | None = None,
) -> dict[str, float]:
    """Median of the per-repeat ratios, and the medians of both times; with `before` (the old
    implementation's times, taken in the same run), its ratio and time too, over its own
    `before_denominator` where it has one (else over `denominator`)."""
    a, b = np.asarray(numerator), np.asarray(denominator)
    figure = {
        "ratio": float(np.median(a / b)),
        "numerator_s": float(np.median(a)),
        "denominator_s": float(np.median(b)),
    }
    if before is not None:
        old = np.asarray(before)
        old_b = b if before_denominator is None else np.asarray(before_denominator)
        figure["before_ratio"] = float(np.median(old / old_b))
        figure["before_numerator_s"] = float(np.median(old))
    return figure


class _Stepper:
    """A suite environment driven by seeded random actions, reset (untimed) when an episode
    ends, with a scratch MjData for timing the bare physics from the same state."""

    def __init__(self, task: str, seed: int = 0, before: bool = False) -> None:
        self.env = suite.load(task, {"random": seed})
        if before:
            bench_reference.before(self.env)
        self.rng = np.random.default_rng(seed)
        spec = self.env.action_spec()
        self.lo, self.hi = spec.minimum, spec.maximum
        physics = self.env.physics
        self.model, self.data = physics.model.ptr, physics.data.ptr
        self.scratch = mujoco.MjData(self.model)
        self.n_sub = round(self.env.control_timestep() / physics.timestep())
        # The fine 5 ms model, a fixed reference: a copy whose only change is the step, so that
        # a coarser physics step shows as a cheaper control step, not as a larger ratio.
        self.fine_model = copy.copy(self.model)
        self.fine_model.opt.timestep = suite.FINE_PHYSICS_STEP
        self.fine_scratch = mujoco.MjData(self.fine_model)
        self.n_fine = round(self.env.control_timestep() / suite.FINE_PHYSICS_STEP)
        self.timestep = self.env.reset()

    def action(self) -> np.ndarray:
        if self.timestep.last():
            self.timestep = self.env.reset()
        return self.rng.uniform(self.lo, self.hi)

    def step(self, action: np.ndarray) -> None:
        self.timestep = self.env.step(action)

    def copy_state(self) -> None:
        mujoco.mj_copyData(self.scratch, self.model, self.data)

    def bare_physics(self, n_periods: int = 1) -> None:
        """The bare `mj_step` calls of `n_periods` control periods, on the scratch copy."""
        mujoco.mj_step(self.model, self.scratch, self.n_sub * n_periods)

    def bare_fine_physics(self) -> None:
        """The fine 5 ms model's bare `mj_step` calls of one control period, on its copy."""
        mujoco.mj_step(self.fine_model, self.fine_scratch, self.n_fine)


def _timed_step(stepper: _Stepper, fine: list[float] | None = None) -> tuple[float, float]:
    """One control step of `stepper` and the bare physics of its period from the same state;
    with `fine`, the fine model's bare period from that state too, appended to it."""
    action = stepper.action()
    stepper.copy_state()
    if fine is not None:
        mujoco.mj_copyData(stepper.fine_scratch, stepper.fine_model, stepper.data)
    t_step = _timed(lambda: stepper.step(action))
    # The period's last set-point drives the bare physics, so the robot moves there too.
    stepper.scratch.ctrl[:] = stepper.data.ctrl
    t_physics = _timed(stepper.bare_physics)
    if fine is not None:
        stepper.fine_scratch.ctrl[:] = stepper.data.ctrl
        fine.append(_timed(stepper.bare_fine_physics))
    return t_step, t_physics


def env_step_over_physics(task: str, repeats: int) -> dict[str, float]:
    """One control step of `task` over the bare physics of one period from the same state;
    and the step as it was, in the same run, each over its own bare physics (the two follow
    the same trajectory, bit for bit: the same seed, the same actions).

    The two alternate in blocks of `_BLOCK` steps, not step by step, and each block starts
    with one untimed step: a step run right after the other implementation's finds the
    caches filled with that one's data and code, which slows the faster one most (measured
    by position in a block of 10: the first step 1.31 in corner_t and 1.34 in docking, the
    others 1.19-1.25). A run steps one implementation only, so its steps are timed after
    a step of their own, as after the run's warm-up. Blocks keep both in the same minutes
    of the run, so that a machine busy for a while slows both alike."""
    steppers = (_Stepper(task), _Stepper(task, before=True))
    times: tuple[list[float], ...] = ([], [], [], [])  # step, physics; old step, old physics
    fine: list[float] = []  # the fine model's bare period after each current step
    for stepper in steppers:
        for _ in range(WARMUP):
            _timed_step(stepper)
    blocks = -(-repeats // _BLOCK)
    for block in range(blocks):
        # Alternate which goes first, so that neither always follows the other.
        for which in (0, 1) if block % 2 == 0 else (1, 0):
            _timed_step(steppers[which])  # back in the caches after the other's block
            for _ in range(_BLOCK):
                t_step, t_physics = _timed_step(steppers[which], fine if which == 0 else None)
                times[2 * which].append(t_step)
                times[2 * which + 1].append(t_physics)
    steps, physics, old_steps, old_physics = (t[:repeats] for t in times)
    over_fine = _figure(steps, fine[:repeats])
    return {
        **_figure(steps, physics, old_steps, old_physics),
        "sub_steps": steppers[0].n_sub,
        "over_fine_physics": over_fine["ratio"],
        "fine_physics_s": over_fine["denominator_s"],
    }


def sonar_over_physics(repeats: int, task: str = "corner_t") -> dict[str, float]:
    """One sonar scan over the bare physics of one period, at the poses of a random run; and
    the scan as first written, at the same poses with the same noise."""
    s = _Stepper(task)
    rng, old_rng = np.random.RandomState(1), np.random.RandomState(1)
    reads, old_reads, physics = [], [], []
    for k in range(WARMUP + repeats):
        s.step(s.action())
        s.copy_state()
        t_read = _timed(lambda: sonar.scan(s.env.physics, rng))
        t_old = _timed(lambda: sonar_reference.scan(s.env.physics, old_rng))
        t_physics = _timed(s.bare_physics)
        if k >= WARMUP:
            reads.append(t_read)
            old_reads.append(t_old)
            physics.append(t_physics)
    return _figure(reads, physics, old_reads)


def laser_over_physics(repeats: int, task: str = "corner_t") -> dict[str, float]:
    """One scan of both laser scanners over the bare physics of one period, at the poses of a
    random run."""
    s = _Stepper(task)
    noise = laser.episode_noise(np.random.RandomState(1))
    scans, physics = [], []
    for k in range(WARMUP + repeats):
        s.step(s.action())
        s.copy_state()
        t_scan = _timed(lambda: laser.scan(s.env.physics, noise))
        t_physics = _timed(s.bare_physics)
        if k >= WARMUP:
            scans.append(t_scan)
            physics.append(t_physics)
    return _figure(scans, physics)


def _record_corner_demos(count: int) -> list:
    with tempfile.TemporaryDirectory() as folder:
        return list(record("corner_t", count, 0, Path(folder) / "corner_t.hdf5"))


def learn_and_rbf(repeats: int, demonstrations: int = 10) -> dict[str, dict[str, float]]:
    """`learn_over_physics`, `rbf_forward_batch_over_loop` and `skill_step_over_physics`, from
    corner_t demonstrations."""
    episodes = _record_corner_demos(demonstrations)
    pairs = [(e.sonar, e.actions) for e in episodes]
    impaired = detect_impaired_sensors([e.sonar for e in episodes])
    allowed = [i for i in range(sonar.NUM_SENSORS) if i not in impaired]
    control_steps = sum(len(e.actions) - 1 for e in episodes)
    s = _Stepper("corner_t")
    s.copy_state()
    start = mujoco.MjData(s.model)
    mujoco.mj_copyData(start, s.model, s.scratch)

    def physics() -> None:
        mujoco.mj_copyData(s.scratch, s.model, start)
        s.bare_physics(control_steps)

    learned, physics_times, skill, kept = [], [], None, 0
    for k in range(1 + repeats):  # the first learning is the warm-up
        t0 = time.perf_counter()
        skill, report = learn_skill(pairs, allowed=allowed)
        t_learn = time.perf_counter() - t0
        t_physics = _timed(physics)
        kept = report.kept
        if k >= 1:
            learned.append(t_learn)
            physics_times.append(t_physics)

    # C_S on states like the ones it was trained on: its centres, moved a little.
    net = skill.control
    rng = np.random.default_rng(0)
    centres = net.centers.detach().numpy()
    x = centres[rng.integers(0, len(centres), kept)]
    x = torch.as_tensor(x + rng.normal(0.0, 0.05, x.shape))
    rows = list(x[:, None, :])
    batch, loop = [], []
    with torch.no_grad():
        for k in range(WARMUP + repeats):
            t_batch = _timed(lambda: net(x))
            t_loop = _timed(lambda: [net(row) for row in rows])
            if k >= WARMUP:
                batch.append(t_batch)
                loop.append(t_loop)
    # One control step's network calls on each state, now (numpy) and before (torch), each
    # over the bare physics of as many control periods, timed right after it.
    states = [row[0].numpy() for row in rows]

    def periods() -> None:
        mujoco.mj_copyData(s.scratch, s.model, start)
        s.bare_physics(len(states))

    step_now, step_before, physics_now, physics_before = [], [], [], []
    for k in range(WARMUP + repeats):
        t_now = _timed(lambda: [skill_step_numpy(skill, x) for x in states])
        p_now = _timed(periods)
        t_before = _timed(lambda: [skill_step_torch(skill, x) for x in states])
        p_before = _timed(periods)
        if k >= WARMUP:
            step_now.append(t_now)
            physics_now.append(p_now)
            step_before.append(t_before)
            physics_before.append(p_before)
    return {
        "learn_over_physics": {
            **_figure(learned, physics_times),
            "demonstrations": len(episodes),
            "control_steps": control_steps,
        },
        "rbf_forward_batch_over_loop": {
            **_figure(batch, loop),
            "units": net.n_units,
            "inputs": net.n_inputs,
            "batch": kept,
        },
        "skill_step_over_physics": {
            **_figure(step_now, physics_now, step_before, physics_before),
            "states": len(states),
        },
    }


def profile_control_step(task: str = "corner_t", steps: int = PROFILE_STEPS) -> list[dict]:
    """The top entries (by own time) of a cProfile of `steps` random control steps."""
    s = _Stepper(task)
    actions = [s.action() for _ in range(steps)]
    profiler = cProfile.Profile()
    for action in actions:
        if s.timestep.last():
            s.timestep = s.env.reset()
        profiler.enable()
        s.step(action)
        profiler.disable()
    stats = pstats.Stats(profiler)
    rows = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)
    top = []
    for (filename, line, name), (_, calls, tottime, cumtime, _) in rows[:_PROFILE_TOP]:
        where = f"{Path(filename).name}:{line}({name})" if line else name
        top.append(
            {
                "function": where,
                "calls_per_step": calls / steps,
                "own_s_per_step": tottime / steps,
                "cumulative_s_per_step": cumtime / steps,
            }
        )
    return top


def replication_figures(seeds: int = 4) -> dict[str, dict[str, float]]:
    """One seed of `priamos replicate` over the bare physics of all its sub-steps (also with
    the control step as before), and seeds per second with 2 warm workers over 1
    (`parallel_speedup`). Each is timed once (a seed takes seconds, not microseconds, so a
    median over repeats would cost minutes); both sides in this run."""
    config = ReplicateConfig(rerun=False)
    before = suite.Physics.sub_steps_taken
    simulated_before = suite.Physics.simulated_seconds
    t_seed = _timed(lambda: replicate_seed(0, config))
    sub_steps = suite.Physics.sub_steps_taken - before
    simulated = suite.Physics.simulated_seconds - simulated_before
    with bench_reference.everywhere():
        t_old_seed = _timed(lambda: replicate_seed(0, config))
    env = suite.load("corner_t", {"random": 0})
    env.reset()
    model = env.physics.model.ptr
    scratch = mujoco.MjData(model)
    mujoco.mj_forward(model, scratch)
    t_physics = _timed(lambda: mujoco.mj_step(model, scratch, sub_steps))
    # The fixed reference: the fine 5 ms model's bare mj_step over the seed's simulated time,
    # so that a coarser physics step shows as a gain instead of being divided out.
    fine = suite.load("corner_t", {"random": 0, "physics_step": suite.FINE_PHYSICS_STEP})
    fine.reset()
    fine_model = fine.physics.model.ptr
    fine_scratch = mujoco.MjData(fine_model)
    mujoco.mj_forward(fine_model, fine_scratch)
    fine_steps = round(simulated / suite.FINE_PHYSICS_STEP)
    t_fine = _timed(lambda: mujoco.mj_step(fine_model, fine_scratch, fine_steps))
    return {
        "replicate_over_fine_physics": {
            "ratio": t_seed / t_fine,
            "numerator_s": t_seed,
            "denominator_s": t_fine,
            "before_ratio": t_old_seed / t_fine,
            "before_numerator_s": t_old_seed,
            "simulated_s": float(simulated),
            "physics_step_s": float(env.physics.timestep()),
        },
        "replicate_over_physics": {
            "ratio": t_seed / t_physics,
            "numerator_s": t_seed,
            "denominator_s": t_physics,
            "before_ratio": t_old_seed / t_physics,
            "before_numerator_s": t_old_seed,
            "sub_steps": int(sub_steps),
        },
        "parallel_speedup": parallel_speedup(config, seeds),
    }


def parallel_speedup(config: Any, seeds: int = 4) -> dict[str, Any]:
    """Seeds per second with 2 workers over 1, each pool warm: its workers started and one
    short seed run in each before the clock runs (that start-up is reported apart), and the
    peak resident memory of a worker (to size the workers of a larger machine)."""
    warm_up = dataclasses.replace(config, trials=1, after_starts=1)
    wall, startup, rss = {}, {}, {}
    for workers in (1, 2):
        with WorkerPool(workers) as pool:
            # A seed outside the timed ones, with one trial of one table: every import done,
            # every model compiled, before the clock runs.
            startup[workers] = pool.warm(replicate_seed, seeds, warm_up)
            jobs = {s: (replicate_seed, s, config) for s in range(seeds)}
            start = time.perf_counter()
            done = [future.result() for _, future in pool.jobs(timed_call, jobs)]
            wall[workers] = time.perf_counter() - start
            rss[workers] = max(peak for _, _, peak in done)
    return {
        "ratio": wall[1] / wall[2],
        "numerator_s": wall[2] / seeds,
        "denominator_s": wall[1] / seeds,
        "seeds": seeds,
        "startup_s": {str(w): startup[w] for w in (1, 2)},
        "peak_rss_mb_per_worker": max(rss.values()),
    }
