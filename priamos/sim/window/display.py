"""Whether a native window can open here: the one check before any window is asked for."""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping


def has_display(environ: Mapping[str, str] | None = None) -> bool:
    """Always on macOS and Windows; elsewhere when DISPLAY or WAYLAND_DISPLAY is set."""
    if sys.platform in ("darwin", "win32"):
        return True
    env = os.environ if environ is None else environ
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))
