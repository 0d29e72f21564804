"""Bags out: each demonstration as a bag with the topics the import reads (see the package)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from priamos.data import demos
from priamos.data.readings import MAX_RANGE, MIN_VALID, NUM_SENSORS
from priamos.data.rosbag.conversions import twist_for_offset
from priamos.data.rosbag.messages import (
    DEFAULT_ODOM_TOPIC,
    DEFAULT_RANGE_TOPICS,
    EXPORT_CMD_TOPIC,
    EXPORT_EPOCH_NS,
    EXPORT_FIELD_OF_VIEW,
    EXPORT_WALLS_TOPIC,
    FORMATS,
    MARKERS,
    NS,
    ODOMETRY,
    RANGE,
    TWIST_STAMPED,
    build_message,
    require_rosbags,
)


class _BagSink:
    """One output bag of any of the three formats, with one serialiser."""

    def __init__(self, path: Path, fmt: str) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.ros1 = fmt == "rosbag1"
        if self.ros1:
            from rosbags.rosbag1 import Writer as Writer1

            self.typestore = get_typestore(Stores.ROS1_NOETIC)
            self.writer: Any = Writer1(path)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            self.typestore = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=plugin)
        self.connections: dict[str, Any] = {}

    def __enter__(self) -> _BagSink:
        self.writer.open()
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        self.writer.close()

    def message(self, msgtype: str, **values: Any) -> Any:
        return build_message(self.typestore, msgtype, **values)

    def header(self, stamp_ns: int, frame_id: str) -> Any:
        stamp = self.message(
            "builtin_interfaces/msg/Time", sec=stamp_ns // NS, nanosec=stamp_ns % NS
        )
        return self.message("std_msgs/msg/Header", stamp=stamp, frame_id=frame_id)

    def write(self, topic: str, msgtype: str, stamp_ns: int, msg: Any) -> None:
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=self.typestore
            )
        serialise = self.typestore.serialize_ros1 if self.ros1 else self.typestore.serialize_cdr
        self.writer.write(self.connections[topic], stamp_ns, serialise(msg, msgtype))


def _quaternion(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


def write_episode_bag(
    path: Path,
    episode: demos.Episode,
    period: float,
    fmt: str = "rosbag2",
    *,
    walls: np.ndarray | None = None,
    epoch_ns: int = EXPORT_EPOCH_NS,
) -> None:
    """One demonstration as a bag: /sonar/<i> (Range), /odom (Odometry from its poses) and
    /cmd_vel (TwistStamped that integrate to its actions); with `walls` ((N, 4, 2) outlines in
    the poses' frame) also /scene/walls, a MarkerArray, and both in the scene's frame `map`."""
    if fmt not in FORMATS:
        raise ValueError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    stamps = [epoch_ns + round(float(t) * NS) for t in episode.timestamps]
    with _BagSink(path, fmt) as bag:
        m = bag.message
        # The poses are the scene's world coordinates: with the walls, say so by the frame.
        frame = "odom" if walls is None else "map"
        if walls is not None:
            bag.write(EXPORT_WALLS_TOPIC, MARKERS, stamps[0], _wall_markers(bag, walls, stamps[0]))
        for k, stamp in enumerate(stamps):
            for i in range(NUM_SENSORS):
                reading = float(episode.sonar[k, i])
                msg = m(
                    RANGE,
                    header=bag.header(stamp, f"sonar_{i:02d}"),
                    radiation_type=0,  # ULTRASOUND
                    field_of_view=EXPORT_FIELD_OF_VIEW,
                    min_range=MIN_VALID,
                    max_range=MAX_RANGE,
                    # REP 117: +inf for "nothing detected", which is what MAX_RANGE means here.
                    range=math.inf if reading >= MAX_RANGE else reading,
                )
                bag.write(DEFAULT_RANGE_TOPICS.format(i=i), RANGE, stamp, msg)
            x, y, yaw = (float(v) for v in episode.poses[k])
            pose = m(
                "geometry_msgs/msg/Pose",
                position=m("geometry_msgs/msg/Point", x=x, y=y, z=0.0),
                orientation=m("geometry_msgs/msg/Quaternion", **_quaternion(yaw)),
            )
            odom = m(
                ODOMETRY,
                header=bag.header(stamp, frame),
                child_frame_id="base_link",
                pose=m("geometry_msgs/msg/PoseWithCovariance", pose=pose),
            )
            bag.write(DEFAULT_ODOM_TOPIC, ODOMETRY, stamp, odom)
            vx, vy, w = twist_for_offset(episode.actions[k], period)
            twist = m(
                "geometry_msgs/msg/Twist",
                linear=m("geometry_msgs/msg/Vector3", x=vx, y=vy, z=0.0),
                angular=m("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=w),
            )
            cmd = m(TWIST_STAMPED, header=bag.header(stamp, "base_link"), twist=twist)
            bag.write(EXPORT_CMD_TOPIC, TWIST_STAMPED, stamp, cmd)


def _wall_markers(bag: _BagSink, walls: np.ndarray, stamp: int) -> Any:
    m = bag.message
    points = []
    for outline in np.asarray(walls, dtype=np.float64):
        for a, b in zip(outline, np.roll(outline, -1, axis=0), strict=True):
            points += [
                m("geometry_msgs/msg/Point", x=float(a[0]), y=float(a[1]), z=0.0),
                m("geometry_msgs/msg/Point", x=float(b[0]), y=float(b[1]), z=0.0),
            ]
    marker = m(
        "visualization_msgs/msg/Marker",
        header=bag.header(stamp, "map"),
        ns="walls",
        type=5,  # LINE_LIST
        pose=m("geometry_msgs/msg/Pose", orientation=m("geometry_msgs/msg/Quaternion", w=1.0)),
        scale=m("geometry_msgs/msg/Vector3", x=0.02, y=0.0, z=0.0),
        color=m("std_msgs/msg/ColorRGBA", r=0.5, g=0.5, b=0.5, a=1.0),
        points=points,
    )
    return m(MARKERS, markers=[marker])


def export_bags(
    demo_set: demos.DemoSet,
    out_dir: str | os.PathLike[str],
    fmt: str = "rosbag2",
    *,
    walls: np.ndarray | None = None,
) -> list[Path]:
    """Every demonstration of `demo_set` as one bag in `out_dir`; returns their paths.

    rosbag2 and mcap bags are folders (`<file>_demo_<i>/`), rosbag1 bags files (`.bag`).
    Refuses to replace an existing bag.
    """
    require_rosbags()
    if fmt not in FORMATS:
        raise ValueError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    folder = Path(out_dir)
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(f"--out: {folder} exists and is not a folder")
    stem = Path(demo_set.path).stem
    suffix = ".bag" if fmt == "rosbag1" else ""
    paths = [folder / f"{stem}_demo_{i}{suffix}" for i in range(len(demo_set.episodes))]
    taken = [p for p in paths if p.exists()]
    if taken:
        raise FileExistsError(f"{taken[0]} exists; remove it or choose another --out")
    folder.mkdir(parents=True, exist_ok=True)
    for path, episode in zip(paths, demo_set.episodes, strict=True):
        write_episode_bag(path, episode, demo_set.sample_period, fmt, walls=walls)
    return paths
