"""Where the MJCF files live and how to load them: `priamos/models/`, package data found
through `importlib.resources`, so that an installed wheel finds them as a checkout does."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import mujoco

# MuJoCo compiles from paths (the scenes <include> priamos.xml), so the models must be real
# files: a wheel and an editable install both lay the package out as a folder on disk.
MODELS_DIR = Path(str(files("priamos") / "models"))
ROBOT_XML = MODELS_DIR / "priamos.xml"
SCENES = {
    "t_corner": MODELS_DIR / "scene_t_corner.xml",
    "l_corner": MODELS_DIR / "scene_l_corner.xml",
    "docking": MODELS_DIR / "scene_docking.xml",
    "docking_narrow": MODELS_DIR / "scene_docking_narrow.xml",  # the first dock
}


def scene_path(name: str) -> Path:
    """The MJCF file of a named scene (t_corner, l_corner, docking, docking_narrow) or a path."""
    if name in SCENES:
        return SCENES[name]
    path = Path(name)
    if path.suffix == ".xml" and path.is_file():
        return path
    raise ValueError(f"unknown scene {name!r}: expected one of {sorted(SCENES)} or an MJCF file")


def load_model(name: str) -> mujoco.MjModel:
    """Compile a scene by name (or path) into an MjModel."""
    return mujoco.MjModel.from_xml_path(str(scene_path(name)))
