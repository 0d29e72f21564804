"""Leased environments run as freshly loaded ones, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.sim import suite
from priamos.sim.env_pool import EnvPool, _key
from priamos.sim.operator import OperatorConfig


def _episode(env, action_seed: int, steps: int = 40) -> list:
    """Every number an episode of seeded random actions gives (beyond the limits too)."""
    rng = np.random.default_rng(action_seed)
    spec = env.action_spec()
    ts = env.reset()
    out = [ts.observation["sonar"].tobytes(), suite.privileged(env)["pose"].tobytes()]
    for _ in range(steps):
        ts = env.step(rng.uniform(-1.5 * spec.maximum, 1.5 * spec.maximum))
        info = suite.privileged(env)
        out += [ts.observation["sonar"].tobytes(), ts.observation["odometry"].tobytes()]
        out += [ts.reward, ts.discount, info["pose"].tobytes(), info["collision"]]
        out.append(env.physics.get_state().tobytes())
        if ts.last():
            break
    return out


@pytest.mark.parametrize(
    "task, kwargs",
    [
        ("corner_t", {"end_at_goal": False}),
        ("corner_l", {}),
        ("docking", {"wide_start": True, "end_at_goal": False}),
        ("corner_t", {"operator": OperatorConfig()}),  # the operator walks beside the robot
    ],
)
def test_a_leased_environment_runs_as_a_fresh_one(task, kwargs) -> None:
    pool = EnvPool()
    seeds = [3, 11, 3, 7]  # a seed again, after others
    for k, seed in enumerate(seeds):
        fresh = _episode(suite.load(task, {**kwargs, "random": seed}), action_seed=k)
        with pool.lease(task, {**kwargs, "random": seed}) as env:
            leased = _episode(env, action_seed=k)
        assert leased == fresh, (task, seed)
    assert (pool.loads, pool.reuses) == (1, len(seeds) - 1)


def test_a_leased_environment_is_the_callers_alone() -> None:
    pool = EnvPool()
    with pool.lease("corner_t", {"random": 0}) as a, pool.lease("corner_t", {"random": 1}) as b:
        assert a is not b
    with pool.lease("corner_t", {"random": 2}) as c:
        assert c in (a, b)
    with pool.lease("corner_l", {"random": 2}) as d:
        assert d not in (a, b)  # other settings, another environment
    assert pool.loads == 3 and len(pool) == 3


def test_a_leased_environment_starts_a_new_episode_on_its_first_step() -> None:
    pool = EnvPool()
    with pool.lease("corner_t", {"random": 0}) as env:
        env.reset()
        env.step(np.zeros(3))  # given back mid-episode, with a viewer's callback set
        env.physics.substep_callback = lambda: None
    with pool.lease("corner_t", {"random": 0}) as again:
        assert again is env and again.physics.substep_callback is None
        assert again.step(np.zeros(3)).first()


def test_what_cannot_be_kept_is_loaded_fresh_each_time() -> None:
    pool = EnvPool()
    for _ in range(2):  # a random state, not a seed: nothing to reseed it with
        with pool.lease("corner_t", {"random": np.random.RandomState(0)}):
            pass
    assert (pool.loads, pool.reuses, len(pool)) == (2, 0, 0)
    # What an environment is kept under: every setting but the seed, where all compare.
    assert _key("corner_t", {"random": 0, "end_at_goal": False}) == _key(
        "corner_t", {"end_at_goal": False, "random": 5}
    )
    assert _key("corner_t", {"random": 0}) != _key("corner_l", {"random": 0})
    assert _key("corner_t", {"random": 0, "start_site": ["a"]}) is None  # unhashable
    assert _key("corner_t", {"random": True}) is None  # a bool is no seed


def test_the_pool_keeps_at_most_max_idle() -> None:
    pool = EnvPool(max_idle=1)
    with pool.lease("corner_t", {"random": 0}), pool.lease("corner_t", {"random": 1}):
        pass
    assert len(pool) == 1
    with pytest.raises(ValueError, match="max_idle"):
        EnvPool(max_idle=-1)
