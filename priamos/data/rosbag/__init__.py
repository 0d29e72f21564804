"""A real robot's logs as demonstrations: ROS 1 and ROS 2 bags in, and our files back out.

A bag is one demonstration. Its readings are `sensor_msgs/msg/Range` messages on 24 topics, one
per sensor in this project's order (sensor 0 faces forward, the others follow counter-clockwise
every 15 degrees), or one `sensor_msgs/msg/LaserScan` reduced to 24 sectors of 15 degrees, each
the nearest of its rays. A range beyond the message's `max_range` (or the project's MAX_RANGE),
or not finite, is a lost echo and reads MAX_RANGE, as the simulated sonar does.

Times are the header stamps, not when the bag received a message: a robot's driver stamps a
reading when it was measured, and the bag may lag behind. Sample k lies at t0 + k * period,
t0 being the first stamp at which every topic has a message. Each sample takes, per reading topic
(Range, LaserScan), the message stamped nearest to it (the earlier of two as near): a ring of
sensors stamps one scan's readings tens of milliseconds apart, on both sides of the sample, and
"the last at or before it" would mix two scans in one sample. Per odometry topic it takes the
last message stamped at or before it. The demonstration ends at the last sample that every
topic still covers. A gap of more than two periods in a topic is refused rather than bridged,
since a sample would then repeat a stale reading.

The action after sample k is the body-frame offset (Dx, Dy, Dalpha) to sample k + 1, as the
simulator executes it (`priamos.sim.base`): from the velocity commands when a command topic is
given (each twist holds until the next one, integrated exactly over the period), else from the
odometry poses at the two samples. The last sample gets the null action, as a recording's does.

The file is the one `priamos.data.demos` reads: the odometry poses stand where a recording keeps
its true poses (the attributes say they are odometry), no operator ground truth is recorded, and
the sensor layout is the one given or, marked unknown, a nominal ring. `export_bags` writes a
file's demonstrations back as bags with the same topics and the velocity commands that integrate
to each action, so that ROS tools can replay them and the round trip can be checked.

Modules: `messages` (the types and topics, building a message), `conversions` (numpy only:
lost echoes, offsets and twists; a scan's sectors come from `priamos.data.sectors`, which the
simulated laser scanner uses too), `importing` and `exporting`. Everything runs on numpy
and the pure-Python `rosbags` library (the `[ros]` extra), with no ROS installation; nothing here
calls MuJoCo (importing `priamos` still loads it, through the package's `__init__`).
"""

from priamos.data.rosbag.conversions import (
    command_offsets,
    integrate_twist,
    nominal_layout,
    pose_offsets,
    sonar_value,
    twist_for_offset,
    yaw_of,
)
from priamos.data.rosbag.exporting import export_bags, write_episode_bag
from priamos.data.rosbag.importing import (
    ImportConfig,
    Imported,
    import_bags,
    load_layout,
    range_topic_names,
    read_bag,
    read_series,
    to_episode,
)
from priamos.data.rosbag.messages import (
    DEFAULT_ODOM_TOPIC,
    DEFAULT_RANGE_TOPICS,
    EXPORT_CMD_TOPIC,
    EXPORT_EPOCH_NS,
    EXPORT_FIELD_OF_VIEW,
    EXPORT_WALLS_TOPIC,
    FORMATS,
    MARKERS,
    ODOMETRY,
    RANGE,
    SCAN,
    TWIST,
    TWIST_STAMPED,
    BagError,
    build_message,
    require_rosbags,
)
from priamos.data.sectors import scan_sectors

__all__ = [
    "DEFAULT_ODOM_TOPIC",
    "DEFAULT_RANGE_TOPICS",
    "EXPORT_CMD_TOPIC",
    "EXPORT_EPOCH_NS",
    "EXPORT_FIELD_OF_VIEW",
    "EXPORT_WALLS_TOPIC",
    "FORMATS",
    "MARKERS",
    "ODOMETRY",
    "RANGE",
    "SCAN",
    "TWIST",
    "TWIST_STAMPED",
    "BagError",
    "ImportConfig",
    "Imported",
    "build_message",
    "command_offsets",
    "export_bags",
    "import_bags",
    "integrate_twist",
    "load_layout",
    "nominal_layout",
    "pose_offsets",
    "range_topic_names",
    "read_bag",
    "read_series",
    "require_rosbags",
    "scan_sectors",
    "sonar_value",
    "to_episode",
    "twist_for_offset",
    "write_episode_bag",
    "yaw_of",
]
