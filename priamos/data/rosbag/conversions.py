"""Readings and motions between ROS messages and our arrays: lost echoes, offsets (a scan's
sectors: `priamos.data.sectors.scan_sectors`, shared with the simulated laser scanner).

numpy only. Offsets (Dx, Dy, Dalpha) are in the robot's frame at the start of a sample period,
as `priamos.sim.base` executes them; twists are body-frame velocities held constant between
commands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from priamos.data.angles import wrap_angle
from priamos.data.readings import MAX_RANGE, NUM_SENSORS
from priamos.data.rosbag.messages import NS
from priamos.data.sectors import SECTOR as _SECTOR


def nominal_layout() -> tuple[np.ndarray, np.ndarray]:
    """The layout stored when none is known: sensor k at the centre, facing 15 k degrees
    counter-clockwise from forward. Marked as unknown in the file's attributes."""
    angles = np.arange(NUM_SENSORS) * _SECTOR
    directions = np.stack([np.cos(angles), np.sin(angles), np.zeros(NUM_SENSORS)], axis=1)
    return np.zeros((NUM_SENSORS, 3)), directions


def sonar_value(reading: float, max_range: float) -> float:
    """One Range reading as the project stores it: MAX_RANGE for a lost echo."""
    if not math.isfinite(reading) or reading > max_range or reading >= MAX_RANGE:
        return MAX_RANGE
    return float(reading)


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """The heading (rotation about z) of a quaternion."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def pose_offsets(poses: np.ndarray) -> np.ndarray:
    """The body-frame offsets from each pose to the next (the last: the null action)."""
    poses = np.asarray(poses, dtype=np.float64)
    out = np.zeros_like(poses)
    d = poses[1:, :2] - poses[:-1, :2]
    c, s = np.cos(poses[:-1, 2]), np.sin(poses[:-1, 2])
    out[:-1, 0] = c * d[:, 0] + s * d[:, 1]
    out[:-1, 1] = -s * d[:, 0] + c * d[:, 1]
    out[:-1, 2] = wrap_angle(poses[1:, 2] - poses[:-1, 2])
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
                step = integrate_twist(*twists[j], (stop - t) / NS)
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
