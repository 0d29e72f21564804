"""`priamos bench`: what one sonar read costs against the physics of one control period.

Speed is reported as ratios measured in one run on one machine, never as absolute targets.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from priamos_mj import sonar, suite


def _median_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def sonar_vs_physics(task: str = "corner_t", repeats: int = 30) -> dict[str, float]:
    """Median seconds of one `sonar.read` and of one control period's sub-steps, and their ratio."""
    env = suite.load(task, {"random": 0})
    env.reset()
    physics = env.physics
    n_sub = round(env.control_timestep() / physics.timestep())
    rng = np.random.RandomState(0)
    physics.command_offset(np.array([0.1, 0.0, 0.0]), env.control_timestep())
    t_sonar = _median_seconds(lambda: sonar.read(physics, rng), repeats)
    t_physics = _median_seconds(lambda: physics.step(n_sub), repeats)
    model, data = physics.model.ptr, physics.data.ptr
    t_raw = _median_seconds(lambda: mujoco.mj_step(model, data, n_sub), repeats)
    t_control = _median_seconds(lambda: env.step(np.zeros(3)), repeats)
    return {
        "sub_steps_per_control_step": float(n_sub),
        "sonar_read_s": t_sonar,
        "physics_period_s": t_physics,
        "raw_mj_step_period_s": t_raw,
        "control_step_s": t_control,
        "sonar_to_physics_ratio": t_sonar / t_physics,
        "sonar_to_raw_mj_step_ratio": t_sonar / t_raw,
    }


def main_bench(task: str, repeats: int) -> None:
    """Print the benchmark."""
    result = sonar_vs_physics(task, repeats)
    n_sub = int(result["sub_steps_per_control_step"])
    print(f"task {task}: {n_sub} physics sub-steps per control step")
    print(f"  one sonar read (24 sensors):      {result['sonar_read_s'] * 1e3:8.3f} ms")
    print(f"  physics sub-steps of one period:  {result['physics_period_s'] * 1e3:8.3f} ms")
    print(f"  ... of which bare mj_step calls:  {result['raw_mj_step_period_s'] * 1e3:8.3f} ms")
    print(f"  one whole control step:           {result['control_step_s'] * 1e3:8.3f} ms")
    print(f"  sonar / physics ratio:            {result['sonar_to_physics_ratio']:8.3f}")
    print(f"  sonar / bare mj_step ratio:       {result['sonar_to_raw_mj_step_ratio']:8.3f}")
