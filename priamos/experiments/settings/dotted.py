"""A config dataclass's settings by dotted name: the names, a value checked against a
field's type, and a config with some settings replaced.

A sweep's TOML gives plain TOML values (a list for a tuple, an integer for a float); the
command line's settings tree (`priamos.cli.settings_tree`) parses its own, and both end here
with `with_settings`, so that one check and one message serve both.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any


def dotted_fields(cls: type, prefix: str = "") -> dict[str, Any]:
    """Every settable dotted name of a config dataclass and its type, nested ones flattened."""
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        name, kind = prefix + f.name, hints[f.name]
        if dataclasses.is_dataclass(kind):
            out.update(dotted_fields(kind, name + "."))
        else:
            out[name] = kind
    return out


def _plural(kind: Any) -> str:
    """What many values of `kind` are called: "numbers", "integers", ..."""
    names = {bool: "true or false values", int: "integers", float: "numbers", str: "strings"}
    return names.get(kind, f"values of {describe(kind)}")


def describe(kind: Any) -> str:
    """What a value of `kind` is, in words: "an integer", "a number or a list", ..."""
    origin = typing.get_origin(kind)
    if kind is bool:
        return "true or false"
    if kind is int:
        return "an integer"
    if kind is float:
        return "a number"
    if kind is str:
        return "a string"
    if origin is tuple:
        items = [a for a in typing.get_args(kind) if a is not Ellipsis]
        return f"a list of {_plural(items[0])}" if len(set(items)) == 1 else "a list"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(describe(a) for a in typing.get_args(kind) if a is not type(None))
    return str(kind)


def coerce(name: str, kind: Any, value: Any) -> Any:
    """A TOML value as the type of its config field, or a SpecError-ready message."""
    if name == "tables":  # ("1", "3"): accept 1 and "1" alike
        if not isinstance(value, list) or not all(
            isinstance(t, str | int) and not isinstance(t, bool) for t in value
        ):
            raise TypeError(f'expected a list of tables like ["1", "3"], got {value!r}')
        return tuple(str(t) for t in value)
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        for option in typing.get_args(kind):
            if option is type(None):
                continue
            try:
                return coerce(name, option, value)
            except TypeError:
                continue
        raise TypeError(f"expected {describe(kind)}, got {value!r}")
    if kind is bool:
        if not isinstance(value, bool):
            raise TypeError(f"expected true or false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"expected an integer, got {value!r}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TypeError(f"expected a number, got {value!r}")
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise TypeError(f"expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(kind)
        item = args[0] if args else Any
        if not isinstance(value, list):
            raise TypeError(f"expected a list of {_plural(item)}, got {value!r}")
        if len(args) > 1 and args[-1] is not Ellipsis and len(value) != len(args):
            raise TypeError(f"expected a list of {len(args)} values, got {value!r}")
        return tuple(coerce(name, item, v) if item is not Any else v for v in value)
    raise TypeError(f"cannot be set from a spec (type {kind})")


def flat_values(config: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf setting of `config` (a config dataclass) by dotted name, nested ones
    flattened: `{"learn.rbf.dist_tol": None, ...}`."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(flat_values(value, f"{prefix}{f.name}."))
        else:
            out[prefix + f.name] = value
    return out


def with_settings(config: Any, settings: dict[str, Any]) -> Any:
    """`config` with `settings` ({dotted name: value}) replaced, nested configs rebuilt (so
    that each one's own checks run); the values are taken as given (see `coerce`)."""
    direct: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for name, value in settings.items():
        head, _, rest = name.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            direct[name] = value
    for head, sub in nested.items():
        direct[head] = with_settings(getattr(config, head), sub)
    return dataclasses.replace(config, **direct)
