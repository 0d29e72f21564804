"""`priamos bench`: what one sonar read costs against the physics of one control period.

Speed is reported as ratios measured in one run on one machine, never as absolute targets.
"""

from __future__ import annotations

import time

import numpy as np

from priamos_mj import sonar, suite


def _best_of(fn, repeats: int) -> float:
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
    t_sonar = _best_of(lambda: sonar.read(physics, rng), repeats)
    t_physics = _best_of(lambda: physics.step(n_sub), repeats)
    t_control = _best_of(lambda: env.step(np.zeros(3)), repeats)
    return {
        "sub_steps_per_control_step": float(n_sub),
        "sonar_read_s": t_sonar,
        "physics_period_s": t_physics,
        "control_step_s": t_control,
        "sonar_to_physics_ratio": t_sonar / t_physics,
    }


def main_bench(task: str, repeats: int) -> None:
    """Print the benchmark."""
    result = sonar_vs_physics(task, repeats)
    n_sub = int(result["sub_steps_per_control_step"])
    print(f"task {task}: {n_sub} physics sub-steps per control step")
    print(f"  one sonar read (24 sensors):      {result['sonar_read_s'] * 1e3:8.3f} ms")
    print(f"  physics sub-steps of one period:  {result['physics_period_s'] * 1e3:8.3f} ms")
    print(f"  one whole control step:           {result['control_step_s'] * 1e3:8.3f} ms")
    print(f"  sonar / physics ratio:            {result['sonar_to_physics_ratio']:8.3f}")
