"""Recording demonstrations: run a teacher in a suite task and keep what the robot saw and did."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from priamos_mj import demos, suite
from priamos_mj.operator import OperatorConfig
from priamos_mj.sonar import NUM_SENSORS, sensor_layout
from priamos_mj.teacher import TEACHERS, ScriptedTeacher, TeacherConfig

# A sensor counts as impaired by the operator when the operator was its echo this often.
OPERATOR_SHARE = 0.25


def episode_seed(seed: int, index: int) -> int:
    """The environment seed of episode `index` of a recording started with `seed`."""
    return seed + index


def record_episode(env: Any, policy: Callable[[Any], np.ndarray]) -> demos.Episode:
    """Reset `env` and run `policy(env) -> action` until the episode ends.

    Sample t holds the scan y(t), the action u(t) taken after it and the reward that followed;
    the last sample is the final state y(T) with a null action, as in the paper's
    ((y(0), u(0)), ..., (y(T), u(T))).
    """
    period = env.control_timestep()
    sonar, actions, rewards, poses, hits = [], [], [], [], []
    timestep = env.reset()
    if hasattr(policy, "reset"):
        policy.reset(env)
    while True:
        privileged = suite.privileged(env)
        sonar.append(timestep.observation["sonar"])
        poses.append(privileged["pose"])
        hits.append(privileged["operator_sensors"])
        if timestep.last():
            actions.append(np.zeros(3))
            rewards.append(0.0)
            break
        action = np.asarray(policy(env), dtype=np.float64)
        timestep = env.step(action)
        actions.append(action)
        rewards.append(float(timestep.reward))
    T = len(sonar)
    share = np.mean(hits, axis=0)
    return demos.Episode(
        sonar=np.array(sonar),
        actions=np.array(actions),
        rewards=np.array(rewards),
        dones=np.arange(T) == T - 1,
        poses=np.array(poses),
        timestamps=np.arange(T) * period,
        operator_sensors=[int(i) for i in np.flatnonzero(share >= OPERATOR_SHARE)],
        success=bool(suite.privileged(env)["success"]),
    )


class TeacherPolicy:
    """A scripted teacher as a policy: `reset(env)`, then `policy(env) -> action`."""

    def __init__(self, config: TeacherConfig, seed: int) -> None:
        self.teacher = ScriptedTeacher(config, np.random.default_rng(seed))
        self._bounds: np.ndarray | None = None

    def reset(self, env: Any) -> None:
        self.teacher.reset(env)
        self._bounds = env.action_spec().maximum

    def __call__(self, env: Any) -> np.ndarray:
        return self.teacher.act(env, self._bounds)


def demonstration_env(task: str, seed: int, operator: OperatorConfig | None = None) -> Any:
    """A suite environment set up for demonstrations: the operator walks beside the robot."""
    return suite.load(task, {"random": seed, "operator": operator or OperatorConfig()})


def record(task: str, episodes: int, seed: int, out: str | Path, *, overwrite: bool = False,
           teacher: TeacherConfig | None = None, operator: OperatorConfig | None = None,
           only_successful: bool = True, max_attempts: int | None = None,
           ) -> Iterator[demos.Episode]:  # fmt: skip
    """Record `episodes` scripted demonstrations of `task` into the HDF5 file `out`.

    A generator: yields each episode once it is durable on disk (for progress bars). Failed
    attempts are dropped when `only_successful`, as a person would discard a failed run.
    """
    if task not in suite.ALL_TASKS:
        raise ValueError(f"unknown task {task!r}: expected one of {list(suite.ALL_TASKS)}")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    config = teacher or TEACHERS[task]
    operator = operator or OperatorConfig()
    env = demonstration_env(task, seed, operator)
    positions, directions = sensor_layout(env.physics)
    max_attempts = max_attempts or 3 * episodes
    with demos.DemoWriter(
        out, task=task, seed=seed, sample_period=env.control_timestep(),
        sensor_positions=positions, sensor_directions=directions, overwrite=overwrite,
        env_kwargs={"operator": {"side": operator.side, "distance": operator.distance,
                                 "behind": operator.behind, "enabled": operator.enabled}},
        extra_attrs={"teacher": "scripted", "episode_seed": "seed + attempt index",
                     "num_sensors": NUM_SENSORS},
    ) as writer:  # fmt: skip
        kept = 0
        for attempt in range(max_attempts):
            env = demonstration_env(task, episode_seed(seed, attempt), operator)
            episode = record_episode(env, TeacherPolicy(config, episode_seed(seed, attempt)))
            if only_successful and not episode.success:
                continue
            writer.add(episode)
            kept += 1
            yield episode
            if kept == episodes:
                return
    raise RuntimeError(
        f"only {kept} of {episodes} demonstrations of {task} succeeded in {max_attempts} attempts"
    )
