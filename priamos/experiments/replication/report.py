"""What a replication writes: `results.json`, `tables.md` (each table as the paper prints it,
ours beside the paper's, what the numbers say and how the runs ended) and the pictures."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from priamos.data.atomic import write_json_atomic, write_text_atomic
from priamos.experiments.anatomy.ends import COLUMNS, notes
from priamos.experiments.anatomy.plots import generalisation_series, plot_ends, plot_generalisation
from priamos.experiments.replication.aggregate import summarize
from priamos.experiments.replication.config import (
    COUNTS,
    PAPER,
    TABLES,
    ReplicateConfig,
    fingerprint,
)
from priamos.experiments.replication.plots import plot_paths, plot_table
from priamos.experiments.runs.versions import versions


def _fmt(m: float, lo: float, hi: float) -> str:
    return f"{m:.1f} [{lo:.1f}, {hi:.1f}]"


def table_markdown(
    table: str, summary: dict, trials: int, ends_by_run: dict[str, list[dict]] | None = None
) -> str:
    """The table as the paper prints it, ours beside the paper's, what the numbers say, and how
    the runs ended (`ends_by_run`: the end objects of the runs from the demonstrations' own
    starts, "reproduction", and of the fresh starts, "before" and "after")."""
    _, task, what = TABLES[table]
    paper = PAPER[table]
    head = "| function | " + " | ".join(f"trial {k + 1}" for k in range(trials)) + " |"
    lines = [f"### Table {table}: {what} (`{task}`, {summary['seeds']} seeds)", "", head]
    lines.append("|---|" + "---|" * trials)
    for name in COUNTS:
        s = summary[name]
        cells = []
        for k in range(trials):
            ours = _fmt(s["mean"][k], s["lo"][k], s["hi"][k])
            theirs = paper[name][k] if name in paper and k < 4 else "-"
            cells.append(f"{ours} (paper {theirs})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    for name in ("success", "reached"):
        s = summary[name]
        cells = []
        for k in range(trials):
            ours = f"{s['rate'][k]:.2f} [{s['lo'][k]:.2f}, {s['hi'][k]:.2f}]"
            theirs = paper["success"][k] if name == "success" and k < 4 else "-"
            cells.append(f"{ours} (paper {theirs})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    ua = summary.get("user_actions")
    if ua is not None:
        s = ua["C_S"]
        cells = [_fmt(s["mean"][k], s["lo"][k], s["hi"][k]) for k in range(trials)]
        lines.append("| C_S, user's actions | " + " | ".join(cells) + " |")
        s = ua["success"]
        cells = [f"{s['rate'][k]:.2f} [{s['lo'][k]:.2f}, {s['hi'][k]:.2f}]" for k in range(trials)]
        lines.append("| success, user's actions | " + " | ".join(cells) + " |")
    lines += ["", *fresh_start_lines(summary)]
    lines += ["", _verdict(table, summary, trials), ""]
    lines += anatomy_markdown(summary, trials, ends_by_run)
    return "\n".join(lines) + "\n"


def _rate(s: dict) -> str:
    return f"{s['rate']:.2f} [{s['lo']:.2f}, {s['hi']:.2f}]"


def _with_collisions(s: dict) -> str:
    """Success (Wilson's interval over the starts, then Student's over the seeds' own rates,
    which is wider where the seeds' skills differ), and beside it the collisions per run where
    the runs were kept."""
    over = s.get("over_seeds")
    spread = "" if over is None else f", over the seeds [{over['lo']:.2f}, {over['hi']:.2f}]"
    text = f"success {_rate(s)}{spread} (per seed: {s['per_seed']})"
    c = s.get("collisions")
    if c is not None:
        text += f"; collisions {c['count']} of {s['starts']}, {_rate(c)} per run"
    return text


def fresh_start_lines(summary: dict) -> list[str]:
    """The fresh starts after the trials (refined, cloned and user's actions), the unrefined
    skill from the same starts and from its demonstrations' own, each with its collisions, and
    whether refinement left the skill as safe as it was."""
    lines = [
        "After the trials, from fresh starts with exploration off: "
        + _with_collisions(summary["after"])
        + "."
    ]
    ua = summary.get("user_actions")
    if ua is not None:
        lines.append(
            "With the user's actions for new units (Section 6's other option, same skill and "
            "starts): " + _with_collisions(ua["after"]) + "."
        )
    b = summary.get("before")
    if b is not None:
        lines.append("The unrefined skill from the same starts: " + _with_collisions(b) + ".")
    r = summary.get("reproduction")
    if r is not None:
        lines.append(
            f"From its own {r['starts']} demonstrations' starts (the same environment seeds), "
            "the unrefined skill: " + _with_collisions(r) + "."
        )
    lines += safety_verdicts(summary)
    return lines


def safety_verdicts(summary: dict) -> list[str]:
    """Per refined arm: "refined collides no more than unrefined", held or not, from the
    collisions of the same fresh starts."""
    before = (summary.get("before") or {}).get("collisions")
    if before is None:
        return []
    arms = [("cloned actions", summary.get("after"))]
    if "user_actions" in summary:
        arms.append(("the user's actions", summary["user_actions"]["after"]))
    said = []
    for name, arm in arms:
        after = (arm or {}).get("collisions")
        if after is None:
            continue
        held = after["count"] <= before["count"]
        said.append(
            f"Refined with {name}, collides no more than unrefined: "
            f"{'held' if held else 'NOT held'} ({after['count']} against {before['count']} "
            f"collisions from the same {arm['starts']} starts)."
        )
    return said


def anatomy_markdown(
    summary: dict, trials: int, ends_by_run: dict[str, list[dict]] | None = None
) -> list[str]:
    """How the runs ended: a breakdown per trial and for the fresh starts, then what it shows."""
    rows = []
    for k, counts in enumerate(summary.get("ends", [])):
        rows.append((f"trial {k + 1}", counts))
    for key, label in (
        ("reproduction", "own demonstrations' starts, unrefined"),
        ("before", "fresh starts, unrefined"),
        ("after", "fresh starts, refined"),
    ):
        if "ends" in (summary.get(key) or {}):
            rows.append((label, summary[key]["ends"]))
    if "user_actions" in summary:
        rows.append(
            ("fresh starts, refined with user's actions", summary["user_actions"]["after"]["ends"])
        )
    if not rows:
        return []
    lines = [
        "How the runs ended (t_S in goal: success; e_S at first reading: the start lay outside "
        "the demonstrated states):",
        "",
        "| runs | " + " | ".join(name for _, name in COLUMNS) + " |",
        "|---|" + "---|" * len(COLUMNS),
    ]
    for label, counts in rows:
        lines.append(f"| {label} | " + " | ".join(str(counts[c]) for c, _ in COLUMNS) + " |")
    for key, label in (
        ("trials", "Trials"),
        ("reproduction", "Unrefined, from its own demonstrations' starts"),
        ("before", "Unrefined, fresh starts"),
        ("after", "Refined, fresh starts"),
    ):
        said = notes((ends_by_run or {}).get(key, []))
        if said:
            lines += ["", f"{label}: " + " ".join(said)]
    return ["", *lines, ""]


def _verdict(table: str, s: dict, trials: int) -> str:
    """Sentences on where ours agrees with the paper and where not, from the numbers."""
    paper = PAPER[table]
    said = []
    first, later = s["success"]["rate"][0], s["success"]["rate"][1:]
    reached = s["reached"]["rate"]
    if first > 0.2:
        said.append(
            f"Trial 1 succeeds in {first:.0%} of the seeds where the paper's failed: the "
            "unrefined skill's own t_S already stops it in the goal region there."
        )
    else:
        said.append(f"Trial 1 fails as in the paper (success {first:.0%}).")
    if later and min(later) >= 0.7:
        said.append("From trial 2 on the skill succeeds in most seeds, as in the paper.")
    elif later:  # one trial only: there is no "from trial 2 on" to speak of
        said.append(
            f"From trial 2 on success is {', '.join(f'{v:.0%}' for v in later)}, far below the "
            f"paper's {', '.join(map(str, paper['success'][1:]))}; the robot reached the goal "
            f"region in {', '.join(f'{v:.0%}' for v in reached)} of the trials, so "
            + (
                "what fails is mostly the motion, not only t_S."
                if max(reached) < 0.5
                else "t_S, not the motion, is what fails most."
            )
        )
    oc = s.get("outcomes", {})
    if oc:
        total = sum(oc.values())
        said.append(
            "Trials ended by: "
            + ", ".join(f"{k} {v} of {total}" for k, v in oc.items())
            + " (goal: t_S ended the run, confirmed or after the last allowed correction; error: "
            "e_S ended it; aborted: the user stopped the robot)."
        )
    c = s["C_S"]["mean"]
    if len(c) < 2:  # one trial: nothing can fall
        pass
    elif c[0] > 0 and c[-1] <= 0.25 * c[0]:
        said.append(
            f"Insertions into C_S fall from {c[0]:.1f} to {c[-1]:.1f}, the paper's shape "
            f"({paper['C_S'][0]} to {paper['C_S'][-1]})."
        )
    elif c[-1] < c[0]:
        said.append(
            f"Insertions into C_S fall from {c[0]:.1f} to {c[-1]:.1f} but not to the paper's "
            f"{paper['C_S'][-1]}: each new start and the exploration still lead into states "
            "no demonstration or earlier trial showed."
        )
    else:
        said.append(
            f"Insertions into C_S do not fall ({', '.join(f'{v:.1f}' for v in c)}; paper "
            f"{', '.join(map(str, paper['C_S']))}): each new start and the exploration lead "
            "into states no demonstration or earlier trial showed."
        )
    return " ".join(said)


def write_outputs(
    out: Path, runs: list[dict], config: ReplicateConfig, seeds: Sequence[int]
) -> dict:
    """results.json, tables.md and the pictures, from the runs."""
    results: dict[str, Any] = {
        "config": {**fingerprint(config), "seeds": list(seeds)},
        "versions": versions(),
    }
    md = ["# Replication of Tables 1-3", ""]
    for table in config.tables:
        summary = summarize(runs, table, config.trials)
        results[table] = {
            "paper": PAPER[table],
            "runs": [
                {"seed": r["seed"], **{k: v for k, v in r["tables"][table].items() if k != "paths"}}
                for r in runs
            ],
            "summary": summary,
        }
        ends_by_run = {
            key: [
                e["end"] for r in runs for e in (r["tables"][table].get(key) or {}).get("runs", [])
            ]
            for key in ("reproduction", "before", "after")
        }
        ends_by_run["trials"] = [
            t["end"] for r in runs for t in r["tables"][table]["trials"] if "end" in t
        ]
        md.append(table_markdown(table, summary, config.trials, ends_by_run))
    write_json_atomic(out / "results.json", results)
    write_text_atomic(out / "tables.md", "\n".join(md))
    _pictures(out, runs, config)
    return results


def _pictures(out: Path, runs: list[dict], config: ReplicateConfig) -> None:
    results = json.loads((out / "results.json").read_text())
    for table in config.tables:
        # The paper has 4 trials: show its points only where our trials line up with them.
        paper = {k: v[: config.trials] for k, v in PAPER[table].items()}
        paper = paper if config.trials <= 4 else {}
        plot_table(table, results[table]["summary"], paper, out / f"table_{table}.png")
        paths = runs[0]["tables"][table]["paths"]
        trial_paths = {k: [np.asarray(paths[k])] for k in ("1", str(config.trials)) if k in paths}
        demo = [np.asarray(p) for p in paths["demonstrated"]]
        plot_paths(TABLES[table][1], demo, trial_paths, out / f"paths_{table}.png")
        _anatomy_pictures(out, table, results[table]["summary"], runs, config.trials)


def _anatomy_pictures(out: Path, table: str, summary: dict, runs: list[dict], trials: int) -> None:
    """end_<table>.png (how the runs ended) and generalisation_<table>.png (success against
    the distance to the nearest demonstrated start), where the runs hold what they need."""
    bars = [(f"trial {k + 1}", c) for k, c in enumerate(summary.get("ends", []))]
    if "reproduction" in summary:
        bars.insert(0, ("own starts, unrefined", summary["reproduction"]["ends"]))
    for key, label in (("before", "fresh, unrefined"), ("after", "fresh, refined")):
        if "ends" in summary.get(key, {}):
            bars.append((label, summary[key]["ends"]))
    if "user_actions" in summary:
        bars.append(("fresh, refined, user's actions", summary["user_actions"]["after"]["ends"]))
    if bars:
        plot_ends(table, bars, out / f"end_{table}.png")
    series = generalisation_series([r["tables"][table] for r in runs])
    if series:
        title = f"Table {table}: success from fresh starts against the distance to a demonstration"
        plot_generalisation(series, out / f"generalisation_{table}.png", title)
