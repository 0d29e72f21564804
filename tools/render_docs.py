#!/usr/bin/env python3
"""Render the measured tables of the README and docs/ from committed data (`make docs`).

A page marks each rendered block with HTML comments, which a reader of the rendered page
does not see:

    <!-- figures: replication-trials -->
    ...the table, as this tool wrote it...
    <!-- /figures -->

Each name is a renderer here that reads one committed data file in docs/results/ (a run's
command, commit, date, machine and figures: for a replication its results.json without the
per-run rows). `python tools/render_docs.py` rewrites every block; `--check` changes nothing
and exits 1 naming each block that differs from its data (tests/test_docs.py runs it).

A sentence quotes a figure through the same tool, inline:

    ... succeeds from <!-- fig: range replication-fresh: T corner @ unrefined; T corner @
    refined -->0.74-0.77<!-- /fig --> of fresh starts ...

(on one line in the page). The spec is `KIND[:DIGITS][[N]] SOURCE: SELECTION; SELECTION`:

- SOURCE is a block's name (its rendered tables; `NAME#2` is the block's second table), and
  a SELECTION is `ROW @ COLUMN`: the row whose first cell (or first two cells, joined by a
  space) is ROW, the column whose header is COLUMN (or begins with it; `#N`: the N-th;
  `PREFIX*`: every column that begins with PREFIX). The figure is the cell's first number, or
  its N-th (`[1]`, `[-1]` the last; `[*]`: every one).
- Or SOURCE is a committed JSON file (`docs/slip/known_policy.json`) and a SELECTION is a
  path into it, keys joined by `/`.
- A SELECTION may name its own SOURCE (`SOURCE: SELECTION`), for it and those after it.
- KIND: `value` (one selection), `range` (lowest-highest of the selections), `min`, `max`,
  `list` (each, in order, joined by ", "). `:DIGITS` rounds (half up) to that many decimals;
  otherwise a table's figure stays as printed. A KIND that names a function of QUOTES
  computes a figure the tables do not print (a share).

So a range quoted in a sentence is computed from exactly the rows it names, and `--check`
fails where the sentence's text differs.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import json
import re
import sys
from collections.abc import Callable
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the package of this tree, for its statistics
RESULTS = ROOT / "docs" / "results"
PAGES = ("README.md", "docs/*.md")
BLOCK = re.compile(
    r"(?P<open><!-- figures: (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(?P<close><!-- /figures -->)",
    re.S,
)
# A quote stays on one line: a marker broken over two would be read as text.
QUOTE = re.compile(
    r"(?P<open><!-- fig: (?P<spec>[^\n]*?) -->)(?P<body>[^\n]*?)(?P<close><!-- /fig -->)"
)
SPEC = re.compile(
    r"(?P<kind>[a-z][a-z0-9-]*)(?::(?P<digits>\d))?(?:\[(?P<nth>-?\d+|\*)\])?"
    r"(?: (?P<source>[^:]+): (?P<selections>.+))?$"
)
NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?")

TITLES = {
    "1": "Table 1: T corner (training)",
    "2": "Table 2: the same skill, unknown L corner",
    "3": "Table 3: docking",
}
FRESH = {"1": "T corner", "2": "L corner", "3": "docking"}


class FigureError(ValueError):
    """A page's block or quote that the tool cannot render: the message names it."""


@functools.cache
def read(relative: str) -> dict:
    """A committed data file (a path from the checkout's root), checked to say where its
    figures come from: the command, the commit, the date and the machine of its run."""
    path = ROOT / relative
    if not path.is_file():
        raise FigureError(f"{relative}: no such data file (the figures' committed data)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise FigureError(f"{relative}: not JSON ({e})") from None
    missing = [k for k in ("command", "commit", "date", "machine") if not data.get(k)]
    if missing:
        raise FigureError(f"{relative}: expected where its figures come from, missing {missing}")
    return data


def load(name: str) -> dict:
    """A committed data file of docs/results/ by its name."""
    return read(f"docs/results/{name}.json")


def _paper(value) -> str:
    return "-" if value is None else f"{value:g}"


def trial_table(table: str, result: dict) -> list[str]:
    """One of the paper's tables: our trial means with the paper's in brackets, then the
    user's-actions arm."""
    s, paper = result["summary"], result.get("paper", {})
    trials = len(s["C_S"]["mean"])
    lines = [
        f"| {TITLES[table]} | " + " | ".join(f"trial {k + 1}" for k in range(trials)) + " |",
        "|---|" + "---|" * trials,
    ]
    for name, key, digits in (
        ("C_S", "mean", 1),
        ("r_S", "mean", 1),
        ("t_S", "mean", 1),
        ("e_S", "mean", 1),
        ("success", "rate", 2),
        ("reached", "rate", 2),
    ):
        ours = s[name][key]
        # The paper's text: "the goal was reached in any of the trials" (docs/replication.md).
        theirs = [1] * trials if name == "reached" else paper.get(name, [None] * trials)
        cells = [f"{v:.{digits}f} ({_paper(p)})" for v, p in zip(ours, theirs, strict=True)]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    user = s.get("user_actions")
    if user is not None:
        lines.append(
            "| C_S, user's actions | " + " | ".join(f"{v:.1f}" for v in user["C_S"]["mean"]) + " |"
        )
        lines.append(
            "| success, user's actions | "
            + " | ".join(f"{v:.2f}" for v in user["success"]["rate"])
            + " |"
        )
    return lines


def _fresh(arm: dict | None) -> str:
    if arm is None:
        return "-"
    return f"{arm['rate']:.2f} [{arm['lo']:.2f}, {arm['hi']:.2f}], {arm['collisions']['count']}"


def fresh_rows(results: dict, suffix: str = "") -> dict[str, str]:
    """Per table, the fresh-start row: Wilson's interval and collisions per arm, the retrace."""
    rows = {}
    for table, name in FRESH.items():
        if table not in results:
            continue
        s = results[table]["summary"]
        own = s.get("reproduction")
        own_cell = (
            "-"
            if own is None
            else f"{own['rate']:.2f} [{own['lo']:.2f}, {own['hi']:.2f}] of {own['starts']}, "
            f"{own['collisions']['count']}"
        )
        cells = [
            _fresh(s.get("before")),
            _fresh(s.get("after")),
            _fresh((s.get("user_actions") or {}).get("after")),
            own_cell,
        ]
        rows[table] = f"| {name}{suffix} | " + " | ".join(cells) + " |"
    return rows


def replication_trials() -> str:
    """The README's three trial tables, from make run's run."""
    results = load("make_run")
    return "\n\n".join("\n".join(trial_table(t, results[t])) for t in TITLES if t in results)


def replication_fresh() -> str:
    """The fresh starts per arm, make run's run with the exact base's beside each table."""
    ours = fresh_rows(load("make_run"))
    exact = fresh_rows(load("make_run_exact"), ", exact base")
    lines = [
        "| fresh starts | unrefined | refined | refined, user's actions | own starts |",
        "|---|---|---|---|---|",
    ]
    for table in ours:
        lines.append(ours[table])
        if table in exact:
            lines.append(exact[table])
    return "\n".join(lines)


def replication_table(table: str) -> Callable[[], str]:
    """One trial table as docs/replication.md gives it, under its own heading."""

    def rendered() -> str:
        lines = trial_table(table, load("make_run")[table])
        lines[0] = "| |" + lines[0].split("|", 2)[2]
        return "\n".join(lines)

    return rendered


# The slip study's arms as docs/slip.md names them, in its order.
SLIP_ARMS = (
    ("unrefined", "unrefined"),
    ("refined, cloned actions", "refined"),
    ("refined, user's actions", "refined, user's actions"),
    ("own demonstrations' starts", "own demonstrations' starts"),
)


def slip_study() -> str:
    """docs/slip.md's table: per table and arm, each slip's success (collisions) and, against
    the exact base on the same seeds, the paired difference with Student's 95% interval."""
    data = read("docs/slip/study.json")
    points = data["points"]
    names = {0.0: "slip 0 (exact)", 1.0: "slip 1 (default)"}
    head = " | ".join(names.get(p["slip"], f"slip {p['slip']:g}") for p in points)
    lines = [f"| table | arm | {head} |", "|---|---|" + "---|" * len(points)]
    for table in ("1", "2", "3"):
        for key, label in SLIP_ARMS:
            arms = [p.get(table, {}).get(key) for p in points]
            if any(a is None for a in arms):
                continue
            rates = [_seed_rates(a) for a in arms]
            cells = [f"{rates[0].mean():.3f} ({arms[0]['collisions']})"]
            for arm, x in zip(arms[1:], rates[1:], strict=True):
                cells.append(f"{x.mean():.3f} ({arm['collisions']}): {_difference(rates[0], x)}")
            lines.append(f"| {table} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _seed_rates(arm: dict) -> np.ndarray:
    """Each seed's success rate in one arm of the slip study's data."""
    return np.asarray(arm["per_seed"]) / (arm["runs"] / len(arm["per_seed"]))


def _difference(first, other) -> str:
    """The paired difference of two arms' seed rates, Student's 95% interval, marked where it
    excludes 0."""
    from priamos.experiments.statistics import paired_difference_interval

    d = paired_difference_interval(first, other)
    mark = " **differs**" if not d["lo"] <= 0.0 <= d["hi"] else ""
    return f"{d['difference']:+.3f} [{d['lo']:+.3f}, {d['hi']:+.3f}]{mark}"


def slip_second_sample() -> str:
    """docs/slip.md's second sample (seeds 30-59, exact against slip 1, paired) and both
    samples pooled over the 60 seeds."""

    def points(name: str) -> dict[float, dict]:
        data = read(f"docs/slip/{name}")
        return {p["slip"]: p for p in data["points"]}

    first, second = points("study.json"), points("study_seeds_30-59.json")
    lines = [
        "| table | arm | seeds 30-59: exact | slip 1 | 60 seeds: exact | slip 1 |",
        "|---|---|---|---|---|---|",
    ]
    for table in ("1", "2", "3"):
        for key, label in SLIP_ARMS:
            arms = [p.get(table, {}).get(key) for p in (second[0.0], second[1.0])]
            pooled = [p.get(table, {}).get(key) for p in (first[0.0], first[1.0])]
            if any(a is None for a in arms + pooled):
                continue
            x, y = (_seed_rates(a) for a in arms)
            px = np.concatenate([_seed_rates(pooled[0]), x])
            py = np.concatenate([_seed_rates(pooled[1]), y])
            cells = [
                f"{x.mean():.3f} ({arms[0]['collisions']})",
                f"{y.mean():.3f} ({arms[1]['collisions']}): {_difference(x, y)}",
                f"{px.mean():.3f}",
                f"{py.mean():.3f}: {_difference(px, py)}",
            ]
            lines.append(f"| {table} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def slip_known_policy() -> str:
    """docs/slip.md's known-policy table: S1's and S0's retraces and the action errors."""
    data = read("docs/slip/known_policy.json")
    lines = [
        "| base | T corner: S1 retraces | S0 (ceiling) | docking: S1 retraces | S0 (ceiling) | "
        "error at S0's states, median / p90, T | at S1's own, T |",
        "|---|---|---|---|---|---|---|",
    ]
    for base, found in data["bases"].items():
        t, d = found["summary"]["corner_t"], found["summary"]["docking"]
        cells = [
            base,
            f"{t['retrace']['rate']:.2f} ({t['retrace']['success']}/{t['retrace']['starts']})",
            f"{t['teacher_retrace']['rate']:.2f}",
            f"{d['retrace']['rate']:.2f} ({d['retrace']['success']}/{d['retrace']['starts']}, "
            f"{d['demonstrated']} seeds demonstrated)",
            f"{d['teacher_retrace']['rate']:.2f}",
            f"{t['translation_cm']['median']:.1f} / {t['translation_cm']['p90']:.1f} cm",
            f"{t['on_path_translation_cm']['median']:.1f} / "
            f"{t['on_path_translation_cm']['p90']:.1f} cm",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def slip_goal_ends() -> str:
    """docs/slip.md's Table 3 diagnostic: where t_S stopped the robot, per arm and base."""
    data = read("docs/slip/goal_ends.json")
    lines = [
        "| arm (600 runs; own starts 60) | base | success | t_S ends | e_S ends (at the first "
        "reading) | within 5 cm | 7.5 cm | 10 cm | within 5° | 10° | 5 cm and 5° |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    bases = data["bases"]
    arms = [row["arm"] for row in next(iter(bases.values()))]
    for arm in arms:
        for base, rows in bases.items():
            r = next(row for row in rows if row["arm"] == arm)
            cm, deg = r["within_cm"], r["within_deg"]
            cells = [
                arm,
                base,
                r["success"],
                r["t_S"],
                f"{r['ends'].get('error', 0)} ({r['e_S_first']})",
                cm["5"],
                cm["7.5"],
                cm["10"],
                deg["5"],
                deg["10"],
                r["within_5cm_5deg"],
            ]
            lines.append("| " + " | ".join(map(str, cells)) + " |")
    return "\n".join(lines)


# Tables whose run's own data was not kept, copied from their pages into a data file that says
# so (its "transcribed"): each renders as `PREFIX-KEY`, and `PREFIX-source` says where from.
TRANSCRIBED = {
    "sonar": "docs/results/sonar_study.json",
    "learner": "docs/results/learner.json",
    "speed": "docs/results/speed.json",
    "comparison": "docs/results/comparison.json",
    "laser": "docs/results/laser.json",
}
# The sonar arms' summaries in a replication's results.json, in the sonar tables' order.
SONAR_ARMS = {
    "unrefined": ("before",),
    "refined": ("after",),
    "user's": ("user_actions", "after"),
    "retrace": ("reproduction",),
}


def markdown(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table; an empty cell as `| |`, the way the pages write a group named once."""

    def line(cells: list[str]) -> str:
        return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|"

    return "\n".join([line(header), "|" + "---|" * len(header), *map(line, rows)])


def sonar_model_row(table: str, header: list[str]) -> list[str]:
    """The sonar table's row for the model's own settings, from make run's exact-base run: the
    page says the sweeps' point at the model's values is that run to the last digit."""
    summary = load("make_run_exact")[table]["summary"]
    row = []
    for column in header[1:]:
        arm = summary
        for key in SONAR_ARMS[column]:
            arm = arm[key]
        row.append(
            f"{arm['rate']:.2f} [{arm['lo']:.2f}, {arm['hi']:.2f}] ({arm['collisions']['count']})"
        )
    return row


def transcribed(prefix: str, key: str) -> str:
    """One copied table, or with key `source` the paragraph that says where its figures are
    from. The sonar's critical-angle tables' 20° row is checked against make run's exact-base
    run, which repeats it."""
    path = TRANSCRIBED[prefix]
    data = read(path)
    if key == "source":
        commits = list(dict.fromkeys(t["commit"] for t in data["tables"].values()))
        at = f"commit {commits[0]}" if len(commits) == 1 else f"commits {', '.join(commits)}"
        return (
            f"*Not yet from a run's data: {data['transcribed']}. Measured {data['date']} at "
            f"{at}; {data['since']}.*"
        )
    if key not in data["tables"]:
        raise FigureError(f"{path}: no table {key!r}; tables: {sorted(data['tables'])}")
    entry = data["tables"][key]
    if prefix == "sonar" and key.startswith("critical-angle-"):
        model = next(r for r in entry["rows"] if r[0] == "20°")
        ours = sonar_model_row(entry["table"], entry["header"])
        if model[1:] != ours:
            raise FigureError(
                f"{path}: {key}'s 20° row {model[1:]} differs from make_run_exact.json's {ours}"
            )
    for same in entry.get("same_as", []):
        same_as(path, key, entry, same)
    return markdown(entry["header"], entry["rows"])


def same_as(path: str, key: str, entry: dict, same: dict) -> None:
    """A copied table's column that a committed run repeats (a block's column, row by row):
    each cell up to its first ":" (a difference follows) must read as that block's."""
    header, rows = entry["header"], entry["rows"]
    other = tables(rendered(same["block"]))[0]
    where = f"{path}: {key}"
    for row in rows:
        # A row's name as both tables give it: "1 unrefined" (a table's number and its arm).
        label = f"{row[0]} {row[1]}" if header[0] == "table" else row[0]
        ours = cells((header, rows), f"{label} @ {same['column']}", where)[0].split(":")[0]
        theirs = cells(other, f"{label} @ {same['block_column']}", where)[0].split(":")[0]
        if ours.strip() != theirs.strip():
            raise FigureError(f"{where}: {label!r} reads {ours!r}, {same['block']} {theirs!r}")


COMPARE_TASKS = {"corner_t": "T corner", "corner_l": "L corner", "docking": "docking"}
COMPARE_METHODS = {"rbf": "rbf (unrefined)"}


def _success(result: dict) -> str:
    s = result["success"]
    return f"{s['rate']:.2f} [{s['lo']:.2f}, {s['hi']:.2f}], {result['collisions']}"


def failed_ends(result: dict) -> str:
    """How a method's runs ended, t_S in the goal (its success) left out: largest first, in
    the failure anatomy's own words."""
    from priamos.experiments.anatomy.ends import COLUMNS

    ends = [(result["ends"].get(key, 0), label) for key, label in COLUMNS if key != "goal_inside"]
    return ", ".join(f"{label} {n}" for n, label in sorted(ends, key=lambda e: -e[0]) if n)


def slip_compare() -> str:
    """docs/slip.md's baselines table: each method on the exact base and at slip 1, and how
    the slip-1 runs that failed ended."""
    bases = read("docs/slip/compare.json")["bases"]
    exact, slip = bases["exact"]["summary"], bases["slip 1"]["summary"]
    lines = [
        "| task | method | exact base | slip 1 | how the slip-1 runs that failed ended |",
        "|---|---|---|---|---|",
    ]
    order = bases["slip 1"]["config"]["methods"]  # the command's order
    for task, methods in slip.items():
        for method in order:
            result = methods[method]
            cells = [
                COMPARE_TASKS.get(task, task),
                COMPARE_METHODS.get(method, method),
                _success(exact[task][method]),
                _success(result),
                failed_ends(result),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


RENDERERS: dict[str, Callable[[], str]] = {
    "slip-study": slip_study,
    "slip-goal-ends": slip_goal_ends,
    "slip-second-sample": slip_second_sample,
    "slip-known-policy": slip_known_policy,
    "slip-compare": slip_compare,
    "replication-trials": replication_trials,
    "replication-fresh": replication_fresh,
    **{f"replication-table-{t}": replication_table(t) for t in TITLES},
}


def pages() -> list[Path]:
    return sorted({p for pattern in PAGES for p in ROOT.glob(pattern)})


@functools.cache
def rendered(name: str) -> str:
    """A block's text as its renderer writes it (once per run: quotes read it too)."""
    prefix, _, key = name.partition("-")
    if name not in RENDERERS and prefix in TRANSCRIBED:
        return transcribed(prefix, key)
    if name not in RENDERERS:
        known = sorted(RENDERERS) + [f"{p}-..." for p in TRANSCRIBED]
        raise FigureError(f"unknown figures block {name!r}; expected one of {known}")
    return RENDERERS[name]()


Table = tuple[list[str], list[list[str]]]


def tables(text: str) -> list[Table]:
    """The Markdown tables of a block's text: each its header's cells and its rows' cells; an
    empty first cell takes the row's above (a table that names its group once)."""
    found: list[Table] = []
    lines: list[str] = []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            lines.append(line)
            continue
        if lines:
            cells = [[c.strip() for c in row.strip().strip("|").split("|")] for row in lines]
            rows = [r for r in cells[1:] if not all(set(c) <= set("-:") for c in r)]
            for above, row in itertools.pairwise(rows):
                if not row[0]:
                    row[0] = above[0]
            found.append((cells[0], rows))
            lines = []
    return found


def cells(table: Table, selection: str, where: str) -> list[str]:
    """The cells `ROW @ COLUMN` of a table (module docstring): one, or with COLUMN ending in
    `*`, every column whose header begins with the rest, left to right."""
    head, rows = table
    if " @ " not in selection:
        raise FigureError(f"{where}: expected ROW @ COLUMN, got {selection!r}")
    row_name, column = (part.strip() for part in selection.split(" @ ", 1))
    if row_name == "*":  # every row, top to bottom
        return [c for row in rows for c in cells((head, [row]), f"{row[0]} @ {column}", where)]
    # A row's name: its first cell, or its first two (a table and its arm), or the first
    # without its bracketed note ("exact (slip 0)").
    matches = [r for r in rows if row_name in (r[0], " ".join(r[:2]), r[0].split(" (")[0])]
    if len(matches) != 1:
        found = sorted({r[0] for r in rows})
        raise FigureError(f"{where}: {len(matches)} rows named {row_name!r}; rows: {found}")
    if column.endswith("*"):
        # Every data column: not the row's name, nor a second name column (a table's arm).
        first = 2 if " ".join(matches[0][:2]) == row_name else 1
        columns = [k for k, h in enumerate(head) if h.startswith(column[:-1]) and k >= first]
        if not columns:
            raise FigureError(f"{where}: no column begins {column[:-1]!r}; columns: {head}")
        return [matches[0][k] for k in columns]
    # `#N` is the N-th column (where two headers read alike); else the header as printed, then
    # without its bracketed note ("slip 0 (exact)"), then its start.
    columns = (
        [int(column[1:]) - 1]
        if re.fullmatch(r"#\d+", column) and 0 < int(column[1:]) <= len(head)
        else [k for k, h in enumerate(head) if h == column]
        or [k for k, h in enumerate(head) if h.split(" (")[0] == column]
        or [k for k, h in enumerate(head) if h.startswith(column)]
    )
    if len(columns) != 1:
        raise FigureError(f"{where}: {len(columns)} columns named {column!r}; columns: {head}")
    return [matches[0][columns[0]]]


def pointer(data, path: str, where: str):
    """The value at a `/`-joined path of keys (or list indices) into a data file."""
    value = data
    for key in path.split("/"):
        try:
            value = value[int(key)] if isinstance(value, list) else value[key]
        except (KeyError, IndexError, ValueError, TypeError):
            raise FigureError(f"{where}: no {key!r} at {path!r} in its data") from None
    return value


def number(text: str, nth: int, where: str) -> str:
    """The nth number printed in a cell, as printed."""
    found = NUMBER.findall(text)
    try:
        return found[nth]
    except IndexError:
        raise FigureError(f"{where}: no number {nth} in the cell {text!r}") from None


def rounded(figure: str, digits: int | None) -> str:
    """A printed figure, rounded half up as a reader would round it, or as printed."""
    if digits is None or not NUMBER.fullmatch(figure):
        return figure
    text = str(Decimal(figure).quantize(Decimal(1).scaleb(-digits), rounding=ROUND_HALF_UP))
    return "+" + text if figure.startswith("+") else text  # a difference keeps its sign


def figures(spec: re.Match, where: str) -> list[str]:
    """The selections' figures, as strings. A selection may name a source of its own
    (`SOURCE: SELECTION`), which then holds for the selections after it."""
    source, nth = spec["source"].strip(), spec["nth"] or "0"
    found = []
    for selection in (s.strip() for s in spec["selections"].split(";")):
        named = re.match(r"([a-z0-9#/_.-]+): (.+)$", selection)
        if named and " @ " not in named[1]:
            source, selection = named[1], named[2]
        found += _figures(source, selection, spec, nth, where)
    return found


def _figures(source: str, selection: str, spec: re.Match, nth: str, where: str) -> list[str]:
    """One selection's figures: a data file's value, or a block's table cells."""
    if source.endswith(".json"):
        value = pointer(read(source), selection, where)
        if spec["kind"] == "value" and isinstance(value, str):
            return [value]  # a date, a commit, a command: quoted as written
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise FigureError(f"{where}: expected a number at {selection!r}, got {value!r}")
        if isinstance(value, float) and spec["digits"] is None:
            raise FigureError(f"{where}: a float from {source} needs :DIGITS")
        return [str(value) if isinstance(value, int) else repr(value)]
    name, _, index = source.partition("#")
    try:
        found = tables(rendered(name))
    except FigureError as e:
        raise FigureError(f"{where}: {e}") from None
    k = int(index or 1) - 1
    if not 0 <= k < len(found):
        raise FigureError(f"{where}: block {name!r} has {len(found)} table(s), not {k + 1}")
    found_cells = cells(found[k], selection, where)
    if nth == "*":  # every number of each cell ("0.80 / 0.76 / 0.82")
        return [n for c in found_cells for n in NUMBER.findall(c)]
    return [number(c, int(nth), where) for c in found_cells]


def quote(spec_text: str, where: str) -> str:
    """The text of one inline quote (module docstring)."""
    where = f"{where}: quote {spec_text!r}"
    spec = SPEC.match(spec_text)
    if spec is None:
        raise FigureError(f"{where}: expected KIND[:DIGITS][[N]] SOURCE: SELECTION; ...")
    kind, digits = spec["kind"], spec["digits"]
    digits = None if digits is None else int(digits)
    if kind in QUOTES:
        return QUOTES[kind]()
    if spec["source"] is None:
        raise FigureError(f"{where}: unknown quote {kind!r}; expected one of {sorted(QUOTES)}")
    values = [rounded(f, digits) for f in figures(spec, where)]
    if kind == "value":
        if len(values) != 1:
            raise FigureError(f"{where}: value takes one selection, got {len(values)}")
        return values[0]
    if kind == "list":
        return ", ".join(values)
    if kind in ("min", "max"):
        return (min if kind == "min" else max)(values, key=Decimal)
    if kind == "range":
        lo, hi = min(values, key=Decimal), max(values, key=Decimal)
        return lo if Decimal(lo) == Decimal(hi) else f"{lo}-{hi}"
    raise FigureError(f"{where}: unknown kind {kind!r}; expected value, range, list, or one of "
                      f"{sorted(QUOTES)}")  # fmt: skip


def first_reading_cap() -> str:
    """The most docking's unrefined skill can succeed at slip 1, with e_S ending the runs it
    ends at the first reading: the share of the others."""
    row = next(
        r
        for r in read("docs/slip/goal_ends.json")["bases"]["slip 1"]
        if r["arm"].startswith("unrefined")
    )
    return rounded(repr(1 - row["e_S_first"] / row["runs"]), 2)


# Figures a sentence quotes that no table prints, each computed from its data.
QUOTES: dict[str, Callable[[], str]] = {"first-reading-cap": first_reading_cap}


def render(text: str, where: str) -> tuple[str, list[str]]:
    """`text` with every block and quote rendered anew, and the names of those that changed."""
    changed: list[str] = []

    def block(m: re.Match) -> str:
        try:
            body = rendered(m["name"]) + "\n"
        except FigureError as e:
            raise FigureError(f"{where}: {e}") from None
        if body != m["body"]:
            changed.append(m["name"])
        return m["open"] + body + m["close"]

    def inline(m: re.Match) -> str:
        body = quote(m["spec"], where)
        if body != m["body"]:
            changed.append(f"fig: {m['spec']} (page {m['body']!r}, data {body!r})")
        return m["open"] + body + m["close"]

    return QUOTE.sub(inline, BLOCK.sub(block, text)), changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 naming each stale block"
    )
    args = parser.parse_args(argv)
    stale = []
    try:
        for page in pages():
            text = page.read_text()
            new, changed = render(text, str(page.relative_to(ROOT)))
            stale += [f"{page.relative_to(ROOT)}: {name}" for name in changed]
            if changed and not args.check:
                page.write_text(new)
    except FigureError as e:
        print(f"render_docs: {e}", file=sys.stderr)
        return 2
    if args.check and stale:
        print("figures that differ from their data (make docs renders them):", file=sys.stderr)
        for line in stale:
            print(f"  {line}", file=sys.stderr)
        return 1
    print(f"{'stale' if args.check else 'rendered'}: {len(stale)} figure(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
