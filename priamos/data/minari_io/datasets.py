"""Minari datasets: where local ones live, the errors, and what our observations hold
(`priamos.data.minari_io`: `exporting` writes them, `importing` reads them)."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from priamos.data.angles import wrap_angle
from priamos.data.readings import NUM_SENSORS
from priamos.data.rosbag.conversions import pose_offsets
from priamos.registration import IDS

DATASETS_PATH_VAR = "MINARI_DATASETS_PATH"
DATA_FOLDER = "data"  # a dataset's folder holds data/metadata.json and data/main_data.hdf5
METADATA_FILE = "metadata.json"
TASKS = {env_id: task for task, env_id in IDS.items()}
SEED_LIMIT = 2**32  # suite.load's random seeds (dm_control's RandomState)
LAYOUT = (NUM_SENSORS, 3)


class MinariError(ValueError):
    """A Minari dataset that cannot be read or written as demonstrations; one line."""


def require_minari() -> Any:
    """The `minari` module, or a RuntimeError saying how to install it."""
    try:
        import minari
    except ImportError:
        raise RuntimeError(
            "Minari datasets need the minari library: pip install 'priamos[minari]' "
            "(or make install-extras)"
        ) from None
    return minari


def datasets_root(root: str | os.PathLike[str] | None = None) -> Path:
    """Where local datasets live: `root`, else MINARI_DATASETS_PATH, else ~/.minari/datasets
    (Minari's own rule)."""
    if root is not None:
        return Path(root)
    env = os.environ.get(DATASETS_PATH_VAR)
    return Path(env) if env else Path.home() / ".minari" / "datasets"


@contextlib.contextmanager
def root_for_minari(root: Path) -> Iterator[None]:
    """Minari's writers find the datasets' folder through MINARI_DATASETS_PATH: set it to
    `root` while they run."""
    old = os.environ.get(DATASETS_PATH_VAR)
    os.environ[DATASETS_PATH_VAR] = str(root)
    try:
        yield
    finally:
        if old is None:
            del os.environ[DATASETS_PATH_VAR]
        else:
            os.environ[DATASETS_PATH_VAR] = old


def one_line(exc: BaseException, limit: int = 240) -> str:
    text = f"{type(exc).__name__}: " + " ".join(str(exc).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- observations


def odometry(poses: np.ndarray) -> np.ndarray:
    """The environment's odometry at each sample: the body-frame offset from the pose before,
    zero at the first (as after a reset)."""
    offsets = pose_offsets(poses)
    return np.concatenate([np.zeros((1, 3)), offsets[:-1]])


def dead_reckoning(offsets: np.ndarray) -> np.ndarray:
    """Poses from the origin through body-frame offsets; offsets[k] leads to pose k (offsets[0]
    is ignored: the start)."""
    poses = np.zeros((len(offsets), 3))
    x = y = yaw = 0.0
    for k in range(1, len(offsets)):
        dx, dy, da = (float(v) for v in offsets[k])
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = x + c * dx - s * dy, y + s * dx + c * dy
        yaw = float(wrap_angle(yaw + da))
        poses[k] = (x, y, yaw)
    return poses
