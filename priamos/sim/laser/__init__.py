"""The laser scanner beside the sonar (docs/design.md, "The laser scanner"): two SICK
LMS200-class scanners back to back, reduced to the sonar ring's 24 sectors."""

from priamos.sim.laser.model import (
    DEFAULT_CONFIG,
    SCANNER_SITES,
    SENSOR_CONFIGS,
    LaserConfig,
    LaserScan,
    episode_noise,
    laser_sector_layout,
    read,
    scan,
)

__all__ = [
    "DEFAULT_CONFIG",
    "SCANNER_SITES",
    "SENSOR_CONFIGS",
    "LaserConfig",
    "LaserScan",
    "episode_noise",
    "laser_sector_layout",
    "read",
    "scan",
]
