"""The ROS side: the message types and topics we use, the library, and building messages."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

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
# The simulated sonar's beam: twice its half-angle (priamos.sim.sonar.SonarConfig, 12.5 degrees).
EXPORT_FIELD_OF_VIEW = math.radians(25.0)
NS = 10**9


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
