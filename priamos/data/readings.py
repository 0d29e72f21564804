"""What a range reading means, without MuJoCo: the ring's size, the sonar's range and the paper's
valid() (docs/design.md, "The sonar model").

The sonar (`priamos.sim.sonar`) produces these readings; demonstration files, ROS bags and the
detection of impaired sensors only read them, so they need these constants and not the physics.
"""

from __future__ import annotations

from typing import Any

import numpy as np

NUM_SENSORS = 24
MAX_RANGE = 5.0  # [m] a lost echo reads exactly this
MIN_VALID = 0.15  # [m] nearer than this the transducer is still ringing: the blind zone


def valid(readings: Any, lo: float = MIN_VALID, hi: float = MAX_RANGE) -> np.ndarray:
    """The paper's valid(): `lo <= y < hi`, elementwise (NaN is never valid)."""
    y = np.asarray(readings, dtype=np.float64)
    return (y >= lo) & (y < hi)
