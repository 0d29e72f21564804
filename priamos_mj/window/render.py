"""Offscreen pictures of the scenes, with the sonar's beams and echoes drawn in."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from dm_control.mujoco import wrapper as dm_wrapper
from PIL import Image

from priamos_mj.lookup import name_id, raw
from priamos_mj.sonar import MAX_RANGE, SENSOR_SITES, valid

_ECHO_RGBA = np.array([0.1, 0.8, 0.2, 0.9], dtype=np.float32)
_INVALID_RGBA = np.array([0.9, 0.2, 0.1, 0.5], dtype=np.float32)
_MISS_RGBA = np.array([0.5, 0.5, 0.5, 0.25], dtype=np.float32)


def beam_drawer(readings: np.ndarray):
    """A dm_control `scene_callback` that draws each sensor's reading as a line along its axis:
    green for a valid echo, red for an invalid one (blind zone), faint grey for no echo."""

    def draw(physics: Any, scene: Any) -> None:
        scene = getattr(scene, "ptr", scene)  # dm_control wraps the MjvScene
        model, data = raw(physics)
        for k, site in enumerate(SENSOR_SITES):
            if scene.ngeom >= scene.maxgeom:
                return
            sid = name_id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            start = data.site_xpos[sid]
            axis = data.site_xmat[sid].reshape(3, 3)[:, 2]
            reading = float(readings[k])
            if reading >= MAX_RANGE:
                rgba, length = _MISS_RGBA, 0.6
            else:
                rgba, length = (_ECHO_RGBA if valid(reading) else _INVALID_RGBA), reading
            scene.ngeom += 1  # the geoms view only reaches ngeom, so grow it first
            geom = scene.geoms[scene.ngeom - 1]
            mujoco.mjv_initGeom(
                geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9), rgba
            )
            mujoco.mjv_connector(
                geom, mujoco.mjtGeom.mjGEOM_LINE, 3.0, start, start + length * axis
            )

    return draw


def render(
    physics: Any,
    camera: str,
    readings: np.ndarray | None = None,
    width: int = 640,
    height: int = 480,
) -> np.ndarray:
    """An RGB image (height, width, 3) from a named camera, with sonar beams if given."""
    callback = beam_drawer(readings) if readings is not None else None
    option = dm_wrapper.MjvOption()
    option.sitegroup[5] = 1  # start, goal and waypoint regions
    return physics.render(
        height=height, width=width, camera_id=camera, scene_option=option, scene_callback=callback
    )


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an RGB array as a PNG file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(path)
    return path
