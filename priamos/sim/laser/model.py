"""A 2D laser scanner of the SICK LMS200 class on MuJoCo ray casts (priamos/models/README.md).

Each scanner (a site of `priamos/models/priamos.xml`, its +x axis the middle of the scan, its xy
plane
the scan plane) casts `beams` rays from `-fov/2` to `+fov/2` in one `mujoco.mj_multiRay` call,
once per control step, never in a physics sub-step. A ray is a laser's spot: no cone and no
specular loss (a diffuse return from any wall the beam reaches). A return beyond `max_range`,
or none, is lost and reads `max_range`. Gaussian noise of `noise_std` is added to every return.
The robot's own body is excluded, as for the sonar.

The scans of all scanners are reduced to the sonar ring's 24 sectors by
`priamos.data.sectors.scan_sectors` (each sector's nearest return), the reduction the ROS bag
import applies to a LaserScan, so that the learner reads 24 values either way.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np

from priamos.data.readings import NUM_SENSORS
from priamos.data.sectors import scan_sectors
from priamos.data.sensors import SENSORS
from priamos.sim.lookup import ROBOT_BODY, PerModel, name_id, raw

SCANNER_SITES = ("laser_front", "laser_rear")
_LOST = SENSORS["laser"].lost


@dataclasses.dataclass(frozen=True)
class LaserConfig:
    """The scanners' settings; the defaults are an LMS200's (priamos/models/README.md)."""

    scanners: tuple[str, ...] = SCANNER_SITES
    fov_deg: float = 180.0
    step_deg: float = 1.0
    max_range: float = _LOST
    noise_std: float = 0.005

    def __post_init__(self) -> None:
        object.__setattr__(self, "scanners", tuple(self.scanners))
        unknown = [s for s in self.scanners if s not in SCANNER_SITES]
        checks = {
            "scanners": bool(self.scanners) and not unknown,
            "fov_deg": 0.0 < self.fov_deg <= 360.0,
            "step_deg": 0.0 < self.step_deg <= self.fov_deg,
            "max_range": 0.0 < self.max_range <= _LOST,
            "noise_std": 0.0 <= self.noise_std < math.inf,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(
                    f"LaserConfig.{name} is out of range: {getattr(self, name)!r} "
                    f"(scanners: some of {list(SCANNER_SITES)}; 0 < max_range <= {_LOST} m)"
                )

    @property
    def beams(self) -> int:
        """Beams per scanner: both ends of the field of view included (181 at 1 degree)."""
        return round(self.fov_deg / self.step_deg) + 1

    @property
    def angle_min(self) -> float:
        """The first beam's angle (rad) in the scanner's frame."""
        return -math.radians(self.fov_deg) / 2


DEFAULT_CONFIG = LaserConfig()
# The scanners of each laser sensor of `priamos.data.sensors`.
SENSOR_CONFIGS = {"laser": DEFAULT_CONFIG, "laser_front": LaserConfig(scanners=("laser_front",))}


@dataclasses.dataclass(frozen=True)
class LaserScan:
    """One scan: per scanner the raw ranges (m, `max_range` where lost), and the 24 sectors."""

    ranges: dict[str, np.ndarray]
    readings: np.ndarray


class _Layout:
    """Per model: the scanners' site ids, their headings on the robot and the beams' unit
    directions in a scanner's frame, and the ray buffers, so that a scan allocates nothing
    but its results."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.body = name_id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        self.sites = {s: name_id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in SCANNER_SITES}
        self.mount_yaw = {}
        for name, sid in self.sites.items():
            mat = np.empty(9)
            mujoco.mju_quat2Mat(mat, model.site_quat[sid])
            self.mount_yaw[name] = math.atan2(mat[3], mat[0])  # the site's x axis in the body
        self._beams: dict[tuple[int, float], np.ndarray] = {}
        self.geoms = np.empty(0, dtype=np.int32)  # mj_multiRay's output, reused

    def beams(self, config: LaserConfig) -> np.ndarray:
        """(beams, 3) unit directions in the scanner's frame, counter-clockwise."""
        key = (config.beams, config.angle_min)
        if key not in self._beams:
            angles = config.angle_min + math.radians(config.step_deg) * np.arange(config.beams)
            self._beams[key] = np.stack(
                [np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1
            )
        return self._beams[key]


_layout = PerModel(_Layout)


def episode_noise(random: Any) -> np.random.Generator | None:
    """The scanner's own noise stream for an episode, seeded by the episode's random state
    without drawing from it: the start pose and the sonar's noise stay those of a sonar run."""
    if random is None:
        return None
    if hasattr(random, "get_state"):  # a RandomState: its Mersenne Twister key
        state = random.get_state()[1]
    else:  # a Generator has no state to read without drawing: a draw from it, then
        state = random.integers(2**32, size=4)
    return np.random.default_rng(np.asarray(state, dtype=np.uint32))


def scan(
    physics: Any, noise: np.random.Generator | None = None, config: LaserConfig = DEFAULT_CONFIG
) -> LaserScan:
    """Every scanner's ranges for the current state and their 24 sectors (`scan_sectors`).

    `noise`: the scanner's noise stream (`episode_noise`); None gives noiseless ranges. Works
    for any model that includes priamos/models/priamos.xml.
    """
    model, data = raw(physics)
    layout = _layout(model)
    local = layout.beams(config)
    n = config.beams
    readings = np.full(NUM_SENSORS, float(config.max_range))
    ranges: dict[str, np.ndarray] = {}
    if layout.geoms.size != n:
        layout.geoms = np.empty(n, dtype=np.int32)
    geoms = layout.geoms
    step = math.radians(config.step_deg)
    for name in config.scanners:
        sid = layout.sites[name]
        directions = local @ data.site_xmat[sid].reshape(3, 3).T  # scanner frame -> world
        dist = np.empty(n)
        mujoco.mj_multiRay(
            model,
            data,
            data.site_xpos[sid],
            directions.reshape(-1),
            None,
            1,
            layout.body,
            geoms,
            dist,
            None,
            n,
            config.max_range,
        )
        hit = (dist >= 0) & (dist < config.max_range)
        if noise is not None and config.noise_std > 0:
            # Drawn for every beam, return or not, so the stream does not depend on the scene.
            dist = dist + noise.normal(0.0, config.noise_std, n)
        r = np.where(hit, np.maximum(dist, 0.0), config.max_range)
        ranges[name] = r
        sectors = scan_sectors(
            r,
            config.angle_min,
            step,
            0.0,
            config.max_range,
            lost=config.max_range,
            mount_yaw=layout.mount_yaw[name],
        )
        np.minimum(readings, sectors, out=readings)
    return LaserScan(ranges=ranges, readings=readings)


def laser_sector_layout(physics: Any) -> tuple[np.ndarray, np.ndarray]:
    """Where each of the 24 sectors is seen from, for pictures: positions (24, 3) in the robot's
    frame (the front scanner for the sectors ahead of the sides, else the rear one) and the
    sectors' middle directions (24, 3)."""
    model, _ = raw(physics)
    layout = _layout(model)
    angles = np.arange(NUM_SENSORS) * (2 * math.pi / NUM_SENSORS)
    directions = np.stack([np.cos(angles), np.sin(angles), np.zeros(NUM_SENSORS)], axis=1)
    front = model.site_pos[layout.sites["laser_front"]]
    rear = model.site_pos[layout.sites["laser_rear"]]
    positions = np.where((directions[:, 0] >= -1e-9)[:, None], front, rear)
    return positions, directions


def read(
    physics: Any, noise: np.random.Generator | None = None, config: LaserConfig = DEFAULT_CONFIG
) -> np.ndarray:
    """The 24 sector readings (m, float64, shape (24,)); `max_range` where every return is lost."""
    return scan(physics, noise, config).readings
