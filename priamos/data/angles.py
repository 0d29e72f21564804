"""Angles in radians, without MuJoCo: one wrapping rule for the suite, the teacher and the bags."""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (radians) into [-pi, pi).

    A Python float is wrapped on floats (the per-step arithmetic of the suite, a fifth of
    numpy's cost per call), anything else by numpy; both give the same bits
    (tests/sim/test_suite.py)."""
    if type(angle) is float:
        return (angle + math.pi) % (2 * math.pi) - math.pi
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi
