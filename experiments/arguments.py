"""Argument types the `priamos` subcommands share, with one wording for every option's error."""

from __future__ import annotations

import argparse

from priamos_mj.sensors import DEFAULT_SENSOR, SENSORS

SEED_MAX = 2**32 - 1  # an environment's random state takes seeds 0..2**32 - 1
TASK_HELP = "suite task: corner_t (T-junction), corner_l (L-bend) or docking"


def at_least(minimum: int):
    """An argparse type: an integer >= `minimum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    return parse


def seed_type(maximum: int = SEED_MAX):
    """An argparse type: a seed, an integer 0..`maximum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not 0 <= value <= maximum:
            raise argparse.ArgumentTypeError(f"expected an integer 0..{maximum}, got {text!r}")
        return value

    return parse


def non_negative(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def add_sensor_argument(parser: argparse.ArgumentParser, *, of_skill: bool = False) -> None:
    """`--sensor sonar|laser` (`priamos_mj.sensors`). `of_skill`: the command runs a skill, whose
    file names its sensor, so the default is the skill's own and a different one is refused."""
    kinds = ", ".join(f"'{name}': {spec.description}" for name, spec in SENSORS.items())
    default = "the skill's own (its file names it)" if of_skill else DEFAULT_SENSOR
    parser.add_argument(
        "--sensor",
        choices=sorted(SENSORS),
        default=None if of_skill else DEFAULT_SENSOR,
        help=f"the range sensor the skill reads; {kinds} (default: {default})",
    )
