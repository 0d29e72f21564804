"""The scene's walls and regions as top-view geometry, read from the model."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.data import rerun_log
from priamos.sim import scene_geometry, suite


def _ray_hits(origin: np.ndarray, direction: np.ndarray, segments: np.ndarray) -> bool:
    """Whether a ray from `origin` along `direction` crosses any segment (a, b) of (N, 2, 2)."""
    a, b = segments[:, 0], segments[:, 1]
    edge = b - a
    det = direction[0] * -edge[:, 1] + edge[:, 0] * direction[1]
    rel = a - origin
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[:, 0] * -edge[:, 1] + edge[:, 0] * rel[:, 1]) / det
        s = (direction[0] * rel[:, 1] - direction[1] * rel[:, 0]) / det
    return bool(np.any((np.abs(det) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)))


@pytest.mark.parametrize("task", suite.ALL_TASKS)
def test_walls_enclose_the_start_region(task):
    # Closed scenes: from anywhere in the start region, every direction meets a wall.
    physics = suite.load(task).physics
    segments = scene_geometry.wall_segments(physics)
    start = scene_geometry.region_outline(physics, "start_region")
    points = np.vstack([start, start.mean(axis=0, keepdims=True)])
    for point in points:
        for angle in np.linspace(0, 2 * np.pi, 36, endpoint=False):
            direction = np.array([np.cos(angle), np.sin(angle)])
            assert _ray_hits(point, direction, segments), (task, point, np.degrees(angle))


def test_a_gap_in_the_walls_is_seen():
    # The property above must be able to fail: without the corridor's end wall the south is open.
    physics = suite.load("corner_t").physics
    names = scene_geometry.wall_names(physics)
    segments = scene_geometry.wall_segments(physics).reshape(len(names), 4, 2, 2)
    kept = np.concatenate(
        [s for n, s in zip(names, segments, strict=True) if n != "wall_corridor_end"]
    )
    centre = scene_geometry.region_outline(physics, "start_region").mean(axis=0)
    assert not _ray_hits(centre, np.array([0.0, -1.0]), kept)


def test_segments_are_the_outlines_edges():
    physics = suite.load("corner_t").physics
    outlines = scene_geometry.wall_outlines(physics)
    segments = scene_geometry.wall_segments(physics)
    assert outlines.shape == (len(scene_geometry.wall_names(physics)), 4, 2)
    assert segments.shape == (4 * len(outlines), 2, 2)
    # Consecutive segments of one wall join, and each wall closes on itself.
    per_wall = segments.reshape(-1, 4, 2, 2)
    np.testing.assert_allclose(per_wall[:, :, 1], np.roll(per_wall[:, :, 0], -1, axis=1))
    # Walls are 0.2 m thick: every outline has an edge of that length.
    lengths = np.linalg.norm(per_wall[:, :, 1] - per_wall[:, :, 0], axis=-1)
    assert np.all(np.isclose(lengths, 0.2, atol=1e-6).any(axis=1))


def test_regions_and_hull():
    physics = suite.load("corner_t").physics
    start = scene_geometry.region_outline(physics, "start_region")
    goal = scene_geometry.region_outline(physics, "goal_region")
    assert start.shape == goal.shape == (4, 2)
    assert goal.mean(axis=0)[0] > start.mean(axis=0)[0]  # the goal lies east, round the corner
    hull = scene_geometry.hull_outline(physics)
    np.testing.assert_allclose(np.ptp(hull, axis=0), [0.70, 0.60])
    closed = rerun_log.closed(hull)
    assert len(closed) == 5 and np.array_equal(closed[0], closed[-1])


def test_the_callers_physics_is_left_alone():
    env = suite.load("corner_t", {"random": 1})
    env.reset()
    before = env.physics.get_state().copy()
    scene_geometry.wall_outlines(env.physics)
    scene_geometry.region_outline(env.physics, "goal_region")
    np.testing.assert_array_equal(env.physics.get_state(), before)


def test_unknown_site_names_it():
    with pytest.raises(ValueError, match="no_such_region"):
        scene_geometry.region_outline(suite.load("corner_t").physics, "no_such_region")
