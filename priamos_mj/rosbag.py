"""A real robot's logs as demonstrations: ROS 1 and ROS 2 bags in, and our files back out.

A bag is one demonstration. Its readings are `sensor_msgs/msg/Range` messages on 24 topics, one
per sensor in this project's order (sensor 0 faces forward, the others follow counter-clockwise
every 15 degrees), or one `sensor_msgs/msg/LaserScan` reduced to 24 sectors of 15 degrees, each
the nearest of its rays. A range beyond the message's `max_range` (or the project's MAX_RANGE),
or not finite, is a lost echo and reads MAX_RANGE, as the simulated sonar does.

Times are the header stamps, not when the bag received a message: a robot's driver stamps a
reading when it was measured, and the bag may lag behind. Sample k lies at t0 + k * period,
t0 being the first stamp at which every topic has a message; each sample takes, per topic, the
last message stamped at or before it, and the demonstration ends at the last sample that every
topic still covers. A gap of more than two periods in a topic is refused rather than bridged,
since a sample would then repeat a stale reading.

The action after sample k is the body-frame offset (Dx, Dy, Dalpha) to sample k + 1, as the
simulator executes it (`priamos_mj.base`): from the velocity commands when a command topic is
given (each twist holds until the next one, integrated exactly over the period), else from the
odometry poses at the two samples. The last sample gets the null action, as a recording's does.

The file is the one `priamos_mj.demos` reads: the odometry poses stand where a recording keeps
its true poses (the attributes say they are odometry), no operator ground truth is recorded, and
the sensor layout is the one given or, marked unknown, a nominal ring. `export` writes a file's
demonstrations back as bags with the same topics and the velocity commands that integrate to
each action, so that ROS tools can replay them and the round trip can be checked.

Everything here runs on numpy and the pure-Python `rosbags` library (the `[ros]` extra); no ROS
installation and no MuJoCo are needed.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from priamos_mj import demos
from priamos_mj.sonar import MAX_RANGE, MIN_VALID, NUM_SENSORS

RANGE = "sensor_msgs/msg/Range"
SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
MARKERS = "visualization_msgs/msg/MarkerArray"

DEFAULT_RANGE_TOPICS = "/sonar/{i}"
DEFAULT_ODOM_TOPIC = "/odom"
EXPORT_CMD_TOPIC = "/cmd_vel"
EXPORT_WALLS_TOPIC = "/scene/walls"
FORMATS = ("rosbag2", "mcap", "rosbag1")
# Exported stamps start here (2020-09-13), a fixed instant so that an export is reproducible;
# zero would read as "never stamped".
EXPORT_EPOCH_NS = 1_600_000_000 * 10**9
# The simulated sonar's beam: twice its half-angle (priamos_mj.sonar.SonarConfig, 12.5 degrees).
EXPORT_FIELD_OF_VIEW = math.radians(25.0)
_NS = 10**9
_SECTOR = 2 * math.pi / NUM_SENSORS


def nominal_layout() -> tuple[np.ndarray, np.ndarray]:
    """The layout stored when none is known: sensor k at the centre, facing 15 k degrees
    counter-clockwise from forward. Marked as unknown in the file's attributes."""
    angles = np.arange(NUM_SENSORS) * _SECTOR
    directions = np.stack([np.cos(angles), np.sin(angles), np.zeros(NUM_SENSORS)], axis=1)
    return np.zeros((NUM_SENSORS, 3)), directions


class BagError(ValueError):
    """A bag that cannot become a demonstration: a missing topic, a wrong type, a gap..."""


def require_rosbags() -> Any:
    """The `rosbags` module, or a RuntimeError saying how to install it."""
    try:
        import rosbags  # noqa: F401
        from rosbags import highlevel
    except ImportError:
        raise RuntimeError(
            "reading and writing ROS bags needs the rosbags library: "
            "pip install 'priamos[ros]' (or make install-extras)"
        ) from None
    return highlevel


# --------------------------------------------------------------------------- settings


def range_topic_names(spec: str, sensors: Sequence[int]) -> list[str]:
    """The Range topics of `sensors`: a pattern with {i} (e.g. '/sonar/{i:02d}') or a
    comma-separated list of one topic per sensor, in sensor order."""
    if "{" in spec:
        try:
            names = [spec.format(i=i) for i in sensors]
        except (KeyError, IndexError, ValueError) as exc:
            raise ValueError(
                f"--range-topics: a pattern must use {{i}} for the sensor number, as in "
                f"'/sonar/{{i}}'; {spec!r} fails: {exc}"
            ) from None
        if len(set(names)) != len(names):
            raise ValueError(f"--range-topics: pattern {spec!r} gives one topic for every sensor")
        return names
    names = [t.strip() for t in spec.split(",") if t.strip()]
    if len(names) != len(sensors):
        raise ValueError(
            f"--range-topics: expected {len(sensors)} topics (one per sensor, in sensor order) "
            f"or a pattern with {{i}}, got {len(names)}: {spec!r}"
        )
    if len(set(names)) != len(names):
        raise ValueError(f"--range-topics: a topic is named twice in {spec!r}")
    return names


@dataclass(frozen=True)
class ImportConfig:
    """How to read a bag: which topics, and the sample period (the paper's is 1 s)."""

    period: float = 1.0
    range_topics: str = DEFAULT_RANGE_TOPICS
    scan_topic: str | None = None
    odom_topic: str = DEFAULT_ODOM_TOPIC
    cmd_topic: str | None = None
    # The sensors the robot has; the others read as lost echoes, which no skill ever selects.
    sensors: tuple[int, ...] = tuple(range(NUM_SENSORS))

    def __post_init__(self) -> None:
        if not (isinstance(self.period, int | float) and math.isfinite(self.period)):
            raise ValueError(f"--period: expected a positive number of seconds, got {self.period}")
        if self.period <= 0:
            raise ValueError(f"--period: expected a positive number of seconds, got {self.period}")
        sensors = tuple(sorted({int(i) for i in self.sensors}))
        if not sensors or any(not 0 <= i < NUM_SENSORS for i in sensors):
            raise ValueError(
                f"sensors: expected sensor numbers in 0..{NUM_SENSORS - 1}, got {self.sensors}"
            )
        object.__setattr__(self, "sensors", sensors)
        if not self.odom_topic:
            raise ValueError("--odom-topic: expected a topic name, got ''")
        if self.scan_topic is None:
            range_topic_names(self.range_topics, sensors)  # checked now, before any bag is read

    @property
    def period_ns(self) -> int:
        return round(self.period * _NS)

    def topics(self) -> dict[str, str]:
        """Topic -> expected role: 'range <i>', 'scan', 'odometry' or 'commands'."""
        roles: dict[str, str] = {}
        if self.scan_topic is not None:
            roles[self.scan_topic] = "scan"
        else:
            for i, name in zip(
                self.sensors, range_topic_names(self.range_topics, self.sensors), strict=True
            ):
                roles[name] = f"range {i}"
        for topic, role in ((self.odom_topic, "odometry"), (self.cmd_topic, "commands")):
            if topic is None:
                continue
            if topic in roles:
                raise ValueError(f"topic {topic} is given for both {roles[topic]} and {role}")
            roles[topic] = role
        return roles


def load_layout(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """A sensor layout from JSON: {"positions": 24 x [x, y, z], "directions": 24 x [x, y, z]},
    in the robot's frame (metres; unit vectors)."""
    p = Path(path)
    try:
        spec = json.loads(p.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"--layout: {p}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"--layout: {p}: expected a JSON file: {exc}") from None
    if not isinstance(spec, dict) or not {"positions", "directions"} <= set(spec):
        raise ValueError(
            f"--layout: {p}: expected an object with 'positions' and 'directions', "
            f"each {NUM_SENSORS} [x, y, z] triples in the robot's frame"
        )
    out = []
    for name in ("positions", "directions"):
        try:
            arr = np.array(spec[name], dtype=np.float64)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != (NUM_SENSORS, 3) or not np.all(np.isfinite(arr)):
            raise ValueError(
                f"--layout: {p}: '{name}' should be {NUM_SENSORS} finite [x, y, z] triples, "
                f"got shape {arr.shape}"
            )
        out.append(arr)
    norms = np.linalg.norm(out[1], axis=1)
    if not np.allclose(norms, 1.0, atol=1e-3):
        raise ValueError(
            f"--layout: {p}: 'directions' should be unit vectors; norms range "
            f"{norms.min():.4g}..{norms.max():.4g}"
        )
    return out[0], out[1]


# --------------------------------------------------------------------------- conversions


def sonar_value(reading: float, max_range: float) -> float:
    """One Range reading as the project stores it: MAX_RANGE for a lost echo."""
    if not math.isfinite(reading) or reading > max_range or reading >= MAX_RANGE:
        return MAX_RANGE
    return float(reading)


def scan_sectors(
    ranges: Sequence[float] | np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
) -> np.ndarray:
    """A LaserScan as 24 readings: sector j spans 15 j +- 7.5 degrees (counter-clockwise from
    forward) and reads its nearest ray; a sector with no ray in [range_min, range_max] reads
    MAX_RANGE, as a sonar whose echo was lost."""
    r = np.asarray(ranges, dtype=np.float64)
    angles = angle_min + angle_increment * np.arange(r.size)
    sector = np.floor(np.mod(angles + _SECTOR / 2, 2 * np.pi) / _SECTOR).astype(int) % NUM_SENSORS
    ok = np.isfinite(r) & (r >= range_min) & (r <= range_max) & (r < MAX_RANGE)
    out = np.full(NUM_SENSORS, MAX_RANGE)
    np.minimum.at(out, sector[ok], r[ok])
    return out


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """The heading (rotation about z) of a quaternion."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles into [-pi, pi)."""
    return np.mod(np.asarray(angle) + np.pi, 2 * np.pi) - np.pi


def pose_offsets(poses: np.ndarray) -> np.ndarray:
    """The body-frame offsets from each pose to the next (the last: the null action)."""
    poses = np.asarray(poses, dtype=np.float64)
    out = np.zeros_like(poses)
    d = poses[1:, :2] - poses[:-1, :2]
    c, s = np.cos(poses[:-1, 2]), np.sin(poses[:-1, 2])
    out[:-1, 0] = c * d[:, 0] + s * d[:, 1]
    out[:-1, 1] = -s * d[:, 0] + c * d[:, 1]
    out[:-1, 2] = wrap(poses[1:, 2] - poses[:-1, 2])
    return out


def integrate_twist(vx: float, vy: float, w: float, duration: float) -> np.ndarray:
    """The offset (Dx, Dy, Dalpha) in the start frame that a constant body-frame twist
    reaches after `duration` seconds (an arc when it turns)."""
    a = w * duration
    if abs(a) < 1e-12:
        return np.array([vx * duration, vy * duration, a])
    s, c = math.sin(a), 1.0 - math.cos(a)
    return np.array([(vx * s - vy * c) / w, (vx * c + vy * s) / w, a])


def twist_for_offset(offset: Sequence[float], duration: float) -> np.ndarray:
    """The constant twist (vx, vy, w) that `integrate_twist` takes to `offset` in `duration`."""
    dx, dy, da = (float(v) for v in offset)
    w = da / duration
    if abs(da) < 1e-12:
        return np.array([dx / duration, dy / duration, w])
    s, c = math.sin(da), 1.0 - math.cos(da)
    # integrate_twist is (1/w) [[s, -c], [c, s]] v; its determinant s^2 + c^2 > 0 for |da| < 2 pi.
    det = s * s + c * c
    return np.array([w * (s * dx + c * dy) / det, w * (-c * dx + s * dy) / det, w])


def command_offsets(stamps: np.ndarray, twists: np.ndarray, sample_times: np.ndarray) -> np.ndarray:
    """Per sample, the offset that the commands integrate to until the next sample.

    Each command holds from its stamp until the next command's; `stamps` are sorted ns, the
    first at or before `sample_times[0]`. The last sample gets the null action.
    """
    out = np.zeros((sample_times.size, 3))
    for k in range(sample_times.size - 1):
        t, end = int(sample_times[k]), int(sample_times[k + 1])
        j = int(np.searchsorted(stamps, t, side="right")) - 1
        x = y = th = 0.0
        while t < end:
            nxt = int(stamps[j + 1]) if j + 1 < stamps.size else end
            stop = min(max(nxt, t), end)
            if stop > t:
                step = integrate_twist(*twists[j], (stop - t) / _NS)
                c, s = math.cos(th), math.sin(th)
                x += c * step[0] - s * step[1]
                y += s * step[0] + c * step[1]
                th += step[2]
            t = stop
            j += 1
            if j >= stamps.size:
                j = stamps.size - 1
        out[k] = (x, y, th)
    return out


# --------------------------------------------------------------------------- reading


@dataclass
class _Series:
    """One topic's messages by header stamp: sorted ns stamps and one value row each."""

    stamps: np.ndarray
    values: np.ndarray


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def _value(role: str, msg: Any) -> np.ndarray:
    if role.startswith("range"):
        return np.array([float(msg.range), float(msg.max_range)])
    if role == "scan":
        return scan_sectors(
            msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max
        )
    if role == "odometry":
        p = msg.pose.pose
        q = p.orientation
        return np.array([p.position.x, p.position.y, yaw_of(q.x, q.y, q.z, q.w)])
    twist = msg.twist if hasattr(msg, "header") else msg
    return np.array([twist.linear.x, twist.linear.y, twist.angular.z])


_EXPECTED = {"scan": (SCAN,), "odometry": (ODOMETRY,), "commands": (TWIST, TWIST_STAMPED)}


def _expected_types(role: str) -> tuple[str, ...]:
    return (RANGE,) if role.startswith("range") else _EXPECTED[role]


def _check_bag_kind(path: Path) -> None:
    if path.is_dir() or path.suffix in (".bag", ".mcap", ".db3"):
        return
    raise BagError(
        f"{path}: expected a ROS 1 bag (.bag), a ROS 2 bag folder, or a .mcap or .db3 file"
    )


def read_series(path: str | os.PathLike[str], config: ImportConfig) -> dict[str, _Series]:
    """Every topic the config names, read from the bag at `path`, by header stamp."""
    highlevel = require_rosbags()
    from rosbags.typesys import Stores, get_typestore

    bag = Path(path)
    if not bag.exists():
        raise FileNotFoundError(f"{bag}: no such bag")
    _check_bag_kind(bag)
    roles = config.topics()
    try:
        reader = highlevel.AnyReader([bag], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as exc:  # rosbags raises its own errors, and OSError, on damaged bags
        raise BagError(f"{bag}: cannot read it as a bag ({type(exc).__name__}: {exc})") from None
    try:
        topics = reader.topics
        missing = [t for t in roles if t not in topics]
        if missing:
            raise BagError(_missing_message(bag, missing, roles, sorted(topics)))
        for topic, role in roles.items():
            kind = topics[topic].msgtype or "messages of several types"
            if kind not in _expected_types(role):
                raise BagError(
                    f"{bag}, topic {topic}: expected {' or '.join(_expected_types(role))} "
                    f"({role}), got {kind}"
                )
        rows: dict[str, list[tuple[int, np.ndarray]]] = {t: [] for t in roles}
        connections = [c for c in reader.connections if c.topic in roles]
        for connection, received, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            role = roles[connection.topic]
            if hasattr(msg, "header"):
                stamp = _stamp_ns(msg.header.stamp)
                if stamp <= 0:
                    raise BagError(
                        f"{bag}, topic {connection.topic}: message {len(rows[connection.topic])}"
                        " has no header stamp (0); the readings' times come from the stamps"
                    )
            else:  # a plain Twist carries no stamp: when the bag received it is all there is
                stamp = int(received)
            rows[connection.topic].append((stamp, _value(role, msg)))
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"{bag}: cannot read its messages ({type(exc).__name__}: {exc})") from None
    finally:
        reader.close()
    series = {}
    for topic, items in rows.items():
        if not items:
            raise BagError(f"{bag}, topic {topic}: no messages")
        order = sorted(range(len(items)), key=lambda i: items[i][0])  # stable: later wins a tie
        series[topic] = _Series(
            np.array([items[i][0] for i in order], dtype=np.int64),
            np.array([items[i][1] for i in order], dtype=np.float64),
        )
    return series


def _missing_message(bag: Path, missing: list[str], roles: dict[str, str], have: list[str]) -> str:
    shown = ", ".join(have[:12]) + (f" and {len(have) - 12} more" if len(have) > 12 else "")
    text = f"{bag}: no topic {missing[0]} ({roles[missing[0]]})"
    if len(missing) > 1:
        text += f", nor {len(missing) - 1} more of the {len(roles)} expected"
    text += f"; the bag has {shown or 'no topics'}"
    ranges = [t for t in missing if roles[t].startswith("range")]
    if ranges:
        present = sum(1 for t, r in roles.items() if r.startswith("range") and t in have)
        text += (
            f". It has {present} of the {present + len(ranges)} range topics: give their names "
            "with --range-topics, or name the sensors the robot has with --allowed"
        )
    return text


@dataclass
class Imported:
    """One bag as a demonstration, and where it came from."""

    episode: demos.Episode
    source: dict[str, Any] = field(default_factory=dict)


def to_episode(
    bag: str | os.PathLike[str], series: dict[str, _Series], config: ImportConfig
) -> Imported:
    """Sample the topics at t0 + k * period and build the demonstration (see the docstring)."""
    roles = config.topics()
    period = config.period_ns
    first = min(int(s.stamps[0]) for s in series.values())
    t0 = max(int(s.stamps[0]) for s in series.values())
    end = min(int(s.stamps[-1]) for s in series.values())
    for topic, s in series.items():
        steps = np.diff(s.stamps)
        # Only gaps that the samples would see: those overlapping [t0, end].
        seen = (s.stamps[1:] > t0) & (s.stamps[:-1] < end)
        bad = np.flatnonzero(seen & (steps > 2 * period))
        if bad.size:
            i = int(bad[0])
            a, b = (int(s.stamps[i]) - first) / _NS, (int(s.stamps[i + 1]) - first) / _NS
            raise BagError(
                f"{bag}, topic {topic}: a gap of {b - a:.3g} s between {a:.3f} s and {b:.3f} s "
                f"after the bag's first stamp; expected a message at least every two periods "
                f"({2 * config.period:g} s)"
            )
    n = (end - t0) // period + 1 if end >= t0 else 0
    if n < 2:
        short = min(series, key=lambda t: int(series[t].stamps[-1]))
        raise BagError(
            f"{bag}: ends before two samples exist: every topic has a message from "
            f"{(t0 - first) / _NS:.3f} s, but {short} ends at "
            f"{(int(series[short].stamps[-1]) - first) / _NS:.3f} s, less than one period "
            f"({config.period:g} s) later"
        )
    times = t0 + period * np.arange(n, dtype=np.int64)

    def at_samples(topic: str) -> np.ndarray:
        s = series[topic]
        return s.values[np.searchsorted(s.stamps, times, side="right") - 1]

    sonar = np.full((n, NUM_SENSORS), MAX_RANGE)
    for topic, role in roles.items():
        if role == "scan":
            sonar = at_samples(topic)
            absent = [i for i in range(NUM_SENSORS) if i not in config.sensors]
            sonar[:, absent] = MAX_RANGE
        elif role.startswith("range"):
            values = at_samples(topic)
            if np.any(values[:, 0] < 0):
                k = int(np.flatnonzero(values[:, 0] < 0)[0])
                raise BagError(
                    f"{bag}, topic {topic}: a negative range ({values[k, 0]:g} m) at sample "
                    f"{k}; expected a distance in metres"
                )
            j = int(role.split()[1])
            sonar[:, j] = [sonar_value(r, m) for r, m in values]
    poses = at_samples(config.odom_topic)
    for topic, values in ((config.odom_topic, poses), (config.cmd_topic, None)):
        if topic is None:
            continue
        values = series[topic].values if values is None else values
        if not np.all(np.isfinite(values)):
            k = int(np.flatnonzero(~np.all(np.isfinite(values), axis=1))[0])
            what = f"the pose at sample {k}" if values is poses else f"message {k}"
            raise BagError(f"{bag}, topic {topic}: {what} is not finite ({values[k].tolist()})")
    if config.cmd_topic is not None:
        s = series[config.cmd_topic]
        actions = command_offsets(s.stamps, s.values, times)
    else:
        actions = pose_offsets(poses)
    try:
        episode = demos.Episode(
            sonar=sonar,
            actions=actions,
            rewards=np.zeros(n),
            dones=np.arange(n) == n - 1,
            poses=poses,
            timestamps=config.period * np.arange(n),
            operator_sensors=[],
            success=False,
        )
    except ValueError as exc:  # checked above; this names the bag should anything slip through
        raise BagError(f"{bag}: not a demonstration: {exc}") from None
    source = {"bag": str(bag), "start_stamp_ns": t0, "samples": int(n)}
    return Imported(episode, source)


def read_bag(path: str | os.PathLike[str], config: ImportConfig | None = None) -> Imported:
    """One bag as a demonstration, or BagError naming the bag and topic."""
    config = config or ImportConfig()
    return to_episode(path, read_series(path, config), config)


def import_bags(
    bags: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    config: ImportConfig | None = None,
    *,
    task: str = "imported",
    layout: str | os.PathLike[str] | None = None,
    overwrite: bool = False,
) -> list[Imported]:
    """Read every bag (one demonstration each), then write them to the demonstration file `out`.

    Every bag is read and checked before anything is written, so a bad bag leaves `out` as it
    was.
    """
    config = config or ImportConfig()
    if not bags:
        raise ValueError("expected at least one bag")
    if layout is not None:
        positions, directions = load_layout(layout)
    else:
        positions, directions = nominal_layout()
    out = Path(out)
    if out.exists() and not overwrite:
        raise FileExistsError(f"{out} exists; pass --overwrite to replace it")
    imported = [read_bag(b, config) for b in bags]
    roles = config.topics()
    extra = {
        "source": "rosbag",
        "bags": [i.source for i in imported],
        "topics": {t: r for t, r in roles.items()},
        "import_period": config.period,
        "poses": "odometry (not ground truth)",
        "actions": "velocity commands" if config.cmd_topic else "odometry offsets",
        "operator_ground_truth": "none",
        "sensor_layout": str(layout) if layout is not None else "unknown (nominal ring)",
        "absent_sensors": [i for i in range(NUM_SENSORS) if i not in config.sensors],
        "num_sensors": NUM_SENSORS,
    }
    with demos.DemoWriter(
        out,
        task=task,
        seed=0,
        sample_period=config.period,
        sensor_positions=positions,
        sensor_directions=directions,
        overwrite=overwrite,
        extra_attrs=extra,
    ) as writer:
        for item in imported:
            writer.add(item.episode)
    return imported


# --------------------------------------------------------------------------- writing


def build_message(typestore: Any, msgtype: str, **values: Any) -> Any:
    """A message of `msgtype` with the given fields and zero, empty defaults for the rest.

    Message definitions differ between distributions (a Range gained `variance`); filling
    the rest from the typestore's own definition serves them all.
    """
    from rosbags.interfaces import Nodetype

    def default(desc: Any) -> Any:
        kind, detail = desc
        if kind == Nodetype.BASE:
            name = detail[0]
            if name == "string":
                return ""
            if name == "bool":
                return False
            return 0.0 if name.startswith("float") else 0
        if kind == Nodetype.NAME:
            return build_message(typestore, detail)
        sub, length = detail
        numeric = sub[0] == Nodetype.BASE and sub[1][0] not in ("string", "bool")
        count = length if kind == Nodetype.ARRAY else 0
        if numeric:
            dtype = {"byte": "uint8", "char": "uint8", "octet": "uint8"}.get(sub[1][0], sub[1][0])
            return np.zeros(count, dtype=dtype)
        return [default(sub) for _ in range(count)]

    _, fields = typestore.fielddefs[msgtype]
    kwargs = {}
    for name, desc in fields:
        kwargs[name] = values.pop(name) if name in values else default(desc)
    if values:
        raise TypeError(f"{msgtype} has no fields {sorted(values)}")
    return typestore.types[msgtype](**kwargs)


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
            "builtin_interfaces/msg/Time", sec=stamp_ns // _NS, nanosec=stamp_ns % _NS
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
    stamps = [epoch_ns + round(float(t) * _NS) for t in episode.timestamps]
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
