"""`WallSet.cast` gives MuJoCo's ray casts bit for bit, and says when it cannot."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import priamos.sim.sonar.model as sonar_model
from priamos import set_pose
from priamos.sim import suite
from priamos.sim.operator import OperatorConfig, follow
from priamos.sim.sonar.wall_rays import WallSet
from tests.conftest import build_scene

FLOOR = '<geom name="floor" type="plane" size="20 20 0.1"/>'


def _walls(physics) -> tuple[WallSet, np.ndarray, int]:
    model, data = physics.model.ptr, physics.data.ptr
    layout = sonar_model._layout(model)
    origins = data.site_xpos[layout.sites].copy()
    walls = WallSet.build(model, data, layout.body, origins[:, 2])
    assert walls is not None and walls.covers(data, walls.heights)
    return walls, origins, layout.body


def _horizontal(rng, shape) -> np.ndarray:
    angle = rng.uniform(-np.pi, np.pi, shape)
    # As horizontal as the sonar's rays: their vertical parts are rounding, about 1e-16.
    return np.stack([np.cos(angle), np.sin(angle), rng.uniform(-2e-16, 2e-16, shape)], -1)


@pytest.mark.parametrize("task", ["corner_t", "corner_l", "docking"])
def test_fans_match_mj_multi_ray_bit_for_bit(task) -> None:
    env = suite.load(task, {"random": 0})
    model, data = env.physics.model.ptr, env.physics.data.ptr
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(40):
        set_pose(env.physics, *rng.uniform(-4.0, 6.0, 2), rng.uniform(-np.pi, np.pi))
        walls, origins, body = _walls(env.physics)
        rays = _horizontal(rng, (24, 7))
        geom, dist, normal = walls.cast(origins, rays.reshape(-1, 3), 5.0, 7)
        for k in range(24):
            want_geom, want_dist = np.empty(7, np.int32), np.empty(7)
            want_normal = np.empty(21)
            mujoco.mj_multiRay(
                model, data, origins[k], rays[k].ravel(), None, 1, body,
                want_geom, want_dist, want_normal, 7, 5.0,
            )  # fmt: skip
            rows = slice(7 * k, 7 * k + 7)
            np.testing.assert_array_equal(geom[rows], want_geom)
            np.testing.assert_array_equal(dist[rows], want_dist)
            np.testing.assert_array_equal(normal[rows], want_normal.reshape(7, 3))
            hits += int(np.sum(want_dist >= 0))
    assert hits > 1000


@pytest.mark.parametrize("task", ["corner_t", "docking"])
def test_rays_from_anywhere_match_mj_ray_bit_for_bit(task) -> None:
    """The second legs start on walls, inside them, anywhere: as mj_ray, without a cutoff."""
    env = suite.load(task, {"random": 0})
    model, data = env.physics.model.ptr, env.physics.data.ptr
    walls, origins, body = _walls(env.physics)
    rng = np.random.default_rng(1)
    starts = np.column_stack([rng.uniform(-5.0, 7.0, (3000, 2)), np.full(3000, origins[0, 2])])
    rays = _horizontal(rng, 3000)
    geom, dist, normal = walls.cast(starts, rays)
    want_geom, want_normal = np.empty(1, np.int32), np.empty(3)
    for m in range(len(starts)):
        want = mujoco.mj_ray(model, data, starts[m], rays[m], None, 1, body, want_geom, want_normal)
        assert (dist[m], geom[m]) == (want, want_geom[0])
        np.testing.assert_array_equal(normal[m], want_normal)


def test_the_operator_in_the_sensors_plane_is_left_to_mujoco() -> None:
    env = suite.load("corner_t", {"random": 0})
    physics = env.physics
    walls, _, _ = _walls(physics)
    follow(physics, OperatorConfig())  # beside the robot, in every beam's plane
    assert not walls.covers(physics.data.ptr, walls.heights)
    follow(physics, OperatorConfig(enabled=False))  # parked below the floor
    assert walls.covers(physics.data.ptr, walls.heights)


def test_a_wall_moved_in_place_is_noticed() -> None:
    physics = build_scene(FLOOR + '<geom name="wall" type="box" pos="2 0 0.5" size="0.1 3 0.5"/>')
    layout = sonar_model._layout(physics.model)
    origins = physics.data.site_xpos[layout.sites]
    walls = WallSet.build(physics.model, physics.data, layout.body, origins[:, 2])
    assert walls is not None and walls.covers(physics.data, walls.heights)
    physics.model.geom_pos[1, 0] = 1.5
    mujoco.mj_forward(physics.model, physics.data)
    assert not walls.covers(physics.data, walls.heights)


@pytest.mark.parametrize(
    "shape",
    [
        '<geom name="pillar" type="cylinder" pos="2 0 0.5" size="0.2 0.5"/>',
        '<geom name="tilted" type="box" pos="2 0 0.5" size="0.1 1 0.5" euler="0 0.3 0"/>',
        '<geom name="kerb" type="box" pos="2 0 0.2" size="0.1 1 0.2"/>',  # top at the sensors
    ],
)
def test_other_shapes_in_the_sensors_plane_are_left_to_mujoco(shape) -> None:
    physics = build_scene(FLOOR + '<geom name="wall" type="box" pos="-2 0 0.5" size="0.1 3 0.5"/>'
                          + shape)  # fmt: skip
    layout = sonar_model._layout(physics.model)
    origins = physics.data.site_xpos[layout.sites]
    if "kerb" in shape:
        # Its top face is 0.4 m high, where the sensors are: not a wall the arrays may take.
        assert abs(origins[0, 2] - 0.4) < 1e-9
    assert WallSet.build(physics.model, physics.data, layout.body, origins[:, 2]) is None


def test_no_rays_cast_nothing() -> None:
    env = suite.load("corner_t", {"random": 0})
    walls, _, _ = _walls(env.physics)
    geom, dist, normal = walls.cast(np.empty((0, 3)), np.empty((0, 3)))
    assert geom.shape == dist.shape == (0,) and normal.shape == (0, 3)
