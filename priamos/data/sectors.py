"""A scan as 24 readings, the sonar ring's axes: the one reduction the simulated laser scanner
and the ROS bag import's LaserScan both use (docs/design.md, "The laser scanner").

numpy only. Sector j spans 15 j +- 7.5 degrees counter-clockwise from the robot's forward axis
and reads the nearest return in it, so that the learner sees a scanner through the same 24
directions as the sonar and only the sensing physics differs.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from priamos.data.readings import MAX_RANGE, NUM_SENSORS

SECTOR = 2 * math.pi / NUM_SENSORS  # [rad] one sector's width: 15 degrees


def beam_sectors(angles: np.ndarray) -> np.ndarray:
    """The sector (0..23) of each beam angle (rad, counter-clockwise from forward); a beam on a
    boundary belongs to the sector counter-clockwise of it."""
    wrapped = np.mod(np.asarray(angles, dtype=np.float64) + SECTOR / 2, 2 * np.pi)
    return np.floor(wrapped / SECTOR).astype(int) % NUM_SENSORS


@functools.lru_cache(maxsize=64)
def _sector_index(n: int, angle_min: float, angle_increment: float, mount_yaw: float):
    """The sector of each of a scan's `n` beams, computed once per scan layout (a scanner
    sends the same angles every scan)."""
    angles = mount_yaw + angle_min + angle_increment * np.arange(n)
    index = beam_sectors(angles)
    index.flags.writeable = False
    return index


def scan_sectors(
    ranges: Sequence[float] | np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    lost: float = MAX_RANGE,
    mount_yaw: float = 0.0,
) -> np.ndarray:
    """A scan (ROS LaserScan's fields) as 24 readings: each sector reads its nearest return in
    [range_min, range_max] and below `lost`; a sector with none reads `lost` (a lost return,
    as a sonar's lost echo reads MAX_RANGE). `mount_yaw` (rad): the scanner's heading on the
    robot, added to every beam angle (pi for a scanner facing backwards)."""
    r = np.asarray(ranges, dtype=np.float64)
    layout = (r.size, float(angle_min), float(angle_increment), float(mount_yaw))
    sector = _sector_index(*layout)
    ok = np.isfinite(r) & (r >= range_min) & (r <= range_max) & (r < lost)
    out = np.full(NUM_SENSORS, float(lost))
    np.minimum.at(out, sector[ok], r[ok])
    return out
