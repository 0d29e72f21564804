"""One trial of a skill as a rerun recording: the robot in its scene, its sonar, and the learner.

A table of counts (units inserted, success) says what refinement did, not where or why. A
recording of each trial lets a reader watch it: the robot's pose and path in the scene seen from
above, every sonar beam coloured by whether its echo was valid (the learner sees only the valid
ones), and beside it the learner's side of the same run on the same timeline: the largest
activation of C_S (low where the situation is new, which is where units get inserted), the critic's
expectation r_S, the user's evaluation at the end, and each inserted unit or region as an event.

Layout of a recording (application id "priamos"):

    world/walls            static   wall outlines (a `SceneOutline`, from
                                    `priamos.sim.scene_geometry.top_view`)
    world/start_region     static   the start region's outline
    world/goal             static   the goal region's outline
    world/robot            per step Transform3D of the pose (x, y, yaw)
    world/robot/hull       static   the hull's outline, with a heading mark
    world/robot/sonar      per step one beam per sensor, green valid, grey lost
    world/robot/sonar/echoes        the valid echoes as points
    world/robot/laser      (a laser skill's trial) the same for the scanners' 24 sectors
    world/operator         per step the operator's position, where given
    world/path             per step the path so far
    learner/activation_max per action   Scalars
    learner/expected       per action   Scalars (r_S)
    learner/evaluation     last step    Scalars (the user's verdict)
    learner/inserted       at its step  TextLog per inserted unit or region, with its kind
    learner/events         at its step  TextLog per other event (criteria, abort, evaluation)

Timelines: `step` (sequence, the sample index 0..T) and `sim_time` (step * sample_period s).
The file is written to a temporary name in the target folder and renamed when complete, so an
error leaves no partial recording behind. No MuJoCo here: the scene comes as plain arrays
(`SceneOutline`), which the simulation reads from its compiled model
(`priamos.sim.scene_geometry.top_view`) and a real robot's map could give as well.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from priamos.data.atomic import atomic_path
from priamos.data.readings import MAX_RANGE, NUM_SENSORS, valid
from priamos.data.sensors import SENSORS, SensorSpec, sensor_spec


@dataclasses.dataclass(frozen=True)
class SceneOutline:
    """A task's scene from above, as a recording draws it: world metres, each outline a
    polygon's corners counter-clockwise (`closed` repeats the first to draw it)."""

    task: str
    sensor: str  # whose layout `sensor_positions` is: a key of `priamos.data.sensors.SENSORS`
    walls: np.ndarray  # (W, 4, 2) each wall's top-view corners
    goal: np.ndarray  # (4, 2) the goal region
    start: np.ndarray  # (4, 2) the start region
    hull: np.ndarray  # (k, 2) the robot's hull in its own frame
    sensor_positions: np.ndarray  # (24, 3) in the robot's frame, of the sensor recorded
    sensor_directions: np.ndarray  # (24, 3) unit beam directions in the robot's frame


def closed(outline: np.ndarray) -> np.ndarray:
    """An outline with its first corner repeated at the end (a closed polyline)."""
    outline = np.asarray(outline)
    return np.concatenate([outline, outline[:1]], axis=0)


APPLICATION_ID = "priamos"
STEP_TIMELINE = "step"
TIME_TIMELINE = "sim_time"
INSERTION_KINDS = ("unit_C_S", "unit_r_S", "goal_corrected", "error_corrected")

_VALID_COLOUR = (40, 180, 70)
_LOST_COLOUR = (150, 150, 150)
_WALL_COLOUR = (120, 100, 80)
_GOAL_COLOUR = (220, 60, 40)
_START_COLOUR = (60, 160, 60)
_ROBOT_COLOUR = (40, 70, 160)
_PATH_COLOUR = (40, 70, 160)
_OPERATOR_COLOUR = (200, 120, 20)
_FLOOR_Z = 0.01  # lines just above the floor, so that a 3D view does not hide them in it


def _require(name: str, condition: bool, expected: str, found: Any) -> None:
    if not condition:
        raise ValueError(f"{name}: expected {expected}, got {found}")


def _as_array(name: str, values: Any, shape: tuple[int, ...], expected: str) -> np.ndarray:
    """`values` as float64 of `shape` (-1: any length), finite, or a ValueError naming it."""
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {expected}, got {type(values).__name__}") from None
    ok = arr.ndim == len(shape) and all(
        s in (-1, n) for s, n in zip(shape, arr.shape, strict=False)
    )
    _require(name, ok, expected, f"shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name}: expected finite values, got {arr[first]} at index {first}")
    return arr


def is_insertion(event: Mapping[str, Any]) -> bool:
    """Whether an event inserted a unit (C_S, r_S) or a region (t_S, e_S).

    An abort inserts a region only when the user labelled the state (goal or error).
    """
    kind = event["kind"]
    return kind in INSERTION_KINDS or (kind == "abort" and event.get("label") is not None)


def _event_text(event: Mapping[str, Any]) -> str:
    extra = ", ".join(f"{k}={v}" for k, v in event.items() if k not in ("step", "kind"))
    return f"{event['kind']} ({extra})" if extra else str(event["kind"])


def _check_events(events: Iterable[Mapping[str, Any]], last_step: int) -> list[Mapping[str, Any]]:
    checked = []
    for i, event in enumerate(events):
        name = f"events[{i}]"
        _require(name, isinstance(event, Mapping), "a dict", type(event).__name__)
        _require(name, "step" in event and "kind" in event, "keys 'step' and 'kind'", event)
        step, kind = event["step"], event["kind"]
        ok = isinstance(step, int | np.integer) and not isinstance(step, bool)
        _require(
            f"{name}['step']", ok and 0 <= step <= last_step, f"an int in 0..{last_step}", step
        )
        _require(f"{name}['kind']", isinstance(kind, str) and kind != "", "a kind string", kind)
        checked.append(event)
    return checked


def _beams(
    positions: np.ndarray, directions: np.ndarray, readings: np.ndarray, lost: float = MAX_RANGE
) -> np.ndarray:
    """(n, 24, 2, 3) beam segments in the robot's frame, sensor to the measured range, for
    readings (n, 24); a lost return is drawn at `lost`."""
    ranges = np.minimum(readings, lost)[:, :, None]
    ends = positions[None] + ranges * directions[None]
    return np.stack([np.broadcast_to(positions, ends.shape), ends], axis=2)


def _strip(xy: np.ndarray, z: float = _FLOOR_Z) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z)])


def blueprint(poses: np.ndarray, walls: np.ndarray) -> Any:
    """The layout a recording opens on: the scene from above, the learner's plots beside it."""
    corners = np.concatenate([walls.reshape(-1, 2), poses[:, :2]])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    centre = (lo + hi) / 2
    # High enough that the whole scene fits a 60 degree field of view with some margin.
    height = 1.2 * float(np.max(hi - lo)) / (2 * math.tan(math.radians(30))) + 1.0
    top = rrb.Spatial3DView(
        origin="world",
        name="top view",
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=[centre[0], centre[1] - 0.05 * height, height],
            look_target=[centre[0], centre[1], 0.0],
            eye_up=[0.0, 0.0, 1.0],
        ),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            origin="learner",
            name="learner",
            contents=[
                "learner/activation_max",
                "learner/expected",
                "learner/evaluation",
            ],
        ),
        rrb.TextLogView(origin="learner", name="inserted and events"),
        row_shares=[2, 1],
    )
    return rrb.Blueprint(rrb.Horizontal(top, plots, column_shares=[3, 2]), collapse_panels=True)


def log_trial(
    path: str | os.PathLike,
    scene: SceneOutline,
    poses: np.ndarray,
    readings: np.ndarray,
    *,
    sample_period: float = 1.0,
    activation_max: np.ndarray | None = None,
    expected: np.ndarray | None = None,
    evaluation: float | None = None,
    events: Iterable[Mapping[str, Any]] = (),
    title: str = "",
    operator: np.ndarray | None = None,
) -> Path:
    """Write one trial in `scene` to the rerun recording `path` and return its path.

    poses: (T+1, 3) world x, y (m) and yaw (rad) at each sample; readings: (T+1, 24) sonar
    readings (m, MAX_RANGE = no echo) at the same samples; activation_max and expected: (T,)
    C_S's largest activation and r_S when each action was chosen; evaluation: the user's
    verdict, logged at the last step; events: dicts with "step" (0..T) and "kind" (e.g.
    "unit_C_S", "goal_fired", "abort"), other keys shown with them; operator: (T+1, 2) the
    operator's world x, y where one walked beside the robot. The readings are the scene's
    sensor's ("laser": the scanners' 24 sectors, drawn from the scanners, under
    `world/robot/laser`). Bad input raises a ValueError naming it, before any file is made.
    """
    what = "a SceneOutline (priamos.sim.scene_geometry.top_view)"
    _require("scene", isinstance(scene, SceneOutline), what, type(scene).__name__)
    spec = sensor_spec(scene.sensor)
    task = scene.task
    poses = _as_array("poses", poses, (-1, 3), "shape (T+1, 3): x, y, yaw per sample")
    _require("poses", len(poses) >= 1, "at least one sample", "shape (0, 3)")
    n = len(poses)
    T = n - 1
    readings = _as_array("readings", readings, (n, NUM_SENSORS), f"shape ({n}, {NUM_SENSORS})")
    _require("readings", bool(np.all(readings >= 0)), "readings >= 0 m", readings.min())
    ok = isinstance(sample_period, int | float) and math.isfinite(sample_period)
    _require("sample_period", ok and sample_period > 0, "a positive number of s", sample_period)
    learner: dict[str, np.ndarray] = {}
    for name, values in (("activation_max", activation_max), ("expected", expected)):
        if values is not None:
            learner[name] = _as_array(name, values, (T,), f"shape ({T},): one per action")
    if evaluation is not None:
        ok = isinstance(evaluation, int | float | np.floating) and math.isfinite(evaluation)
        _require("evaluation", ok, "a finite number", evaluation)
    if operator is not None:
        operator = _as_array("operator", operator, (n, 2), f"shape ({n}, 2): x, y per sample")
    events = _check_events(events, T)

    walls, goal, start, hull = scene.walls, scene.goal, scene.start, scene.hull
    positions, directions = scene.sensor_positions, scene.sensor_directions
    sensor_z = float(positions[0, 2])

    path = Path(path)
    with atomic_path(path) as tmp:
        _write(
            tmp,
            task=task,
            title=title or f"{task}: {path.stem}",
            poses=poses,
            readings=readings,
            sample_period=float(sample_period),
            learner=learner,
            evaluation=evaluation,
            events=events,
            operator=operator,
            geometry=(walls, goal, start, hull, positions, directions, sensor_z),
            sensor=spec,
        )
    return path


def _write(
    tmp: Path,
    *,
    task: str,
    title: str,
    poses: np.ndarray,
    readings: np.ndarray,
    sample_period: float,
    learner: dict[str, np.ndarray],
    evaluation: float | None,
    events: list[Mapping[str, Any]],
    operator: np.ndarray | None,
    geometry: tuple,
    sensor: SensorSpec = SENSORS["sonar"],
) -> None:
    walls, goal, start, hull, positions, directions, sensor_z = geometry
    rec = rr.RecordingStream(APPLICATION_ID)
    rec.save(tmp, default_blueprint=blueprint(poses, walls))
    try:
        # The trial's own clocks only: a wall-clock timeline would differ between two runs of
        # the same seed and means nothing to a reader.
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(title)
        rec.log(
            "world/walls",
            rr.LineStrips3D(
                [_strip(closed(w)) for w in walls],
                colors=_WALL_COLOUR,
                radii=0.03,
            ),
            static=True,
        )
        for entity, outline, colour in (
            ("world/goal", goal, _GOAL_COLOUR),
            ("world/start_region", start, _START_COLOUR),
        ):
            rec.log(
                entity,
                rr.LineStrips3D([_strip(closed(outline))], colors=colour, radii=0.02),
                static=True,
            )
        heading = np.array([[0.0, 0.0], [float(hull[:, 0].max()), 0.0]])
        rec.log(
            "world/robot/hull",
            rr.LineStrips3D(
                [_strip(closed(hull), sensor_z), _strip(heading, sensor_z)],
                colors=_ROBOT_COLOUR,
                radii=0.02,
            ),
            static=True,
        )

        # A single point of a line series would not show: the verdict is drawn as a point.
        rec.log(
            "learner/activation_max", rr.SeriesLines(names="max activation of C_S"), static=True
        )
        rec.log("learner/expected", rr.SeriesLines(names="r_S (expected)"), static=True)
        rec.log(
            "learner/evaluation",
            rr.SeriesPoints(names="evaluation", colors=_GOAL_COLOUR, marker_sizes=6.0),
            static=True,
        )

        # The per-sample data goes in as columns, one call per entity: a trial of 200 samples
        # logged call by call takes half a second, which a replication pays per trial.
        n = len(poses)
        steps = np.arange(n)
        times = [
            rr.TimeColumn(STEP_TIMELINE, sequence=steps),
            rr.TimeColumn(TIME_TIMELINE, duration=steps * sample_period),
        ]
        half_yaw = poses[:, 2] / 2
        rec.send_columns(
            "world/robot",
            indexes=times,
            columns=rr.Transform3D.columns(
                translation=np.column_stack([poses[:, :2], np.zeros(n)]),
                quaternion=np.column_stack(
                    [np.zeros(n), np.zeros(n), np.sin(half_yaw), np.cos(half_yaw)]
                ),
            ),
        )
        is_valid = valid(readings, sensor.valid_lo, sensor.valid_hi)
        beams = _beams(positions, directions, readings, sensor.lost)
        ends = beams[:, :, 1]
        flat_valid = is_valid.reshape(-1)
        rec.send_columns(
            f"world/robot/{sensor.name}",
            indexes=times,
            columns=rr.LineStrips3D.columns(
                strips=beams.reshape(-1, 2, 3),
                colors=np.where(flat_valid[:, None], _VALID_COLOUR, _LOST_COLOUR),
                radii=np.where(flat_valid, 0.015, 0.005),
            ).partition([NUM_SENSORS] * n),
        )
        counts = is_valid.sum(axis=1)
        rec.send_columns(
            f"world/robot/{sensor.name}/echoes",
            indexes=times,
            columns=rr.Points3D.columns(
                positions=ends[is_valid].reshape(-1, 3),
                colors=np.tile(_VALID_COLOUR, (int(counts.sum()), 1)),
                radii=np.full(int(counts.sum()), 0.05),
            ).partition(counts.tolist()),
        )
        rec.send_columns(
            "world/path",
            indexes=times,
            columns=rr.LineStrips3D.columns(
                strips=[_strip(poses[: k + 1, :2]) for k in range(n)],
                colors=np.tile(_PATH_COLOUR, (n, 1)),
                radii=np.full(n, 0.02),
            ),
        )
        if operator is not None:
            rec.send_columns(
                "world/operator",
                indexes=times,
                columns=rr.Points3D.columns(
                    positions=np.column_stack([operator, np.full(n, 0.9)]),
                    colors=np.tile(_OPERATOR_COLOUR, (n, 1)),
                    radii=np.full(n, 0.2),
                ),
            )
        T = n - 1
        if T > 0:
            action_times = [
                rr.TimeColumn(STEP_TIMELINE, sequence=steps[:T]),
                rr.TimeColumn(TIME_TIMELINE, duration=steps[:T] * sample_period),
            ]
            for name, values in learner.items():
                rec.send_columns(
                    f"learner/{name}",
                    indexes=action_times,
                    columns=rr.Scalars.columns(scalars=values),
                )
        for event in sorted(events, key=lambda e: int(e["step"])):
            rec.set_time(STEP_TIMELINE, sequence=int(event["step"]))
            rec.set_time(TIME_TIMELINE, duration=int(event["step"]) * sample_period)
            if is_insertion(event):
                rec.log("learner/inserted", rr.TextLog(_event_text(event), level="INFO"))
            else:
                rec.log("learner/events", rr.TextLog(_event_text(event), level="DEBUG"))
        if evaluation is not None:
            rec.set_time(STEP_TIMELINE, sequence=T)
            rec.set_time(TIME_TIMELINE, duration=T * sample_period)
            rec.log("learner/evaluation", rr.Scalars(float(evaluation)))
    finally:
        rec.flush()
        rec.disconnect()
