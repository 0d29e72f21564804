"""The replication's pictures: a PNG of each kind, from the model's scene, bad input refused."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from priamos.experiments.replication import plots

OURS = {
    "C_S": {"mean": [5.2, 2.1, 1.0, 0.4], "lo": [3.9, 1.2, 0.3, 0.0], "hi": [6.5, 3.0, 1.7, 0.9]},
    "r_S": {"mean": [4.8, 2.0, 0.9, 0.5], "lo": [3.5, 1.1, 0.2, 0.0], "hi": [6.1, 2.9, 1.6, 1.0]},
    "t_S": {"mean": [1.0, 0.6, 0.2, 0.1], "lo": [0.7, 0.3, 0.0, 0.0], "hi": [1.3, 0.9, 0.4, 0.3]},
    "e_S": {"mean": [0.3, 0.2, 0.0, 0.0], "lo": [0.0, 0.0, 0.0, 0.0], "hi": [0.6, 0.5, 0.0, 0.0]},
    "success": {
        "rate": [0.2, 0.5, 0.7, 0.8],
        "lo": [0.06, 0.3, 0.48, 0.58],
        "hi": [0.44, 0.7, 0.86, 0.92],
    },
}
PAPER = {"C_S": [7, 3, 0, 0], "r_S": [7, 3, 0, 0], "t_S": [1, 1, 0, 0], "success": [0, 0, 1, 1]}


def png_size(path) -> tuple[int, int]:
    with Image.open(path) as image:
        assert image.format == "PNG"
        image.load()
        return image.size


def test_plot_table_writes_a_png(tmp_path):
    path = plots.plot_table("1", OURS, PAPER, tmp_path / "sub" / "table_1.png")
    assert path.stat().st_size > 10_000
    width, height = png_size(path)
    assert 800 <= width <= 1600 and 300 <= height <= 800
    assert [p.name for p in path.parent.iterdir()] == ["table_1.png"]


def test_plot_table_draws_the_papers_points(tmp_path):
    # The paper's markers are drawn: a plot without them differs.
    with_paper = plots.plot_table("2", OURS, PAPER, tmp_path / "a.png")
    without = plots.plot_table("2", OURS, {}, tmp_path / "b.png")
    with Image.open(with_paper) as a, Image.open(without) as b:
        assert np.asarray(a).shape == np.asarray(b).shape
        assert np.any(np.asarray(a) != np.asarray(b))


@pytest.mark.parametrize(
    ("table", "ours", "paper", "named"),
    [
        ("4", OURS, PAPER, "table"),
        ("1", {k: v for k, v in OURS.items() if k != "e_S"}, PAPER, "e_S"),
        ("1", {**OURS, "C_S": {"mean": [1, 2, 3], "lo": [0] * 3, "hi": [4] * 3}}, PAPER, "C_S"),
        ("1", {**OURS, "r_S": {"mean": [1] * 4, "lo": [2] * 4, "hi": [3] * 4}}, PAPER, "r_S"),
        (
            "1",
            {**OURS, "success": {"rate": [np.nan] * 4, "lo": [0] * 4, "hi": [1] * 4}},
            PAPER,
            "success",
        ),
        ("1", OURS, {**PAPER, "t_S": [1, 0]}, "t_S"),
        ("1", OURS, {**PAPER, "C_X": [1, 0, 0, 0]}, "C_X"),
    ],
)
def test_plot_table_bad_input_names_it(tmp_path, table, ours, paper, named):
    with pytest.raises(ValueError, match=named):
        plots.plot_table(table, ours, paper, tmp_path / "t.png")
    assert list(tmp_path.iterdir()) == []


def corridor_path(rng, n=25) -> np.ndarray:
    north = np.column_stack([rng.normal(0, 0.05, n), np.linspace(1.2, 5.9, n)])
    east = np.column_stack([np.linspace(0.2, 3.0, n), 5.9 + rng.normal(0, 0.05, n)])
    return np.vstack([north, east])


def test_plot_paths_writes_a_png(tmp_path):
    rng = np.random.default_rng(0)
    demos = [corridor_path(rng) for _ in range(10)]
    trials = {"1": [corridor_path(rng)[:30] for _ in range(3)], "4": [corridor_path(rng)]}
    path = plots.plot_paths("corner_t", demos, trials, tmp_path / "paths_corner_t.png")
    assert path.stat().st_size > 10_000
    width, height = png_size(path)
    assert 600 <= width <= 1200 and 400 <= height <= 1200


@pytest.mark.parametrize("task", ["corner_l", "docking"])
def test_plot_paths_every_scene(tmp_path, task):
    path = plots.plot_paths(task, [np.array([[0.0, -1.6], [0.0, 1.0]])], {}, tmp_path / "p.png")
    assert png_size(path)[0] > 0


@pytest.mark.parametrize(
    ("task", "demos", "trials", "named"),
    [
        ("corner_x", [], {}, "task"),
        ("corner_t", [np.zeros((3, 3))], {}, r"demo_paths\[0\]"),
        ("corner_t", [], {"1": [np.zeros((0, 2))]}, r"trial_paths\['1'\]\[0\]"),
        ("corner_t", [], {"4": [np.full((2, 2), np.nan)]}, r"trial_paths\['4'\]\[0\]"),
    ],
)
def test_plot_paths_bad_input_names_it(tmp_path, task, demos, trials, named):
    with pytest.raises(ValueError, match=named):
        plots.plot_paths(task, demos, trials, tmp_path / "p.png")
    assert list(tmp_path.iterdir()) == []
