"""The versions a result was made with, written beside every replication, comparison and
benchmark: one list, so that their files agree on what they record."""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version

# The packages whose versions decide the numbers (scipy's intervals aside).
PACKAGES = ("mujoco", "dm-control", "torch", "numpy", "priamos")


def versions() -> dict[str, str]:
    """Python's version and each of PACKAGES' ("unknown" where it is not installed)."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # a missing distribution is reported, not fatal
            out[name] = "unknown"
    return out
