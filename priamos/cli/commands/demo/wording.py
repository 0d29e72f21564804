"""The counts `priamos demo`'s actions print: "1 demonstration", "2 demonstrations", and what
an interrupted write kept."""

from __future__ import annotations

from priamos.experiments.runs.paths import episodes_kept


def count(n: int, noun: str) -> str:
    """'1 demonstration', '2 demonstrations'."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def written(path: str, wanted: int) -> str:
    """What an interrupted write of `wanted` demonstrations has kept in `path`, in words."""
    return episodes_kept(path, wanted, "demonstrations")
