"""Fixtures of the window tests (see `_window`)."""

import pytest
from _window import virtual_display


@pytest.fixture
def display():
    """A fresh virtual X display; yields ":N" (skips without Xvfb and xdotool)."""
    with virtual_display() as name:
        yield name
