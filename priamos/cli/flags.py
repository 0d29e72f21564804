"""The flags the `priamos` subcommands share, defined once, with one wording for every error.

One vocabulary across the commands: `--starts N` fresh starts, `--seeds N | --seed-list 0,5,9`
the seeds of a many-seed experiment, `--seed S` one environment seed, `--tables 1,3` the paper's
tables, `--docking-bay` the dock, `--sensor` the range sensor, `--physics-step` the physics step,
and `--out FILE` where a command writes one file against `--out DIR` where it writes a folder.
A flag renamed keeps its old spelling for one release (`add_deprecated_alias`): hidden from the
help, it says once on stderr which spelling replaces it, and does what the new one does.

This module stays light (no MuJoCo, no torch): what a flag's choices come from below the cli is
given by the command that adds it.
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Collection, Sequence

from priamos.cli.settings_tree import Tree
from priamos.data.sensors import DEFAULT_SENSOR, SENSORS
from priamos.sim.slip import MECANUM, BaseConfig, base_config

SEED_MAX = 2**32 - 1  # an environment's random state takes seeds 0..2**32 - 1
TASK_HELP = "suite task: corner_t (T-junction), corner_l (L-bend) or docking"


def at_least(minimum: int):
    """An argparse type: an integer >= `minimum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    return parse


def seed_type(maximum: int = SEED_MAX):
    """An argparse type: a seed, an integer 0..`maximum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not 0 <= value <= maximum:
            raise argparse.ArgumentTypeError(f"expected an integer 0..{maximum}, got {text!r}")
        return value

    return parse


def non_negative(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def add_sensor_argument(parser: argparse.ArgumentParser, *, of_skill: bool = False) -> None:
    """`--sensor sonar|laser` (`priamos.data.sensors`). `of_skill`: the command runs a skill, whose
    file names its sensor, so the default is the skill's own and a different one is refused."""
    kinds = ", ".join(f"'{name}': {spec.description}" for name, spec in SENSORS.items())
    default = "the skill's own (its file names it)" if of_skill else DEFAULT_SENSOR
    parser.add_argument(
        "--sensor",
        choices=sorted(SENSORS),
        default=None if of_skill else DEFAULT_SENSOR,
        help=f"the range sensor the skill reads; {kinds} (default: {default})",
    )


def add_user_horizon_argument(parser: argparse.ArgumentParser, default: int) -> None:
    """`--user-horizon SAMPLES`: how far ahead the simulated user judges e_S's firing;
    `default` is the simulated user's own (`priamos.sim.users.simulated.WATCHING_HORIZON`)."""
    parser.add_argument(
        "--user-horizon",
        type=at_least(1),
        default=default,
        metavar="SAMPLES",
        help="the simulated user judges e_S's firing by where the skill heads over this many "
        f"samples (default {default}: a person watching the next seconds; 1: C_S's "
        "next action only, the first replication's user)",
    )


def check_seed_range(seed: int, starts: int) -> None:
    """Refuse `--seed S --starts N` where the starts' seeds S..S+N-1 run past SEED_MAX."""
    last = seed + starts - 1
    if last > SEED_MAX:
        raise ValueError(
            f"--seed, --starts: the starts' seeds {seed}..{last} must end at {SEED_MAX} or "
            f"below; expected --seed at most {SEED_MAX - starts + 1}"
        )


def add_out_argument(
    parser: argparse.ArgumentParser,
    help: str,
    *,
    folder: bool = False,
    default: str | None = None,
    required: bool = False,
) -> argparse.Action:
    """`--out FILE` (the command writes one file) or, with `folder`, `--out DIR` (a folder of
    files); `help` says what is written, and a `default` is named after it."""
    if default is not None:
        help = f"{help} (default {default})"
    return parser.add_argument(
        "--out",
        default=default,
        required=required,
        metavar="DIR" if folder else "FILE",
        help=help,
    )


def add_starts_argument(
    parser: argparse.ArgumentParser, default: int, help_suffix: str = ""
) -> argparse.Action:
    """`--starts N`: how many fresh starts (dest `starts`); `help_suffix` says what for."""
    return parser.add_argument(
        "--starts",
        type=at_least(1),
        default=default,
        metavar="N",
        help=f"fresh starts{help_suffix} (default {default})",
    )


def add_seeds_arguments(parser: argparse.ArgumentParser, default: int) -> None:
    """`--seeds N` (seeds 0..N-1) or `--seed-list 0,5,9`, one or the other; `chosen_seeds`
    turns them into the seeds."""
    group = parser.add_mutually_exclusive_group()
    seeds = group.add_argument(
        "--seeds",
        type=int,
        default=default,
        metavar="N",
        help=f"seeds 0..N-1 (default {default})",
    )
    seed_list = group.add_argument(
        "--seed-list",
        default=None,
        metavar="S,S,...",
        help="these seeds instead of 0..N-1, e.g. 0,5,9",
    )
    _one_of(seeds, seed_list)  # also `--seeds 30` (the default) with --seed-list


def chosen_seeds(args: argparse.Namespace, maximum: int) -> list[int]:
    """The seeds `--seeds N` or `--seed-list` of `add_seeds_arguments` name, each 0..`maximum`
    (the experiment's largest seed); a ValueError naming the flag otherwise."""
    if args.seed_list is not None:
        expected = f"distinct integers 0..{maximum} separated by commas, like 0,1,2"
        items = args.seed_list.split(",")
        # Digits only: an empty item (1,,2) or one padded with spaces is a typing slip, not a seed.
        if not all(item.isascii() and item.isdigit() for item in items):
            raise ValueError(f"--seed-list: expected {expected}, got {args.seed_list!r}")
        seeds = [int(item) for item in items]
        if (
            not seeds
            or len(set(seeds)) != len(seeds)
            or not 0 <= min(seeds) <= max(seeds) <= maximum
        ):
            raise ValueError(f"--seed-list: expected {expected}, got {args.seed_list!r}")
        return seeds
    if not 1 <= args.seeds <= maximum + 1:
        raise ValueError(
            f"--seeds: expected an integer from 1 to {maximum + 1} (seeds 0..N-1), got {args.seeds}"
        )
    return list(range(args.seeds))


def _tables_in(text: str, tables: Collection[str], one: bool) -> tuple[str, ...]:
    """The tables `text` names, each once, all of `tables` (exactly one with `one`); a
    ValueError saying what was expected otherwise."""
    known = ", ".join(sorted(tables))
    chosen = tuple(t.strip() for t in text.split(",") if t.strip())
    twice = sorted({t for t in chosen if chosen.count(t) > 1})
    if twice:
        raise ValueError(f"table {', '.join(twice)} given twice in {text!r}")
    if not chosen or any(t not in tables for t in chosen):
        some = f"one of {known}" if one else f"some of {known} like 1,3"
        raise ValueError(f"expected {some}, got {text!r}")
    if one and len(chosen) > 1:
        raise ValueError(f"expected one table here, one of {known}; got {len(chosen)} in {text!r}")
    return chosen


def chosen_tables(text: str, tables: Collection[str]) -> tuple[str, ...]:
    """The tables `--tables TEXT` of `add_tables_argument` names; a ValueError naming the flag
    otherwise (checked when the command runs, as the seeds are)."""
    try:
        return _tables_in(text, tables, one=False)
    except ValueError as error:
        raise ValueError(f"--tables: {error}") from None


def one_table(tables: Collection[str]):
    """An argparse type: exactly one of `tables`, in `--tables`' wording."""

    def parse(text: str) -> str:
        try:
            (table,) = _tables_in(text, tables, one=True)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
        return table

    return parse


def add_tables_argument(
    parser: argparse.ArgumentParser,
    tables: Collection[str],
    default: str | None,
    help: str,
    *,
    one: bool = False,
    dest: str = "tables",
) -> argparse.Action:
    """`--tables 1,3`: some of the paper's `tables`, the text in `dest` for `chosen_tables`;
    with `one`, a command that takes a single table, which `dest` holds, checked as it is
    parsed (more than one is refused)."""
    return parser.add_argument(
        "--tables",
        dest=dest,
        type=one_table(tables) if one else None,
        default=default,
        metavar="T" if one else "T,T,...",
        help=help,
    )


def add_docking_bay_argument(
    parser: argparse.ArgumentParser, bays: Collection[str], default: str | None
) -> argparse.Action:
    """`--docking-bay`: one of `bays` (`priamos.sim.suite.DOCKING_BAYS`), dest `docking_bay`;
    None as `default` leaves the task's own (sensed), so that a command can tell one given."""
    return parser.add_argument(
        "--docking-bay",
        choices=tuple(bays),
        default=default,
        help="the docking task's dock: 'sensed', built for the sonar (the side and front "
        "sensors read 0.25 m at the goal; the default), or 'narrow', the first dock (0.12 m "
        "play, inside the sonar's blind zone)",
    )


def add_physics_step_argument(parser: argparse.ArgumentParser) -> argparse.Action:
    """`--physics-step SECONDS`: the physics step of every task (None: the suite's)."""
    return parser.add_argument(
        "--physics-step",
        type=float,
        default=None,
        metavar="SECONDS",
        help="the physics step of every task, 0.001-0.025 s splitting the 1 s sample period "
        "(default: the suite's, 0.008; 0.005 is the fine 5 ms model; `priamos physics-step` "
        "shows what each step changes)",
    )


def _history(text: str) -> int | None:
    """--history: an integer >= 0, or 'auto' (None: from the demonstration data)."""
    if text.strip().lower() == "auto":
        return None
    return at_least(0)(text)


def add_history_arguments(parser: argparse.ArgumentParser, start_rules: Sequence[str]) -> None:
    """`--history P|auto` (the perceptual history p, dest `history`) and `--start-states`
    (which samples give a training state; `start_rules` the learner's names for them)."""
    history = parser.add_argument(
        "--history",
        type=_history,
        default=0,
        metavar="P|auto",
        help="p: perceptual history in samples (default 0, the first model's), or 'auto': from "
        "the demonstrations, the smallest history that tells apart the states needing other "
        "actions (the paper's Section 2; the report says what each history left)",
    )
    start = parser.add_argument(
        "--start-states",
        choices=start_rules,
        default=start_rules[0],
        help="which samples give a training state: 'full', those with d + p readings before "
        "them (default, the first model's); 'padded', every one, the readings before the first "
        "being the first, as when the skill runs (docs/design.md)",
    )
    # Noted when given, so that --learn p=... or start_states=... beside them is refused.
    for action, name in ((history, "p"), (start, "start_states")):
        _in_slot(action, f"learn.{name}", lambda earlier, now: f"{now}: given twice")


# The learner settings that have a flag of their own besides `--learn NAME=VALUE`.
_LEARN_FLAGS = {"p": "--history", "start_states": "--start-states"}


def refuse_learner_setting_twice(args: argparse.Namespace, settings: dict[str, object]) -> None:
    """Refuse a learner setting given both by its own flag and by `--learn`, naming both."""
    taken = getattr(args, _GIVEN, None) or {}
    for name, flag in _LEARN_FLAGS.items():
        if name in settings and f"learn.{name}" in taken:
            raise ValueError(
                f"{flag} and --learn {name}={settings[name]}: one setting given twice, under "
                "two names; give one of them"
            )


def _setting(text: str) -> tuple[str, bool | int | float]:
    """`NAME=VALUE` as (name, value): true/false, an integer or a number."""
    name, sep, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    if not sep or not name or not raw:
        raise argparse.ArgumentTypeError(
            f"expected NAME=VALUE, e.g. critical_angle_deg=30; got {text!r}"
        )
    if raw.lower() in ("true", "false"):
        return name, raw.lower() == "true"
    for kind in (int, float):
        try:
            return name, kind(raw)
        except ValueError:
            continue
    raise argparse.ArgumentTypeError(f"{name}: expected true, false or a number, got {raw!r}")


def _learner_setting(text: str) -> tuple[str, object]:
    """`NAME=VALUE` of a learner setting: true/false, none (for settings a None derives, e.g.
    p=none: from the data), an integer, a number, or else a word (start_states=padded); a list
    as its values between commas, bracketed or not (action_weights=[100,100,30])."""
    name, sep, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    if not sep or not name or not raw:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, e.g. delta_R=0.02; got {text!r}")
    bracketed = raw.startswith("[") and raw.endswith("]")
    if bracketed or "," in raw:
        items = [v.strip() for v in (raw[1:-1] if bracketed else raw).split(",")]
        if any(not v for v in items) and items != [""]:
            raise argparse.ArgumentTypeError(
                f"{name}: expected a list of values between commas, e.g. 100,100,30; got {raw!r}"
            )
        return name, [_scalar(v) for v in items if v]
    return name, _scalar(raw)


def _scalar(raw: str) -> object:
    """One value of a learner setting: true/false, none, an integer, a number, or a word."""
    if raw.lower() in ("true", "false"):
        return raw.lower() == "true"
    if raw.lower() == "none":
        return None
    for kind in (int, float):
        try:
            return kind(raw)
        except ValueError:
            continue
    return raw


def add_learn_argument(parser: argparse.ArgumentParser) -> None:
    """`--learn NAME=VALUE` (repeatable): a learner setting by its dotted name, as a sweep
    names it under `learn.` (e.g. rbf.dist_tol=0.1, delta_R=0.02)."""
    parser.add_argument(
        "--learn",
        type=_learner_setting,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a learner setting, repeatable, by the name a sweep gives it under learn. (e.g. "
        "--learn start_states=padded --learn p=none, p from the data; --learn rbf.dist_tol=0.1; "
        "a wrong name lists them)",
    )


def given_settings(pairs: Sequence[tuple[str, object]], option: str) -> dict[str, object]:
    """NAME=VALUE pairs of a repeatable option, by name; a name given twice is refused."""
    settings: dict[str, object] = {}
    for name, value in pairs:
        if name in settings:
            raise ValueError(f"{option}: {name} given twice ({settings[name]} and {value})")
        settings[name] = value
    return settings


def add_sonar_argument(parser: argparse.ArgumentParser, names: Sequence[str]) -> None:
    """`--sonar NAME=VALUE` (repeatable): a setting of the sonar's beam model; `names` are the
    settings there are (the command checks the values against the model)."""
    parser.add_argument(
        "--sonar",
        type=_setting,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a setting of the sonar model, repeatable, e.g. --sonar critical_angle_deg=20 (the "
        f"first model's); one of: {', '.join(names)} (priamos/models/README.md gives each "
        "one's source and range)",
    )


def sonar_settings(args: argparse.Namespace) -> dict[str, bool | int | float]:
    """The --sonar settings given, by name; a name given twice is refused."""
    return given_settings(args.sonar, "--sonar")  # type: ignore[return-value]


def add_base_argument(parser: argparse.ArgumentParser, names: Sequence[str]) -> None:
    """`--base NAME=VALUE` (repeatable): a setting of the base's execution error (the
    mecanum rollers' slip, `priamos.sim.slip.BaseConfig`); `names` are the settings there are."""
    parser.add_argument(
        "--base",
        type=_setting,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a setting of the base's slip model, repeatable: --base slip=0 drives the exact "
        "base of every run before the model, --base slip=2 doubles the model (default: slip=1, "
        f"the published measurements' middle); one of: {', '.join(names)} "
        "(priamos/models/README.md gives each one's source and range)",
    )


def base_settings(args: argparse.Namespace) -> dict[str, bool | int | float]:
    """The --base settings given, by name; a name given twice is refused."""
    return given_settings(args.base, "--base")  # type: ignore[return-value]


def base_tree(prog: str) -> Tree:
    """The settings tree of a command whose only tree is the base's (`--base.slip`, ...)."""
    return Tree(BaseConfig, key="base", prog=prog)


def chosen_base(args: argparse.Namespace) -> BaseConfig:
    """The base a command drives: the mecanum model at the sources' middle, with the --base
    settings given (`--base slip=0`: the exact base)."""
    return base_config(base_settings(args) or MECANUM, "--base")


# The namespace attribute that notes, per slot, the option string given there: {slot: given}.
# A slot is a setting that two option strings set, of which one call may give only one: a flag
# and its deprecated spelling, `--seeds` and `--seed-list`. argparse's mutually exclusive groups
# cannot tell a value given from its default when the two are the same object (`--seeds 3`
# where 3 is the default), so the slots are noted here, whatever the value.
_GIVEN = "_flags_given"

# What a clash says: from the option string given earlier and the one given now.
Clash = Callable[[str, str], str]


def _take_slots(action: argparse.Action, namespace: argparse.Namespace, given: str) -> None:
    """Note that `given` set `action`'s slots; refuse another option string already there."""
    taken = getattr(namespace, _GIVEN, None)
    if taken is None:
        taken = {}
        setattr(namespace, _GIVEN, taken)
    for slot, clash in getattr(action, "slots", {}).items():
        earlier = taken.setdefault(slot, given)
        if earlier != given:
            raise argparse.ArgumentError(action, clash(earlier, given))


class _Slotted(argparse.Action):
    """An action that notes the slots it sets before it acts (see `_GIVEN`)."""

    slots: dict[str, Clash]

    def __call__(self, parser, namespace, values, option_string=None):
        _take_slots(self, namespace, option_string)
        super().__call__(parser, namespace, values, option_string)


@functools.cache
def _slotted(base: type[argparse.Action]) -> type[argparse.Action]:
    """`base` (argparse's store, say) that notes the slots it sets before it acts."""
    return type(f"Slotted{base.__name__}", (_Slotted, base), {})


def _in_slot(action: argparse.Action, slot: str, clash: Clash) -> None:
    """Make `action` note `slot` when given, so that another option string there is refused."""
    if not isinstance(action, _Slotted):
        action.__class__ = _slotted(type(action))
        action.slots = {}
    action.slots[slot] = clash


def _one_of(first: argparse.Action, second: argparse.Action) -> None:
    """Refuse `first` and `second` in one call, whatever their values."""
    slot = f"{first.dest}|{second.dest}"
    for action in (first, second):
        _in_slot(action, slot, lambda earlier, given: f"not allowed with argument {earlier}")


class _DeprecatedAlias(_Slotted):
    """A renamed flag's old spelling: says so once on stderr, then stores into the new one's
    dest what the new one would (the same type and choices)."""

    def __init__(self, option_strings: Sequence[str], dest: str, new: str, **kwargs) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.new = new
        self.slots: dict[str, Clash] = {}

    def __call__(self, parser, namespace, values, option_string=None):
        _take_slots(self, namespace, option_string)
        print(
            f"priamos: {option_string} is deprecated and will be removed in the next release; "
            f"use {self.new}",
            file=sys.stderr,
        )
        setattr(namespace, self.dest, values)


def add_deprecated_alias(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Keep `old`, the former spelling of the option `new` already added to `parser`, for one
    release: hidden from the help, parsed as `new` is, into its dest, with one line on stderr
    that names `new`. Both spellings in one call are refused, naming both."""
    found = [a for a in parser._actions if new in a.option_strings]
    if not found:
        raise ValueError(f"{new}: add the option before its deprecated spelling {old}")
    (target,) = found
    if target.nargs == 0:
        raise ValueError(f"{new}: only an option that takes a value can have a deprecated alias")
    alias = parser.add_argument(
        old,
        action=_DeprecatedAlias,
        new=new,
        dest=target.dest,
        type=target.type,
        choices=target.choices,
        nargs=target.nargs,
        metavar=target.metavar,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
    )

    def clash(earlier: str, given: str) -> str:
        return f"given with {earlier}: {old} is the deprecated spelling of {new}; give {new} only"

    for action in (target, alias):
        _in_slot(action, f"spelling of {target.dest}", clash)
