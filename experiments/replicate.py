"""`priamos replicate`: the paper's Tables 1-3, seed by seed, beside the paper's numbers.

Per seed, from scratch (`replicate_seed`, one pure, seeded function that the process pool and the
tests call alike): record the demonstrations with the human-like teacher (10 in the T corner, 2
for docking; operator present), detect the operator's sensors, learn (MIN_S = 4, delta_R = 0.05),
then refine over 4 trials, each from another start, with the simulated user: Table 1 the corner
skill in corner_t, Table 2 the same unrefined skill in the unknown corner_l, Table 3 the docking
skill in docking. After the trials the refined skill is applied from fresh starts with
exploration off: what a user gets. Nothing is tuned to the paper's numbers; they are only shown.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import sys
import tempfile
from collections.abc import Sequence
from contextlib import closing
from pathlib import Path
from typing import Any

import numpy as np

from experiments import interrupts
from experiments.anatomy import COLUMNS, count_columns, notes
from experiments.backends import Backend, run_tasks
from experiments.files import write_json_atomic, write_text_atomic
from experiments.refine import (
    MAX_SEED,
    refine_in_suite,
    trial_end,
    trial_seed,
)  # fresh starts: k >= 100
from experiments.seed_files import (
    OtherSettingsError,
    finished_seeds,
    found_settings,
    seed_record,
)
from learning.pipeline import LearnConfig
from learning.refine import RefineConfig, TrialResult
from learning.skill import Skill

# The paper's numbers (DESIGN.md), per trial 1-4.
PAPER: dict[str, dict[str, list[int]]] = {
    "1": {"C_S": [9, 4, 1, 0], "r_S": [9, 4, 1, 0], "t_S": [1, 0, 0, 0], "success": [0, 1, 1, 1]},
    "2": {
        "C_S": [12, 4, 0, 0],
        "r_S": [12, 4, 0, 0],
        "t_S": [1, 1, 0, 0],
        "success": [0, 1, 1, 1],
    },
    "3": {
        "C_S": [11, 3, 0, 0],
        "r_S": [13, 4, 0, 0],
        "t_S": [1, 0, 0, 0],
        "success": [0, 1, 1, 1],
    },
}
TABLES = {  # table: (skill learned in, refined in, what the paper calls it)
    "1": ("corner_t", "corner_t", "corner skill in the T corner (training)"),
    "2": ("corner_t", "corner_l", "corner skill in the unknown L corner"),
    "3": ("docking", "docking", "docking"),
}
DEMONSTRATIONS = {"corner_t": 10, "docking": 2}
COUNTS = ("C_S", "r_S", "t_S", "e_S")


@dataclasses.dataclass(frozen=True)
class ReplicateConfig:
    """Every setting of one replication run (per seed the same)."""

    tables: tuple[str, ...] = ("1", "2", "3")
    trials: int = 4
    after_starts: int = 20
    learn: LearnConfig = dataclasses.field(default_factory=LearnConfig)
    refine: RefineConfig = dataclasses.field(default_factory=RefineConfig)
    # New units take an action asked of the (simulated) user instead of the nearest unit's:
    # the paper's option beside cloning, reported apart.
    user_actions: bool = False
    # Also refine each table with the user's actions for new units, from the same skill and
    # starts, and report it beside the cloned actions (ignored with `user_actions`).
    user_action_arm: bool = True
    # Docking's demonstrations, trials and fresh starts from the room's whole south half and
    # +-30 degrees, instead of at the mark as in the corners (the earlier set-up, reported apart).
    wide_start: bool = False
    # Every task's start region and heading spread scaled by this (1: as the scenes have them),
    # for demonstrations, trials and fresh starts alike.
    start_scale: float = 1.0
    # Where the scripted teacher ends a demonstration ("aimed": where it meant to stop;
    # "region": at the goal region's edge, the earlier set-up) and whether the simulated user
    # waits at the goal while the robot closes in on its centre (False: stops it at the edge).
    teacher_stop: str = "aimed"
    user_waits_at_goal: bool = True
    rerun: bool = True

    def __post_init__(self) -> None:
        bad = [t for t in self.tables if t not in TABLES]
        if bad or not self.tables or len(set(self.tables)) != len(self.tables):
            raise ValueError(
                f"tables: expected some of {sorted(TABLES)}, each once, got {list(self.tables)}"
            )
        if self.teacher_stop not in ("aimed", "region"):
            raise ValueError(
                f"teacher_stop: expected 'aimed' or 'region', got {self.teacher_stop!r}"
            )
        for name in ("trials", "after_starts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"--{name.replace('_', '-')}: expected an integer >= 1, got {v}")


# --------------------------------------------------------------------------------------------
# One seed


def task_kwargs(task: str, config: ReplicateConfig) -> dict:
    """The task settings a replication uses for `task` (its start region)."""
    kwargs: dict[str, Any] = {"wide_start": True} if config.wide_start and task == "docking" else {}
    if config.start_scale != 1.0:
        kwargs["start_scale"] = float(config.start_scale)
    return kwargs


def _learn(
    task: str, seed: int, folder: Path, config: LearnConfig, kwargs: dict, teacher_stop: str
) -> tuple[Skill, dict, list]:
    from experiments.learn import learn_from_files
    from priamos_mj import demos
    from priamos_mj.recording import record
    from priamos_mj.teacher import TEACHERS

    path = folder / f"{task}.hdf5"
    teacher = dataclasses.replace(TEACHERS[task], stop=teacher_stop)
    list(record(task, DEMONSTRATIONS[task], seed, path, teacher=teacher, task_kwargs=kwargs))
    skill, report, _, _ = learn_from_files([path], "auto", config)
    demo_paths = [e.poses[:, :2] for e in demos.load(path).episodes]
    initial = {
        "demonstrations": len(report.demos),
        "samples_per_demonstration": [d.samples for d in report.demos],
        "samples_kept": report.kept,
        "allowed": report.allowed,
        "sensors": report.sensors,
        "U": report.relevant_actions,
        "K": report.contributions,
        "C_S_units": report.control_units,
        "r_S_units": report.critic_units,
    }
    return skill, initial, demo_paths


def _after(
    skill: Skill, task: str, seed: int, config: ReplicateConfig, demo_starts: list
) -> dict[str, Any]:
    """The refined skill from fresh starts, exploration off, no refinement.

    Each start's `end` says how it ended; `demo_distance` is the distance (m) from its start to
    the nearest demonstrated start (None where the skill was demonstrated in another scene).
    """
    from experiments.anatomy import count_kinds
    from experiments.learn import apply_in_suite

    starts = config.after_starts
    seeds = [trial_seed(seed, 100 + j) for j in range(starts)]
    runs = apply_in_suite(
        skill, task, seeds, r_min=config.refine.r_min, task_kwargs=task_kwargs(task, config)
    )
    success = sum(r["success"] for r in runs)
    reached = sum(r["reached"] for r in runs)
    demo = np.asarray(demo_starts, dtype=np.float64).reshape(-1, 2)
    per_start = []
    for r in runs:
        xy = np.asarray(r["start"][:2])
        near = float(np.linalg.norm(demo - xy, axis=1).min()) if demo.size else None
        per_start.append(
            {
                "success": bool(r["success"]),
                "reached": bool(r["reached"]),
                "start": r["start"],
                "demo_distance": near,
                "end": r["end"],
            }
        )
    return {
        "starts": starts,
        "success": success,
        "reached": reached,
        "rate": success / starts,
        "ends": count_kinds(r["end"] for r in runs),
        "runs": per_start,
    }


def _record_trial(out: Path, table: str, seed: int, k: int, task: str, result, poses) -> None:
    from priamos_mj.rerun_log import log_trial

    rec = result.record.arrays()
    path = out / "rerun" / table / str(seed) / f"trial_{k + 1}.rrd"
    path.parent.mkdir(parents=True, exist_ok=True)
    log_trial(
        path,
        task,
        np.asarray(poses),
        rec["readings"],
        activation_max=rec["activation_max"],
        expected=rec["expected"],
        evaluation=result.evaluation,
        events=result.record.events,
        title=f"Table {table}, seed {seed}, trial {k + 1}",
    )


def _refine_arm(
    skill: Skill,
    table: str,
    task: str,
    seed: int,
    config: ReplicateConfig,
    user_actions: bool,
    demo_starts: list,
    out: str | Path | None,
) -> dict[str, Any]:
    """The trials of one table from `skill`, then the refined skill from the fresh starts.

    `user_actions`: new units take the simulated user's action (an expert teacher's) instead of
    the nearest unit's. Returns the trials' rows (with their `end`), `after` and the true paths.
    """
    from priamos_mj.user import SimulatedUser, UserConfig

    user = SimulatedUser(
        UserConfig(teacher=task if user_actions else None, wait_at_goal=config.user_waits_at_goal)
    )
    rcfg = dataclasses.replace(config.refine, seed=int(seed), ask_user_action=user_actions)
    poses: list[np.ndarray] = []
    ends: list[dict] = []

    def keep(k: int, res: TrialResult) -> None:
        poses.append(np.asarray(user.poses))  # the true path, for pictures only
        ends.append(trial_end(res, user))
        if out is not None and config.rerun:
            _record_trial(Path(out), table, seed, k, task, res, user.poses)

    kwargs = task_kwargs(task, config)
    refined, trials = refine_in_suite(skill, task, config.trials, seed, user, rcfg, keep, kwargs)
    return {
        "trials": [{**t.row(), "end": e} for t, e in zip(trials, ends, strict=True)],
        "after": _after(refined, task, seed, config, demo_starts),
        "poses": poses,
    }


def replicate_seed(seed: int, config: ReplicateConfig, out: str | Path | None = None) -> dict:
    """One seed of the replication, from scratch; deterministic for (seed, config).

    Returns a JSON-safe dict: per table the initial skill, the trials' rows and the fresh-start
    evaluation, plus the paths (demonstrated, trials 1 and last) for the pictures. With `out`
    and `config.rerun`, writes one rerun recording per trial under `out/rerun/`.
    """
    import torch

    torch.set_num_threads(1)  # small tensors; one thread keeps sums in one order everywhere
    skills: dict[str, tuple[Skill, dict, list]] = {}
    result: dict[str, Any] = {"seed": int(seed), "tables": {}}
    with tempfile.TemporaryDirectory(prefix="priamos-replicate-") as tmp:
        for table in config.tables:
            learned_in, task, _ = TABLES[table]
            if learned_in not in skills:
                skills[learned_in] = _learn(
                    learned_in,
                    seed,
                    Path(tmp),
                    config.learn,
                    task_kwargs(learned_in, config),
                    config.teacher_stop,
                )
            skill, initial, demo_paths = skills[learned_in]
            demo_starts = [p[0] for p in demo_paths] if learned_in == task else []
            arm = _refine_arm(
                skill, table, task, seed, config, config.user_actions, demo_starts, out
            )
            result["tables"][table] = {
                "task": task,
                "initial": initial,
                "trials": arm["trials"],
                # The same fresh starts for the unrefined and the refined skill: what the
                # evaluations changed, start by start.
                "before": _after(skill, task, seed, config, demo_starts),
                "after": arm["after"],
                "paths": {
                    "demonstrated": [p.tolist() for p in demo_paths] if learned_in == task else [],
                    "1": arm["poses"][0][:, :2].tolist(),
                    str(config.trials): arm["poses"][-1][:, :2].tolist(),
                },
            }
            if config.user_action_arm and not config.user_actions:
                # Section 6's other source of a new unit's action, from the same skill and
                # starts: the user's instead of the nearest unit's (no recordings).
                other = _refine_arm(skill, table, task, seed, config, True, demo_starts, None)
                result["tables"][table]["user_actions"] = {
                    "trials": other["trials"],
                    "after": other["after"],
                }
    return result


# --------------------------------------------------------------------------------------------
# Statistics over seeds


def mean_interval(values: Sequence[float], level: float = 0.95) -> dict[str, float]:
    """Mean and a Student-t interval of the mean (the mean itself when all values agree)."""
    from scipy import stats

    v = np.asarray(values, dtype=np.float64)
    m = float(v.mean())
    if v.size < 2 or float(v.std()) == 0.0:
        return {"mean": m, "lo": m, "hi": m}
    half = float(stats.t.ppf(0.5 + level / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
    return {"mean": m, "lo": m - half, "hi": m + half}


def wilson(successes: int, n: int, z: float = 1.959964) -> dict[str, float]:
    """Success rate with the Wilson score interval (95% by default)."""
    if n == 0:
        return {"rate": float("nan"), "lo": 0.0, "hi": 1.0}
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"rate": p, "lo": max(0.0, centre - half), "hi": min(1.0, centre + half)}


def summarize(runs: Sequence[dict], table: str, trials: int) -> dict[str, Any]:
    """Per trial: mean and 95% interval of each count, success and reached with Wilson."""
    rows = [r["tables"][table] for r in runs]
    out: dict[str, Any] = {"seeds": len(rows)}
    for name in COUNTS:
        per_trial = [mean_interval([row["trials"][k][name] for row in rows]) for k in range(trials)]
        out[name] = {key: [t[key] for t in per_trial] for key in ("mean", "lo", "hi")}
        out[name]["lo"] = [max(0.0, v) for v in out[name]["lo"]]  # a count is never negative
    for name in ("success", "reached"):
        per_trial = [
            wilson(sum(row["trials"][k][name] for row in rows), len(rows)) for k in range(trials)
        ]
        out[name] = {key: [t[key] for t in per_trial] for key in ("rate", "lo", "hi")}
    for key in ("before", "after"):  # the unrefined and the refined skill, same fresh starts
        if not all(key in row for row in rows):
            continue
        won = sum(row[key]["success"] for row in rows)
        starts = sum(row[key]["starts"] for row in rows)
        out[key] = wilson(won, starts)
        out[key]["per_seed"] = [row[key]["success"] for row in rows]
        if all("runs" in row[key] for row in rows):
            out[key]["ends"] = count_columns(e["end"] for row in rows for e in row[key]["runs"])
    if rows and all("user_actions" in row for row in rows):
        out["user_actions"] = _arm_summary([row["user_actions"] for row in rows], trials)
    if all("end" in t for row in rows for t in row["trials"]):
        out["ends"] = [
            count_columns(row["trials"][k]["end"] for row in rows) for k in range(trials)
        ]
    outcomes: dict[str, int] = {}
    for row in rows:
        for t in row["trials"]:
            outcomes[t["outcome"]] = outcomes.get(t["outcome"], 0) + 1
    out["outcomes"] = dict(sorted(outcomes.items()))
    return out


def _arm_summary(arms: Sequence[dict], trials: int) -> dict[str, Any]:
    """Success and C_S insertions per trial, and the fresh starts, of the user-actions arm."""
    out: dict[str, Any] = {}
    per_trial = [mean_interval([a["trials"][k]["C_S"] for a in arms]) for k in range(trials)]
    out["C_S"] = {key: [t[key] for t in per_trial] for key in ("mean", "lo", "hi")}
    won = [wilson(sum(a["trials"][k]["success"] for a in arms), len(arms)) for k in range(trials)]
    out["success"] = {key: [t[key] for t in won] for key in ("rate", "lo", "hi")}
    out["after"] = wilson(
        sum(a["after"]["success"] for a in arms), sum(a["after"]["starts"] for a in arms)
    )
    out["after"]["per_seed"] = [a["after"]["success"] for a in arms]
    out["after"]["ends"] = count_columns(e["end"] for a in arms for e in a["after"]["runs"])
    return out


# --------------------------------------------------------------------------------------------
# Reports


def _fmt(m: float, lo: float, hi: float) -> str:
    return f"{m:.1f} [{lo:.1f}, {hi:.1f}]"


def table_markdown(
    table: str, summary: dict, trials: int, ends_by_run: dict[str, list[dict]] | None = None
) -> str:
    """The table as the paper prints it, ours beside the paper's, what the numbers say, and how
    the runs ended (`ends_by_run`: the fresh starts' end objects, "before" and "after")."""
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
    a = summary["after"]
    lines += [
        "",
        f"After the trials, from fresh starts with exploration off: success "
        f"{a['rate']:.2f} [{a['lo']:.2f}, {a['hi']:.2f}] (per seed: {a['per_seed']}).",
    ]
    if ua is not None:
        u = ua["after"]
        lines.append(
            f"With the user's actions for new units (Section 6's other option, same skill and "
            f"starts): {u['rate']:.2f} [{u['lo']:.2f}, {u['hi']:.2f}] (per seed: "
            f"{u['per_seed']})."
        )
    b = summary.get("before")
    if b is not None:
        lines.append(
            f"The unrefined skill from the same starts: {b['rate']:.2f} [{b['lo']:.2f}, "
            f"{b['hi']:.2f}] (per seed: {b['per_seed']})."
        )
    lines += ["", _verdict(table, summary, trials), ""]
    lines += anatomy_markdown(summary, trials, ends_by_run)
    return "\n".join(lines) + "\n"


def anatomy_markdown(
    summary: dict, trials: int, ends_by_run: dict[str, list[dict]] | None = None
) -> list[str]:
    """How the runs ended: a breakdown per trial and for the fresh starts, then what it shows."""
    rows = []
    for k, counts in enumerate(summary.get("ends", [])):
        rows.append((f"trial {k + 1}", counts))
    for key, label in (("before", "fresh starts, unrefined"), ("after", "fresh starts, refined")):
        if "ends" in summary.get(key, {}):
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


def versions() -> dict[str, str]:
    from importlib.metadata import version

    out = {"python": platform.python_version()}
    for name in ("mujoco", "dm-control", "torch", "numpy", "priamos"):
        try:
            out[name] = version(name)
        except Exception:  # a missing distribution is reported, not fatal
            out[name] = "unknown"
    return out


# --------------------------------------------------------------------------------------------
# Many seeds


def run_seeds(
    seeds: Sequence[int],
    config: ReplicateConfig,
    out: Path,
    backend: Backend | int = 1,
    progress=None,
) -> tuple[list[dict], list[int]]:
    """Run the seeds not yet in `out/runs/` on `backend` (a number: local workers); returns
    (all runs in seed order, seeds resumed)."""
    if isinstance(backend, int):
        backend = Backend("local", backend)
    runs_dir = out / "runs"
    done, redone = finished_seeds(seeds, _fingerprint(config), out)
    for line in redone:
        print(line, file=sys.stderr)
    resumed = sorted(done)
    todo = [s for s in seeds if s not in done]
    if progress is not None:
        progress.update(len(resumed) * len(config.tables) * config.trials)
    tasks = {s: (s, config, out) for s in todo}
    with closing(run_tasks(replicate_seed, tasks, backend)) as outcomes:
        for outcome in outcomes:
            run = outcome.result()  # a seed that raises stops the run: it is a bug, not noise
            done[outcome.key] = run
            write_json_atomic(
                runs_dir / f"seed_{outcome.key}.json",
                seed_record(outcome.key, _fingerprint(config), run),
            )
            if progress is not None:
                progress.update(len(config.tables) * config.trials)
            interrupts.check()  # a Ctrl-C Python dropped: stop with this seed on disk
    return [done[s] for s in seeds], resumed


def _fingerprint(config: ReplicateConfig) -> dict:
    d = dataclasses.asdict(config)
    d.pop("rerun")
    return json.loads(json.dumps(d))


def write_outputs(
    out: Path, runs: list[dict], config: ReplicateConfig, seeds: Sequence[int]
) -> dict:
    """results.json, tables.md and the pictures, from the runs."""
    results: dict[str, Any] = {
        "config": {**_fingerprint(config), "seeds": list(seeds)},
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
            key: [e["end"] for r in runs for e in r["tables"][table].get(key, {}).get("runs", [])]
            for key in ("before", "after")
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
    try:
        from experiments.plots import plot_paths, plot_table
    except ImportError:  # pictures need matplotlib (a dependency); say so, keep the numbers
        print("pictures skipped: experiments.plots unavailable", file=sys.stderr)
        return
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
    from experiments.anatomy_plots import generalisation_series, plot_ends, plot_generalisation

    bars = [(f"trial {k + 1}", c) for k, c in enumerate(summary.get("ends", []))]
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


# --------------------------------------------------------------------------------------------
# The command


# What replicate writes into its folder, and --overwrite clears.
OUTPUTS = ("runs", "rerun", "results.json", "tables.md", "table_*.png", "paths_*.png")


def _seed_list(args: argparse.Namespace) -> list[int]:
    if args.seed_list is not None:
        expected = f"distinct integers 0..{MAX_SEED} separated by commas, like 0,1,2"
        try:
            seeds = [int(s) for s in args.seed_list.split(",") if s.strip()]
        except ValueError:
            raise ValueError(f"--seed-list: expected {expected}, got {args.seed_list!r}") from None
        if (
            not seeds
            or len(set(seeds)) != len(seeds)
            or not 0 <= min(seeds) <= max(seeds) <= MAX_SEED
        ):
            raise ValueError(f"--seed-list: expected {expected}, got {args.seed_list!r}")
        return seeds
    if not 1 <= args.seeds <= MAX_SEED + 1:
        raise ValueError(
            f"--seeds: expected an integer from 1 to {MAX_SEED + 1} (seeds 0..N-1), "
            f"got {args.seeds}"
        )
    return list(range(args.seeds))


def _tables(text: str) -> tuple[str, ...]:
    tables = tuple(t.strip() for t in text.split(",") if t.strip())
    twice = sorted({t for t in tables if tables.count(t) > 1})
    if twice:
        raise ValueError(f"--tables: table {', '.join(twice)} given twice in {text!r}")
    if not tables or any(t not in TABLES for t in tables):
        raise ValueError(
            f"--tables: expected some of {', '.join(sorted(TABLES))} like 1,3, got {text!r}"
        )
    return tables


def add_parser(commands: argparse._SubParsersAction) -> None:
    from experiments.backends import add_arguments as add_backend_arguments

    p = commands.add_parser(
        "replicate",
        help="replicate the paper's Tables 1-3 over many seeds (the main job)",
        description="Per seed: record demonstrations, learn, refine over the trials with the "
        "simulated user, evaluate from fresh starts; then tables beside the paper's, plots and "
        "rerun recordings. A rerun with the same --out and settings resumes: finished seeds "
        "are kept (other settings are refused; one run at a time holds a folder).",
    )
    p.add_argument(
        "--out", default="outputs/replication", help="output folder (default outputs/replication)"
    )
    group = p.add_mutually_exclusive_group()
    # 30 seeds finish in about 3 minutes on 2 cores (a seed: about 9 s of one core).
    group.add_argument("--seeds", type=int, default=30, help="seeds 0..N-1 (default 30)")
    group.add_argument("--seed-list", default=None, help="explicit seeds, e.g. 0,1,5")
    p.add_argument("--tables", default="1,2,3", help="which tables, e.g. 1,3 (default 1,2,3)")
    p.add_argument(
        "--trials", type=int, default=4, help="refinement trials per table (default 4, the paper's)"
    )
    p.add_argument(
        "--after-starts",
        type=int,
        default=20,
        help="fresh starts to evaluate the refined skill (default 20)",
    )
    add_backend_arguments(p)
    p.add_argument("--no-rerun", action="store_true", help="write no rerun recordings")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's results and recordings first (needed to change the settings "
        "of a folder; otherwise a run resumes only its own settings)",
    )
    p.add_argument(
        "--user-actions",
        action="store_true",
        help="new units take the simulated user's action instead of the nearest unit's "
        "(the paper's other option; report it apart, e.g. with its own --out)",
    )


def run(args: argparse.Namespace) -> int:
    from experiments.backends import from_args as backend_from_args
    from experiments.outfolder import check_folder, claim

    seeds = _seed_list(args)
    tables = _tables(args.tables)
    backend = backend_from_args(args)
    config = ReplicateConfig(
        tables=tables,
        trials=args.trials,
        after_starts=args.after_starts,
        user_actions=args.user_actions,
        rerun=not args.no_rerun,
    )
    out = check_folder(args.out)
    found = found_settings(out) if out.is_dir() else None
    with claim(out, "replicate", _fingerprint(config), args.overwrite, OUTPUTS, found):
        return _replicate(out, seeds, config, backend)


def _replicate(out: Path, seeds: list[int], config: ReplicateConfig, backend: Backend) -> int:
    from tqdm import tqdm

    total = len(seeds) * len(config.tables) * config.trials
    print(
        f"replicating tables {', '.join(config.tables)} over {len(seeds)} seeds on "
        f"{backend.describe()} into {out}"
    )
    progress = tqdm(total=total, desc="seeds x tables x trials", unit="trial")
    try:
        runs, resumed = run_seeds(seeds, config, out, backend, progress)
    except KeyboardInterrupt:
        progress.close()
        kept = len(finished_seeds(seeds, _fingerprint(config), out)[0])
        print(
            f"interrupted: {kept} finished seed(s) of these settings kept in {out / 'runs'}; "
            "the same command resumes",
            file=sys.stderr,
        )
        return 130
    except OtherSettingsError as e:
        progress.close()
        raise ValueError(
            f"--out: {e}; give another --out, or --overwrite to clear its results and "
            "recordings first"
        ) from None
    progress.close()
    if resumed:
        print(f"resumed: seeds {resumed} were already finished in {out / 'runs'}, not redone")
    write_outputs(out, runs, config, seeds)
    print((out / "tables.md").read_text())
    print(f"wrote {out / 'results.json'}, {out / 'tables.md'} and the pictures")
    return 0
