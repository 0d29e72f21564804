"""Suite environments lent out and taken back within one process.

An experiment runs hundreds of short episodes per seed, each from its own seeded start (a
replication seed evaluates 180 fresh starts). Loading a task compiles its scene, builds
dm_control's named indexing and, on the first scans, the sonar's wall tables: about 7 ms, a
tenth of a seed's time. `EnvPool.lease` hands out an environment with the same task and
settings that an earlier run gave back, its task's random state seeded anew, so that it runs
as `suite.load(task, {"random": seed, ...})` would, bit for bit
(`tests/sim/test_env_pool.py`): a reset restores MuJoCo's data to what a fresh MjData
holds, and the task sets everything else it keeps at the start of an episode.

A leased environment is the caller's alone until the `with` block ends; two leases of the
same settings at once get two environments. Settings that cannot be compared (an unhashable
value) or a `random` that is not a seed get a fresh environment, which is not kept.
"""

from __future__ import annotations

import collections
import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np

from priamos.sim import suite

_MAX_IDLE = 64  # environments kept between leases, over all settings (each about 1 MB): a
# batch of fresh starts leases one per start (20 in a replication), for three tasks


class EnvPool:
    """Idle suite environments by (task, settings other than `random`), most recent last."""

    def __init__(self, max_idle: int = _MAX_IDLE) -> None:
        if not isinstance(max_idle, int) or max_idle < 0:
            raise ValueError(f"max_idle: expected a count >= 0, got {max_idle!r}")
        self.max_idle = max_idle
        self._idle: collections.OrderedDict[tuple, list] = collections.OrderedDict()
        self.loads = 0  # environments built (for tests and benchmarks)
        self.reuses = 0

    @contextlib.contextmanager
    def lease(self, task: str, task_kwargs: dict | None = None) -> Iterator[Any]:
        """An environment of `suite.load(task, task_kwargs)`, given back when the block ends."""
        kwargs = dict(task_kwargs or {})
        key = _key(task, kwargs)
        env = self._take(key, kwargs.get("random")) if key is not None else None
        if env is None:
            env = suite.load(task, kwargs)
            self.loads += 1
        try:
            yield env
        finally:
            if key is not None:
                self._give_back(key, env)

    def __len__(self) -> int:
        return sum(len(envs) for envs in self._idle.values())

    def clear(self) -> None:
        self._idle.clear()

    def _take(self, key: tuple, seed: Any) -> Any | None:
        envs = self._idle.get(key)
        if not envs:
            return None
        env = envs.pop()
        if not envs:
            del self._idle[key]
        env.task.reseed(seed)
        env.restart()
        self.reuses += 1
        return env

    def _give_back(self, key: tuple, env: Any) -> None:
        # A viewer's sub-step callback (the refinement window's) belongs to the lease.
        env.physics.substep_callback = None
        if self.max_idle == 0:
            return
        self._idle.setdefault(key, []).append(env)
        self._idle.move_to_end(key)
        while len(self) > self.max_idle:  # the least recently given back go first
            oldest = next(iter(self._idle))
            self._idle[oldest].pop(0)
            if not self._idle[oldest]:
                del self._idle[oldest]


def _key(task: str, kwargs: dict) -> tuple | None:
    """What an environment is kept under: the task and its settings but the seed; None where
    they cannot be compared or the seed is not one (then nothing is kept)."""
    seed = kwargs.get("random")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
        return None
    # A mapping setting (the sonar's, {"critical_angle_deg": 30.0}) is compared by its items.
    rest = tuple(
        sorted(
            (k, tuple(sorted(v.items())) if isinstance(v, dict) else v)
            for k, v in kwargs.items()
            if k != "random"
        )
    )
    try:
        hash(rest)
    except TypeError:
        return None
    return (task, rest)


default_pool = EnvPool()


def lease(task: str, task_kwargs: dict | None = None) -> contextlib.AbstractContextManager:
    """`EnvPool.lease` on this process's pool."""
    return default_pool.lease(task, task_kwargs)
