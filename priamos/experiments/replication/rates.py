"""Two or more replications, arm by arm: does a setting move the fresh-start success?

Each run's seeds give one success rate each per arm (the unrefined skill, the refined one, the
one refined with the user's actions, and the unrefined one from its own demonstrations'
starts). Against the first run, each other's difference of the seeds' mean rates comes with
Welch's 95% interval (`priamos.experiments.statistics.difference_interval`): the starts of one seed
share its demonstrations and its skill, so the seed, not the start, is the unit that varies
(docs/speed.md, "The physics step: 8 ms against 5 ms"). Collisions are the counts of runs.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from priamos.experiments.statistics import difference_interval

# (label, keys into a table's summary in results.json)
ARMS = (
    ("unrefined", ("before",)),
    ("refined", ("after",)),
    ("refined, user's actions", ("user_actions", "after")),
    ("own demonstrations' starts, unrefined", ("reproduction",)),
)


def load_results(path: str | Path) -> dict[str, Any]:
    """A replication's results.json (given as the file or its folder), checked for its tables."""
    p = Path(path)
    file = p / "results.json" if p.is_dir() else p
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(
            f"{path}: no results.json (expected a `priamos replicate` folder)"
        ) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{file}: not a readable results.json ({e})") from None
    if not isinstance(data, dict) or not any(t in data for t in ("1", "2", "3")):
        raise ValueError(f"{file}: expected a replication's results with tables 1-3")
    return data


def _arm(summary: dict, keys: Sequence[str]) -> dict | None:
    node: Any = summary
    for key in keys:
        node = node.get(key) if isinstance(node, dict) else None
    return node if isinstance(node, dict) and "per_seed" in node else None


def seed_rates(arm: dict) -> np.ndarray:
    """Each seed's success rate in one arm: its successes over its starts."""
    per_seed = np.asarray(arm["per_seed"], dtype=np.float64)
    return per_seed / (arm["starts"] / len(per_seed))


def rates_against(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per table and arm that every run has: per run its mean rate over the seeds and
    its collisions; for each run after the first, the difference to the first with Welch's
    interval and whether the interval excludes 0."""
    if len(results) < 2:
        raise ValueError(f"expected at least two replications, got {len(results)}")
    rows = []
    for table in ("1", "2", "3"):
        if not all(table in r for r in results):
            continue
        for label, keys in ARMS:
            arms = [_arm(r[table]["summary"], keys) for r in results]
            if any(a is None for a in arms):
                continue
            rates = [seed_rates(a) for a in arms]
            runs = [
                {"rate": float(x.mean()), "seeds": len(x), "collisions": a["collisions"]["count"]}
                for x, a in zip(rates, arms, strict=True)
            ]
            for run, x in zip(runs[1:], rates[1:], strict=True):
                d = difference_interval(rates[0], x)
                run.update(d, differs=not d["lo"] <= 0.0 <= d["hi"])
            rows.append({"table": table, "arm": label, "runs": runs})
    if not rows:
        raise ValueError("the replications share no table and arm with per-seed results")
    return rows


def rates_markdown(names: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a markdown table: rate (collisions), and against the first run the
    difference [Welch's 95% interval], marked where it excludes 0."""
    head = "| table | arm | " + " | ".join(names) + " |"
    lines = [head, "|---|---|" + "---|" * len(names)]
    for row in rows:
        first, *others = row["runs"]
        cells = [f"{first['rate']:.3f} ({first['collisions']})"]
        for run in others:
            mark = " **differs**" if run["differs"] else ""
            cells.append(
                f"{run['rate']:.3f} ({run['collisions']}): {run['difference']:+.3f} "
                f"[{run['lo']:+.3f}, {run['hi']:+.3f}]{mark}"
            )
        lines.append(f"| {row['table']} | {row['arm']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
