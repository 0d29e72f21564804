"""Shared fixtures: small MuJoCo scenes around the real PRIAMOS model, built in the tests."""

from __future__ import annotations

import os

# Offscreen rendering without a display: choose EGL before anything imports mujoco.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
from collections.abc import Callable
from pathlib import Path

import mujoco
import pytest

from priamos.cli import main as cli
from priamos.sim.demo_recording import record
from priamos.sim.mjcf import MODELS_DIR, ROBOT_XML

OPERATOR_XML = MODELS_DIR / "operator.xml"


@dataclasses.dataclass
class RawPhysics:
    """The smallest thing priamos accepts as a physics: an MjModel and its MjData."""

    model: mujoco.MjModel
    data: mujoco.MjData


def build_scene(worldbody: str = "", operator: bool = False) -> RawPhysics:
    """Compile a scene that includes the real priamos/models/priamos.xml plus `worldbody`
    elements."""
    include = f'<include file="{ROBOT_XML}"/>'
    if operator:
        include += f'<include file="{OPERATOR_XML}"/>'
    xml = f'<mujoco model="test_scene">{include}<worldbody>{worldbody}</worldbody></mujoco>'
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return RawPhysics(model, data)


@pytest.fixture
def make_scene() -> Callable[..., RawPhysics]:
    """A factory: make_scene(worldbody_xml, operator=False) -> RawPhysics at the origin."""
    return build_scene


@pytest.fixture
def priamos_cli(capsys) -> Callable[..., tuple[int, str, str]]:
    """`priamos ARG...` run in this process: its exit status, standard output and error."""

    def run(*argv: str) -> tuple[int, str, str]:
        with pytest.raises(SystemExit) as exit_info:
            cli.main(list(argv))
        captured = capsys.readouterr()
        return exit_info.value.code, captured.out, captured.err

    return run


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """Three corner_t demonstrations by the teacher (seed 0), recorded once per module: the
    file-format tests' (bags, Minari) and the recording's."""
    path = tmp_path_factory.mktemp("rec") / "corner_t.hdf5"
    list(record("corner_t", 3, 0, path))
    return path
