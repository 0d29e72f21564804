"""Fixtures of the window tests (see `_window`) and of the file-format tests (bags, Minari)."""

from pathlib import Path

import pytest
from _window import virtual_display

from priamos_mj.recording import record


@pytest.fixture
def display():
    """A fresh virtual X display; yields ":N" (skips without Xvfb and xdotool)."""
    with virtual_display() as name:
        yield name


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """Three corner_t demonstrations by the teacher (seed 0), recorded once per module."""
    path = tmp_path_factory.mktemp("rec") / "corner_t.hdf5"
    list(record("corner_t", 3, 0, path))
    return path
