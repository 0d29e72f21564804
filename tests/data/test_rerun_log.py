"""Recordings of a trial: a file rerun verifies, with the documented entity paths."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from priamos import set_pose
from priamos.data import rerun_log
from priamos.sim import laser, sonar, suite
from priamos.sim.scene_geometry import top_view

RERUN = Path(sys.executable).with_name("rerun")
T = 16
EVENTS = [
    {"step": 2, "kind": "unit_C_S"},
    {"step": 2, "kind": "unit_r_S"},
    {"step": T, "kind": "goal_fired", "correct": False},
    {"step": T, "kind": "goal_corrected"},
    {"step": T, "kind": "evaluation", "value": 0.5},
]


def corner_trial() -> tuple[np.ndarray, np.ndarray]:
    """Poses up the T corridor and round the corner, with the sonar's readings at each."""
    turn = T // 2
    north = np.column_stack([np.zeros(turn), np.linspace(1.2, 5.9, turn), np.full(turn, np.pi / 2)])
    east = np.column_stack(
        [np.linspace(0.3, 3.0, T + 1 - turn), np.full(T + 1 - turn, 5.9), np.zeros(T + 1 - turn)]
    )
    poses = np.vstack([north, east])
    physics = suite.load("corner_t").physics
    readings = []
    for x, y, yaw in poses:
        set_pose(physics, x, y, yaw)
        readings.append(sonar.read(physics))
    return poses, np.asarray(readings)


@pytest.fixture(scope="module")
def trial():
    return corner_trial()


@pytest.fixture(scope="module")
def recording(trial, tmp_path_factory) -> Path:
    poses, readings = trial
    rng = np.random.default_rng(0)
    return rerun_log.log_trial(
        tmp_path_factory.mktemp("rrd") / "1" / "0" / "trial_1.rrd",
        top_view("corner_t"),
        poses,
        readings,
        sample_period=1.0,
        activation_max=rng.uniform(0, 1, T),
        expected=rng.uniform(-1, 1, T),
        evaluation=0.5,
        events=EVENTS,
        title="corner_t seed 0 trial 1",
        operator=poses[:, :2] + [0.0, 0.6],
    )


def chunks(path: Path, *args: str) -> str:
    out = subprocess.run(
        [str(RERUN), "rrd", "print", *args, str(path)],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    return out.stdout


def entity_rows(path: Path) -> dict[str, int]:
    """Rows logged per entity path (static and temporal together)."""
    rows: dict[str, int] = {}
    for n, entity in re.findall(r"with (\d+) rows .*? - (/\S+)", chunks(path)):
        rows[entity] = rows.get(entity, 0) + int(n)
    return rows


def test_the_sonar_sees_the_corridor(trial):
    # The synthetic trial is a real one: walls in range give valid echoes at every sample.
    _, readings = trial
    assert sonar.valid(readings).sum(axis=1).min() >= 4


def test_recording_verifies(recording):
    assert recording.name == "trial_1.rrd" and recording.stat().st_size > 0
    out = subprocess.run(
        [str(RERUN), "rrd", "verify", str(recording)], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert [p.name for p in recording.parent.iterdir()] == ["trial_1.rrd"]  # no temp file left


def test_entity_paths_and_rows(recording):
    rows = entity_rows(recording)
    for entity in (
        "/world/walls",
        "/world/goal",
        "/world/robot/hull",
        "/world/operator",
        "/learner/inserted",
        "/learner/events",
    ):
        assert entity in rows, (entity, sorted(rows))
    # One pose, scan and path per sample; learner values per action (+1: the series style).
    assert rows["/world/robot"] == T + 1
    assert rows["/world/robot/sonar"] == T + 1
    assert rows["/world/path"] == T + 1
    assert rows["/learner/activation_max"] == T + 1
    assert rows["/learner/expected"] == T + 1
    assert rows["/learner/evaluation"] == 2
    # Insertions apart from the other events: two units and a corrected criterion.
    assert rows["/learner/inserted"] == 3
    assert rows["/learner/events"] == 2


def test_timelines_and_insertion_kinds(recording):
    table = chunks(recording, "-vvv", "--entity", "/learner/inserted")
    assert "index_name: step" in table and "index_name: sim_time" in table
    assert "log_time" not in table
    for kind in ("unit_C_S", "unit_r_S", "goal_corrected"):
        assert kind in table


def test_beams_run_from_each_sensor_to_its_range(trial):
    _, readings = trial
    positions, directions = sonar.sensor_layout(suite.load("corner_t").physics)
    beams = rerun_log._beams(positions, directions, readings)
    assert beams.shape == (T + 1, 24, 2, 3)
    np.testing.assert_allclose(beams[:, :, 0], np.broadcast_to(positions, (T + 1, 24, 3)))
    lengths = np.linalg.norm(beams[:, :, 1] - beams[:, :, 0], axis=-1)
    np.testing.assert_allclose(lengths, readings)


def test_minimal_recording(tmp_path, trial):
    poses, readings = trial
    path = rerun_log.log_trial(
        tmp_path / "one.rrd", top_view("docking"), poses[:1] * 0, readings[:1]
    )
    assert "/world/robot" in entity_rows(path)


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"scene": "corner_t"}, "scene"),
        ({"poses": np.zeros((T + 1, 2))}, "poses"),
        ({"poses": np.full((T + 1, 3), np.nan)}, "poses"),
        ({"readings": np.zeros((T, 24))}, "readings"),
        ({"readings": np.zeros((T + 1, 23))}, "readings"),
        ({"activation_max": np.zeros(T + 1)}, "activation_max"),
        ({"expected": [np.inf] * T}, "expected"),
        ({"evaluation": float("nan")}, "evaluation"),
        ({"sample_period": 0.0}, "sample_period"),
        ({"events": [{"step": T + 1, "kind": "unit_C_S"}]}, r"events\[0\]"),
        ({"events": [{"kind": "unit_C_S"}]}, r"events\[0\]"),
        ({"operator": np.zeros((T + 1, 3))}, "operator"),
    ],
)
def test_bad_input_names_it(tmp_path, trial, change, named):
    poses, readings = trial
    kwargs = {"scene": top_view("corner_t"), "poses": poses, "readings": readings, **change}
    with pytest.raises(ValueError, match=named):
        rerun_log.log_trial(tmp_path / "bad.rrd", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_an_error_midway_leaves_no_file(tmp_path, trial, monkeypatch):
    import rerun as rr

    poses, readings = trial
    calls = {"n": 0}
    original = rr.RecordingStream.send_columns

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 2:
            raise RuntimeError("disk gone")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(rr.RecordingStream, "send_columns", failing)
    with pytest.raises(RuntimeError, match="disk gone"):
        rerun_log.log_trial(tmp_path / "trial_1.rrd", top_view("corner_t"), poses, readings)
    assert calls["n"] == 3
    assert list(tmp_path.iterdir()) == []


def test_insertions_are_told_apart():
    assert rerun_log.is_insertion({"step": 0, "kind": "unit_C_S"})
    assert rerun_log.is_insertion({"step": 0, "kind": "error_corrected"})
    assert rerun_log.is_insertion({"step": 0, "kind": "abort", "label": "goal"})
    assert not rerun_log.is_insertion({"step": 0, "kind": "abort", "label": None})
    assert not rerun_log.is_insertion({"step": 0, "kind": "goal_fired", "correct": True})


def test_a_laser_trial_is_drawn_under_its_own_entity(tmp_path, trial):
    poses, _ = trial
    physics = suite.load("corner_t").physics
    readings = []
    for x, y, yaw in poses:
        set_pose(physics, x, y, yaw)
        readings.append(laser.read(physics))
    path = rerun_log.log_trial(
        tmp_path / "laser.rrd", top_view("corner_t", "laser"), poses, np.asarray(readings)
    )
    rows = entity_rows(path)
    assert rows["/world/robot/laser"] == T + 1 and "/world/robot/sonar" not in rows
    assert "/world/robot/laser/echoes" in rows
    with pytest.raises(ValueError, match="sensor"):
        top_view("corner_t", "radar")


def test_an_unknown_task_has_no_top_view():
    with pytest.raises(ValueError, match="task: expected one of"):
        top_view("corner_x")
