"""The sweep spec (TOML): a base configuration, axes of values per setting, and seeds.

Each point of the axes' product is a `ReplicateConfig`; each (point, seed) one task of
`priamos sweep`. Every error names the file, the line and the setting.

    seeds = 5                     # or a list: seeds = [0, 3, 7]
    [base]
    tables = ["1"]
    trials = 4
    [axes]
    "refine.r_min" = [0.3, 0.5, 0.7]
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
import tomllib
from pathlib import Path
from typing import Any

from priamos.data.input_files import regular_file
from priamos.experiments.replication import ReplicateConfig, fingerprint
from priamos.experiments.settings import coerce, dotted_fields, with_settings
from priamos.experiments.suite_refinement import MAX_SEED

# Set per seed by the replication itself (the seed, and `user_actions`): not sweepable.
FIXED = {
    "refine.seed": "the seed of each task sets it",
    "refine.ask_user_action": "set `user_actions` instead",
    "learn.seed": "the seed of each task sets it",
}
_TOP_KEYS = {"seeds", "base", "axes"}


class SpecError(ValueError):
    """A sweep spec that cannot run; the message names the file, line and setting."""


@dataclasses.dataclass(frozen=True)
class Point:
    """One point of the grid: its axis values and the full configuration they give."""

    index: int
    settings: dict[str, Any]  # axis values only, in the spec's axis order
    config: ReplicateConfig


@dataclasses.dataclass(frozen=True)
class Spec:
    """A parsed, validated sweep spec."""

    base: dict[str, Any]
    axes: dict[str, list[Any]]
    seeds: tuple[int, ...]
    points: tuple[Point, ...]


# --------------------------------------------------------------------------------------------
# The spec


SETTINGS: dict[str, Any] = {
    k: v for k, v in dotted_fields(ReplicateConfig).items() if k not in FIXED and k != "rerun"
}


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """`[base] refine.r_min = 1` and `[base.refine] r_min = 1` alike give {"refine.r_min": 1}."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = prefix + key
        if isinstance(value, dict) and name not in SETTINGS:
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


_HEADER = re.compile(r"^\s*\[\s*([^\]]+?)\s*\]")
_KEY = re.compile(
    r"^\s*((?:\"[^\"]*\"|'[^']*'|[A-Za-z0-9_\-]+)(?:\s*\.\s*(?:\"[^\"]*\"|'[^']*'|[A-Za-z0-9_\-]+))*)\s*="
)


def _lines(text: str) -> dict[tuple[str, str], int]:
    """(section, dotted setting) -> line number, for messages (tomllib keeps no positions)."""
    where: dict[tuple[str, str], int] = {}
    section = ""
    for number, line in enumerate(text.splitlines(), 1):
        if m := _HEADER.match(line):
            section = m.group(1).replace('"', "").replace("'", "").replace(" ", "")
            continue
        if m := _KEY.match(line):
            key = re.sub(r"\s*\.\s*", ".", m.group(1)).replace('"', "").replace("'", "")
            top, _, rest = section.partition(".")
            name = f"{rest}.{key}" if rest else key
            where.setdefault((top, name), number)
    return where


def parse_spec(text: str, source: str = "spec") -> Spec:
    """Parse and validate a sweep spec; every error names the line and the setting."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"{source}: not valid TOML: {e}") from None
    if not data:
        # An empty file would otherwise run the default replication as a "sweep" of one point.
        raise SpecError(f"{source}: the spec is empty; expected seeds, [base] and [axes]")
    where = _lines(text)

    def at(section: str, name: str) -> str:
        line = where.get((section, name))
        return f"{source}:{line}" if line else source

    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise SpecError(
            f"{at('', unknown[0])}: unknown entry {unknown[0]!r}; expected seeds, [base] and [axes]"
        )
    seeds = _seeds(data.get("seeds", 1), at("", "seeds"))
    sections: dict[str, dict[str, Any]] = {}
    for section in ("base", "axes"):
        raw = data.get(section, {})
        if not isinstance(raw, dict):
            raise SpecError(f"{at('', section)}: {section}: expected a table [{section}]")
        sections[section] = _flatten(raw)
    base: dict[str, Any] = {}
    axes: dict[str, list[Any]] = {}
    for section, flat in sections.items():
        for name, value in flat.items():
            where_ = at(section, name)
            if name in FIXED:
                raise SpecError(f"{where_}: {name} cannot be swept: {FIXED[name]}")
            if name not in SETTINGS and name != "rerun":
                close = [s for s in SETTINGS if s.endswith("." + name) or name.endswith(s)]
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise SpecError(
                    f"{where_}: unknown setting {name!r}{hint}; expected one of "
                    f"{', '.join(sorted(SETTINGS))}"
                )
            kind = bool if name == "rerun" else SETTINGS[name]
            try:
                if section == "base":
                    base[name] = coerce(name, kind, value)
                else:
                    if not isinstance(value, list) or not value:
                        raise TypeError(f"expected a non-empty list of values, got {value!r}")
                    axes[name] = [coerce(name, kind, v) for v in value]
            except TypeError as e:
                raise SpecError(f"{where_}: {name}: {e}") from None
            if section == "axes":
                # The same point twice would run the same tasks twice and count them as two.
                seen: list[Any] = []
                for v in axes[name]:
                    if v in seen:
                        raise SpecError(
                            f"{where_}: {name}: the value {v!r} is given twice; expected "
                            "distinct values (one point each)"
                        )
                    seen.append(v)
            if section == "base":
                try:
                    build_config({name: base[name]})
                except ValueError as e:
                    raise SpecError(f"{where_}: {name} = {value!r}: {e}") from None
            else:
                for v in axes[name]:
                    try:
                        build_config({**base, name: v})
                    except ValueError as e:
                        raise SpecError(f"{where_}: {name} = {v!r}: {e}") from None
    both = sorted(set(base) & set(axes))
    if both:
        raise SpecError(f"{at('axes', both[0])}: {both[0]} is in both [base] and [axes]")
    points = []
    for index, values in enumerate(itertools.product(*axes.values())):
        settings = dict(zip(axes, values, strict=True))
        try:
            config = build_config({**base, **settings})
        except ValueError as e:  # settings that are fine alone but not together
            raise SpecError(f"{source}: point {settings}: {e}") from None
        points.append(Point(index, settings, config))
    return Spec(base, axes, seeds, tuple(points))


def _seeds(value: Any, where: str) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 1 <= value <= MAX_SEED + 1:
            raise SpecError(
                f"{where}: seeds: expected an integer from 1 to {MAX_SEED + 1} or a list, "
                f"got {value}"
            )
        return tuple(range(value))
    if (
        isinstance(value, list)
        and value
        and all(
            isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_SEED for s in value
        )
        and len(set(value)) == len(value)
    ):
        return tuple(value)
    raise SpecError(
        f"{where}: seeds: expected N (seeds 0..N-1) or a list of distinct integers "
        f"0..{MAX_SEED}, got {value!r}"
    )


def build_config(settings: dict[str, Any]) -> ReplicateConfig:
    """The default replication with `settings` (dotted names) applied; rerun off unless set."""
    settings = {"rerun": False, **settings}
    return with_settings(ReplicateConfig(), settings)


def load_spec(path: str | Path) -> Spec:
    """The spec in the TOML file `path` (a regular file: a FIFO would never end)."""
    try:
        path = regular_file(path, "sweep spec")
    except (OSError, ValueError) as e:
        raise SpecError(str(e)) from None
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise SpecError(f"{path}: cannot read the spec: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise SpecError(
            f"{path}: not a text file in UTF-8 (byte {e.start} is 0x{e.object[e.start]:02x}); "
            "expected a TOML sweep spec"
        ) from None
    return parse_spec(text, str(path))


def task_key(config: ReplicateConfig, seed: int) -> str:
    return json.dumps({"config": fingerprint(config), "seed": int(seed)}, sort_keys=True)


def spec_settings(spec: Spec) -> dict[str, Any]:
    """What a folder's sweep is of: the spec's base and axes (more seeds extend it)."""
    return json.loads(json.dumps({"base": spec.base, "axes": spec.axes}))
