"""The versions a result was made with, written beside every replication, comparison and
benchmark: one list, so that their files agree on what they record."""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version

# The packages whose versions decide the numbers (scipy's intervals aside).
PACKAGES = ("mujoco", "dm-control", "torch", "numpy", "priamos")


def version_of(name: str, missing: str = "unknown") -> str:
    """The installed version of distribution `name`, or `missing` (reported, not fatal)."""
    try:
        return version(name)
    except PackageNotFoundError:
        return missing


def versions() -> dict[str, str]:
    """Python's version and each of PACKAGES' ("unknown" where it is not installed)."""
    return {"python": platform.python_version(), **{name: version_of(name) for name in PACKAGES}}
