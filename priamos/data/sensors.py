"""The range sensors a skill can be learned from, without MuJoCo: each one's name, the value a
lost return reads, the learner's validity bounds and its resolution (docs/design.md, "The laser
scanner").

`sonar` is the ring of 24 ultrasonic sensors (`priamos.sim.sonar`); `laser` two 2D laser
scanners back to back (`priamos.sim.laser`), reduced to the ring's 24 sectors; `laser_front`
the front one alone, 180 degrees ahead, its rear sectors lost. All reach the learner as 24
readings per sample; only these numbers differ.
"""

from __future__ import annotations

import dataclasses

from priamos.data.readings import MAX_RANGE, MIN_VALID

DEFAULT_SENSOR = "sonar"


@dataclasses.dataclass(frozen=True)
class SensorSpec:
    """What a sensor's readings mean to the learner."""

    name: str
    lost: float  # [m] what a lost return reads (nothing in range, or reflected away)
    valid_lo: float  # [m] the paper's valid(): valid_lo <= y < valid_hi
    valid_hi: float
    resolution: float  # [m] the smallest difference of readings that means something
    description: str


# SICK LMS200 (priamos/models/README.md): 8 m in its mm mode, 10 mm resolution; a return is valid
# from
# the scanner's front glass on (no blind zone is specified). One scanner or two, the same.
_LMS200 = {"lost": 8.0, "valid_lo": 0.0, "valid_hi": 8.0, "resolution": 0.01}

SENSORS: dict[str, SensorSpec] = {
    "sonar": SensorSpec(
        "sonar",
        lost=MAX_RANGE,
        valid_lo=MIN_VALID,
        valid_hi=MAX_RANGE,
        resolution=0.05,
        description="24 Polaroid-type ultrasonic sensors (the paper's)",
    ),
    "laser": SensorSpec(
        "laser",
        **_LMS200,
        description="two SICK LMS200-class laser scanners back to back, in 24 sectors",
    ),
    "laser_front": SensorSpec(
        "laser_front",
        **_LMS200,
        description="one such scanner, 180 degrees in front (the rear sectors read lost)",
    ),
}
# The sensors `priamos.sim.laser` simulates, each observed under its own name.
LASERS = ("laser", "laser_front")


def sensor_spec(name: str) -> SensorSpec:
    """The sensor called `name`; an unknown name is refused, naming the known ones."""
    if not isinstance(name, str) or name not in SENSORS:
        raise ValueError(f"sensor: expected one of {sorted(SENSORS)}, got {name!r}")
    return SENSORS[name]


def sensor_setting(sensor: str) -> dict[str, str]:
    """The task setting that makes a suite task observe `sensor`: none for the sonar, which
    every task carries (so that a sonar task's settings stay as they were)."""
    name = sensor_spec(sensor).name
    return {} if name == DEFAULT_SENSOR else {"sensor": name}
