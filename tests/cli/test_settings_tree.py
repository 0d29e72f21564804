"""Each command's settings tree, walked field by field: every setting has one dotted name, is
settable from the command line (the tree's option, or one of the command's own flags) and from
a sweep under that name, and comes back under it from `results.json` (docs/design.md, "One
settings tree")."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import typing
from typing import Any

import pytest

from priamos.cli import main as cli
from priamos.experiments.replication import ReplicateConfig, fingerprint
from priamos.experiments.replication.config import LATER_SETTINGS
from priamos.experiments.settings import dotted_fields, flat_values
from priamos.experiments.sweeps.spec import FIXED, SETTINGS, parse_spec

# The replication's settings its own flags set, and the flag (None: each seed sets it).
REPLICATE_FLAGS = {
    "tables": "--tables",
    "trials": "--trials",
    "after_starts": "--starts",
    "user_actions": "--user-actions",
    "docking_bay": "--docking-bay",
    "user_horizon": "--user-horizon",
    "sensor": "--sensor",
    "sensor_resolution": "--sensor-resolution",
    "physics_step": "--physics-step",
    "teacher": "--teacher",
    "rerun": "--no-rerun",
    "learn.seed": None,
    "refine.seed": None,
    "refine.ask_user_action": "--user-actions",
}
# Another valid value of the settings whose type alone does not give one.
OTHER_VALUE = {
    "start_states": "padded",
    "margin_from": "readings",
    "lost_echo": "farthest",
    "goal_shape": "box",
    "goal_dims": "valid",
    "known_region": "grow",
    "region_dims": "all",
    "docking_bay": "narrow",
    "teacher_stop": "region",
    "teacher": "careful",
    "sensor": "laser",
    "translation": (0,),
    "action_lo": (-0.1, -0.1, -0.1),
    "action_hi": (0.3, 0.3, 0.3),
    "critic_bounds": (-2.0, 2.0),
    "explore_min": (0.01, 0.01, 0.01),
}


def tree_of(command: str):
    return cli.command_module(command).TREE


def other_value(name: str, kind: Any, default: Any) -> Any:
    """A valid value of the setting `name` other than its `default`."""
    leaf = name.rpartition(".")[2]
    if leaf in OTHER_VALUE:
        return OTHER_VALUE[leaf]
    if isinstance(default, tuple):
        return tuple(round(v * 0.5, 6) for v in default)
    options = [a for a in typing.get_args(kind) if a is not type(None)] or [kind]
    kind = options[0]
    if kind is bool:
        return not default
    if kind is int:
        return 1 if default is None else default + 1
    if kind is float:
        return 0.1 if not default else round(default * 0.5, 6)
    if typing.get_origin(kind) is tuple:
        return tuple(round(v * 0.5, 6) for v in default)
    raise AssertionError(f"{name}: no other value for {kind}")


def as_word(value: Any) -> str:
    """A value as one command-line word of the tree (YAML: lists bracketed, null)."""
    if isinstance(value, tuple):
        return "[" + ",".join(str(v) for v in value) + "]"
    if isinstance(value, bool):
        return str(value).lower()
    return "null" if value is None else str(value)


def fingerprint_leaves(d: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(fingerprint_leaves(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


@pytest.mark.parametrize("command", ["replicate", "known-policy", "learn"])
def test_every_field_of_a_tree_has_an_option_or_a_flag_of_its_own(command):
    tree = tree_of(command)
    prefix = f"{tree.key}." if tree.key else ""
    options = tree.options()
    for name in dotted_fields(tree.config_type):
        if tree.owns(name):
            continue
        assert f"--{prefix}{name}" in options, name
    # Every owned setting of the replication is one of its flags (or each seed's own).
    if command == "replicate":
        owned = {n for n in dotted_fields(ReplicateConfig) if tree.owns(n)}
        assert owned == set(REPLICATE_FLAGS)
        parser = cli._parser(["replicate"])
        (sub,) = [a for a in parser._actions if hasattr(a, "choices") and a.choices]
        flags = {s for a in sub.choices["replicate"]._actions for s in a.option_strings}
        assert {f for f in REPLICATE_FLAGS.values() if f} <= flags


def test_every_replication_setting_is_one_name_on_the_command_line_in_a_sweep_and_in_results():
    tree = tree_of("replicate")
    kinds = dotted_fields(ReplicateConfig)
    defaults = flat_values(ReplicateConfig())
    walked = 0
    for name, kind in kinds.items():
        if tree.owns(name):
            continue
        value = other_value(name, kind, defaults[name])
        words = [f"--{name}", as_word(value)]
        config = tree.parse(tree.split(words)[1], ReplicateConfig())
        assert flat_values(config)[name] == value, name
        # The same name in a sweep's TOML ...
        assert name in SETTINGS or name in FIXED, name
        toml = json.dumps(list(value)) if isinstance(value, tuple) else json.dumps(value)
        spec = parse_spec(f'seeds = 1\n[base]\n"{name}" = {toml}\n')
        assert flat_values(spec.points[0].config)[name] == value, name
        # ... and in results.json, whose "config" is the fingerprint (a setting added later
        # is named there only away from the value every earlier run had).
        group, _, leaf = name.rpartition(".")
        in_results = fingerprint_leaves(fingerprint(config))
        if (group, leaf) in LATER_SETTINGS and value == LATER_SETTINGS[(group, leaf)]:
            continue
        assert name in in_results, name
        got = in_results[name]
        assert (tuple(got) if isinstance(got, list) else got) == value, name
        walked += 1
    assert walked >= 70  # the whole tree, not a corner of it


@pytest.mark.parametrize("command", ["known-policy", "learn"])
def test_every_learner_setting_is_the_replications_name(command):
    tree = tree_of(command)
    learn = {f"learn.{n}" for n in dotted_fields(tree_of("learn").config_type)} - {"learn.seed"}
    assert learn <= {o.removeprefix("--") for o in tree.options()}
    assert learn <= {o.removeprefix("--") for o in tree_of("replicate").options()}


def test_a_config_file_gives_the_tree_and_options_after_it_override_it(tmp_path):
    tree = tree_of("replicate")
    printed = subprocess.run(
        [
            sys.executable,
            "-m",
            "priamos.cli.main",
            "replicate",
            "--sonar.critical_angle_deg",
            "25",
            "--learn.action_weights",
            "[100,100,30]",
            "--print_config",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert printed.returncode == 0, printed.stderr
    path = tmp_path / "settings.yaml"
    path.write_text(printed.stdout)
    config = tree.parse(tree.split(["--config", str(path)])[1], ReplicateConfig())
    assert config.sonar.critical_angle_deg == 25.0
    assert config.learn.action_weights == (100.0, 100.0, 30.0)
    later = tree.parse(
        tree.split(["--config", str(path), "--sonar.critical-angle-deg", "15"])[1],
        ReplicateConfig(),
    )
    assert later.sonar.critical_angle_deg == 15.0 and later.learn.action_weights[2] == 30.0


def test_former_spellings_say_what_replaces_them_and_do_what_it_does(capsys):
    tree = tree_of("replicate")
    own, words = tree.split(
        ["--seeds", "2", "--learn", "p=none", "--sonar", "critical_angle_deg=30", "--base=slip=0"]
    )
    assert own == ["--seeds", "2"]
    config = tree.parse(words, ReplicateConfig())
    assert (config.learn.p, config.sonar.critical_angle_deg, config.base.slip) == (None, 30, 0)
    err = capsys.readouterr().err
    for old, new in [
        ("--learn p=none", "--learn.p null"),
        ("--sonar critical_angle_deg=30", "--sonar.critical_angle_deg 30"),
    ]:
        assert f"priamos: {old} is deprecated" in err and f"use {new}" in err
    learn = tree_of("learn")
    _, words = learn.split(["--history", "auto", "--delta-r", "0.02", "--reaction-time", "2"])
    config = learn.parse(words, learn.config_type())
    assert (config.p, config.delta_R, config.d) == (None, 0.02, 2)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--learn.p", "x"], "--learn.p: expected an integer or null, got 'x'"),
        (["--sonar.critical", "3"], "--sonar.critical: unknown setting 'critical' of sonar"),
        (["--learn.p", "1", "--learn", "p=2"], "--learn.p and --learn p=2: one setting given"),
        (["--refine.r_min", "2"], "--refine.r_min: expected a finite number in [0.0, 1.0]"),
        (["--sonar"], "--sonar: expected NAME=VALUE"),
        (["--learn.p"], "--learn.p: expected a value after it"),
    ],
)
def test_a_wrong_setting_is_refused_naming_its_option(argv, message):
    tree = tree_of("replicate")
    with pytest.raises(ValueError) as caught:
        tree.parse(tree.split(argv)[1], ReplicateConfig())
    assert message in str(caught.value)


def test_the_help_gives_each_fields_comment_and_default():
    help_text = tree_of("replicate").help()
    assert "--sonar.critical_angle_deg" in help_text and "default: 20.0" in help_text
    # The learner's comment on p, from its source.
    assert "Perceptual history" in help_text
    assert dataclasses.is_dataclass(ReplicateConfig)
