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
from priamos.sim.slip import BaseConfig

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


def base_tree(prog: str) -> Tree:
    """The settings tree of a command whose only tree is the base's (`--base.slip`, ...)."""
    return Tree(BaseConfig, key="base", prog=prog)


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
