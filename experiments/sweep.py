"""`priamos sweep`: the replication over a grid of settings and seeds, locally or on Ray.

A spec (TOML) names a base configuration, axes (values per setting) and seeds. Each point of the
axes' product is a `ReplicateConfig`; each (point, seed) is one task, the very function
`priamos replicate` runs per seed (`replicate_seed`), so a point with the replication's settings
gives the replication's numbers. Tasks run in local worker processes (as `replicate` does) or as
Ray tasks, retried a bounded number of times; a task that still fails is written down as failed.

Every finished task is one JSON line appended to `DIR/sweep.jsonl` as it arrives, so an
interrupted sweep resumes without redoing what finished; at the end `DIR/sweep.parquet` holds one
row per point x seed x table x trial with every setting as a column, and `DIR/sweep.md` the
success after the trials and the insertions per trial, per axis value, with intervals.

    seeds = 5                     # or a list: seeds = [0, 3, 7]
    [base]
    tables = ["1"]
    trials = 4
    [axes]
    "refine.r_min" = [0.3, 0.5, 0.7]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import re
import sys
import time
import tomllib
import types
import typing
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.replicate import (
    MAX_SEED,
    TABLES,
    ReplicateConfig,
    mean_interval,
    replicate_seed,
    wilson,
)

_INSTALL_RAY = "pip install -e '.[ray]' -c requirements/constraints.txt"
# Set per seed by the replication itself (the seed, and `user_actions`): not sweepable.
_FIXED = {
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


def _fields(cls: type, prefix: str = "") -> dict[str, Any]:
    """Every settable dotted name of a config dataclass and its type, nested ones flattened."""
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        name, kind = prefix + f.name, hints[f.name]
        if dataclasses.is_dataclass(kind):
            out.update(_fields(kind, name + "."))
        else:
            out[name] = kind
    return out


SETTINGS: dict[str, Any] = {
    k: v for k, v in _fields(ReplicateConfig).items() if k not in _FIXED and k != "rerun"
}


def _describe(kind: Any) -> str:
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
        return "a list"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(kind) if a is not type(None))
    return str(kind)


def _coerce(name: str, kind: Any, value: Any) -> Any:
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
                return _coerce(name, option, value)
            except TypeError:
                continue
        raise TypeError(f"expected {_describe(kind)}, got {value!r}")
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
            raise TypeError(f"expected a list of {_describe(item)}s, got {value!r}")
        if len(args) > 1 and args[-1] is not Ellipsis and len(value) != len(args):
            raise TypeError(f"expected a list of {len(args)} values, got {value!r}")
        return tuple(_coerce(name, item, v) if item is not Any else v for v in value)
    raise TypeError(f"cannot be set from a spec (type {kind})")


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
            if name in _FIXED:
                raise SpecError(f"{where_}: {name} cannot be swept: {_FIXED[name]}")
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
                    base[name] = _coerce(name, kind, value)
                else:
                    if not isinstance(value, list) or not value:
                        raise TypeError(f"expected a non-empty list of values, got {value!r}")
                    axes[name] = [_coerce(name, kind, v) for v in value]
            except TypeError as e:
                raise SpecError(f"{where_}: {name}: {e}") from None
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
    return _apply(ReplicateConfig(), settings)


def _apply(obj: Any, settings: dict[str, Any]) -> Any:
    direct: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for name, value in settings.items():
        head, _, rest = name.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            direct[name] = value
    for head, sub in nested.items():
        direct[head] = _apply(getattr(obj, head), sub)
    return dataclasses.replace(obj, **direct)


def load_spec(path: str | Path) -> Spec:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SpecError(f"{path}: cannot read the spec: {e.strerror}") from None
    return parse_spec(text, str(path))


# --------------------------------------------------------------------------------------------
# One task


def fingerprint(config: ReplicateConfig) -> dict:
    """Every setting of a point but rerun: two tasks with equal fingerprints compute the same."""
    d = dataclasses.asdict(config)
    d.pop("rerun")
    return json.loads(json.dumps(d))


def task_key(config: ReplicateConfig, seed: int) -> str:
    return json.dumps({"config": fingerprint(config), "seed": int(seed)}, sort_keys=True)


def run_task(seed: int, config: ReplicateConfig, out: str | None = None) -> dict:
    """One (point, seed): the replication's seed function, without the pose traces."""
    start = time.perf_counter()
    result = replicate_seed(seed, config, out)
    for table in result["tables"].values():
        table.pop("paths", None)  # results, not recordings, travel back
    return {"run": result, "seconds": time.perf_counter() - start}


# --------------------------------------------------------------------------------------------
# The incremental results


class Journal:
    """`sweep.jsonl`: one JSON line per finished task, appended whole and fsynced."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def read(self, problems: list[str] | None = None) -> list[dict]:
        """Every whole entry; a line that is not one (a torn last line from a kill mid-write,
        or an edit) is skipped, and said in `problems` when given."""
        if not self.path.exists():
            return []
        entries = []
        for number, line in enumerate(self.path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                why = "not a whole JSON line"
            else:
                why = _why_not_entry(entry)
                if not why:
                    entries.append(entry)
                    continue
            if problems is not None:
                problems.append(f"{self.path} line {number} ignored (its task is redone): {why}")
        return entries

    def finished(self, problems: list[str] | None = None) -> dict[str, dict]:
        """Task key -> its entry, for tasks that succeeded (failed ones are redone)."""
        return {e["key"]: e for e in self.read(problems) if e["status"] == "ok"}

    def append(self, entry: dict) -> None:
        line = json.dumps(entry, sort_keys=True).encode() + b"\n"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            size = os.fstat(fd).st_size
            if size:  # a torn last line must not swallow this one
                with open(self.path, "rb") as f:
                    f.seek(size - 1)
                    if f.read(1) != b"\n":
                        line = b"\n" + line
            os.write(fd, line)  # one write of the whole line with O_APPEND
            os.fsync(fd)
        finally:
            os.close(fd)


def _why_not_entry(entry: Any) -> str:
    """Why a journal line is not a task's entry ("" when it is one)."""
    if not isinstance(entry, dict):
        return f"expected a JSON object, found {type(entry).__name__}"
    if not isinstance(entry.get("key"), str) or entry.get("status") not in ("ok", "failed"):
        return "no task key and status"
    if entry["status"] == "ok":
        run = entry.get("run")
        tables = run.get("tables") if isinstance(run, dict) else None
        if not isinstance(tables, dict) or not all(
            isinstance(t, dict) and isinstance(t.get("trials"), list) and "after" in t
            for t in tables.values()
        ):
            return 'an "ok" entry without its run'
    return ""


def _entry(point: Point, seed: int, status: str, **extra: Any) -> dict:
    return {
        "key": task_key(point.config, seed),
        "point": point.index,
        "settings": point.settings,
        "seed": int(seed),
        "status": status,
        **extra,
    }


# --------------------------------------------------------------------------------------------
# Backends: each calls `done(point, seed, entry_fields)` as tasks finish


Task = tuple[Point, int]
Done = Callable[[Point, int, dict], None]


def run_local(tasks: Sequence[Task], workers: int, done: Done, out: str | None = None) -> None:
    """Tasks in spawn-context worker processes (as `replicate`), or inline for one worker."""
    if workers <= 1:
        for point, seed in tasks:
            try:
                done(point, seed, {"status": "ok", **run_task(seed, point.config, out)})
            except Exception as e:
                done(point, seed, _failure(e, attempts=1))
        return
    from experiments.pool import run_pool

    def finished(index: int, future) -> None:
        point, seed = tasks[index]  # points hold dicts: jobs are keyed by their index
        try:
            done(point, seed, {"status": "ok", **future.result()})
        except Exception as e:
            done(point, seed, _failure(e, attempts=1))

    jobs = {k: (seed, point.config, out) for k, (point, seed) in enumerate(tasks)}
    run_pool(run_task, jobs, workers, finished)


def _failure(error: BaseException, attempts: int) -> dict:
    text = str(error).strip().splitlines()
    last = text[-1] if text else ""
    return {
        "status": "failed",
        "error": f"{type(error).__name__}: {last}"[:2000],
        "attempts": attempts,
    }


def import_ray():
    try:
        import ray
    except ImportError:
        raise SystemExit(
            f"priamos sweep: --backend ray needs Ray, an optional extra: {_INSTALL_RAY}"
        ) from None
    return ray


def run_ray(
    tasks: Sequence[Task],
    done: Done,
    address: str | None = None,
    workers: int | None = None,
    max_retries: int = 2,
    function: Callable[..., dict] = run_task,
    out: str | None = None,
) -> None:
    """Tasks as Ray tasks on the cluster at `address`, or on a local Ray started for the run.

    A task that raises, or whose worker or node dies, is retried up to `max_retries` times;
    after that it is reported through `done` as failed, never dropped.
    """
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    pending: dict = {}
    try:
        remote = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=True)(function)
        pending = {remote.remote(seed, point.config, out): (point, seed) for point, seed in tasks}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                point, seed = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as e:  # RayTaskError wraps the task's own error
                    cause = getattr(e, "cause", None) or e
                    done(point, seed, _failure(cause, attempts=max_retries + 1))
                else:
                    done(point, seed, {"status": "ok", **result})
    except BaseException:
        for ref in pending:  # tasks in flight are redone on resume
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


# --------------------------------------------------------------------------------------------
# Running a spec


def sweep(
    spec: Spec,
    out: Path,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    max_retries: int = 2,
    progress: Callable[[dict], None] | None = None,
) -> tuple[list[dict], int]:
    """Run the tasks not yet in `out/sweep.jsonl`; returns (the entries of this spec, resumed)."""
    journal = Journal(out / "sweep.jsonl")
    problems: list[str] = []
    finished = journal.finished(problems)
    for line in problems:
        print(line, file=sys.stderr)
    tasks = [(p, s) for p in spec.points for s in spec.seeds]
    todo = [(p, s) for p, s in tasks if task_key(p.config, s) not in finished]
    resumed = len(tasks) - len(todo)
    record_out = str(out) if any(p.config.rerun for p in spec.points) else None

    def done(point: Point, seed: int, fields: dict) -> None:
        entry = _entry(point, seed, **fields)
        journal.append(entry)
        if progress is not None:
            progress(entry)

    if todo and backend == "local":
        run_local(todo, workers, done, record_out)
    elif todo and backend == "ray":
        run_ray(todo, done, address, workers, max_retries, out=record_out)
    elif backend not in ("local", "ray"):
        raise ValueError(f"--backend: expected local or ray, got {backend!r}")
    latest = {e["key"]: e for e in journal.read() if "key" in e}
    return [latest[task_key(p.config, s)] for p, s in tasks], resumed


def rows(spec: Spec, entries: Sequence[dict]) -> list[dict]:
    """One row per point x seed x table x trial, every setting a column (failed tasks too)."""
    by_key = {e["key"]: e for e in entries}
    out = []
    for point in spec.points:
        columns = {
            name: (list(v) if isinstance(v, tuple) else v)
            for name, v in _flat_settings(point.config).items()
        }
        for seed in spec.seeds:
            entry = by_key[task_key(point.config, seed)]
            for table in point.config.tables:
                for k in range(point.config.trials):
                    row = {"point": point.index, "seed": int(seed), **columns}
                    row |= {"table": table, "trial": k + 1, "status": entry["status"]}
                    if entry["status"] == "ok":
                        t = entry["run"]["tables"][table]
                        row |= t["trials"][k]
                        row |= {
                            "after_success": t["after"]["success"],
                            "after_starts": t["after"]["starts"],
                        }
                        row["error"] = None
                    else:
                        row["error"] = entry.get("error")
                    out.append(row)
    return out


def _flat_settings(config: ReplicateConfig) -> dict[str, Any]:
    def walk(obj: Any, prefix: str) -> Iterable[tuple[str, Any]]:
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                yield from walk(v, prefix + f.name + ".")
            elif prefix + f.name not in _FIXED:
                yield prefix + f.name, v

    return dict(walk(config, ""))


def write_parquet(path: Path, table_rows: list[dict]) -> bool:
    """`sweep.parquet` from the rows; False when pyarrow (rerun-sdk's dependency) is missing."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    for row in table_rows:  # a column of lists and None: make the tables a string column
        if "tables" in row:
            row["tables"] = ",".join(row["tables"])
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(pa.Table.from_pylist(table_rows), tmp)
    os.replace(tmp, path)
    return True


def _runs_at(
    spec: Spec, by_key: dict[str, dict], axis: str, value: Any, table: str
) -> tuple[list[dict], int]:
    """The finished runs of `table` at points where `axis` has `value`, and the failed count."""
    runs, failed = [], 0
    for p in spec.points:
        if axis in p.settings and p.settings[axis] != value:
            continue
        if table not in p.config.tables:
            continue
        for seed in spec.seeds:
            e = by_key[task_key(p.config, seed)]
            if e["status"] == "ok":
                runs.append(e["run"]["tables"][table])
            else:
                failed += 1
    return runs, failed


def plot(out: Path, spec: Spec, entries: Sequence[dict]) -> list[Path]:
    """One picture per axis: success after the trials per value (Wilson 95%) and C_S insertions
    per trial (mean with Student-t 95% bars), one line per table."""
    from matplotlib.figure import Figure

    by_key = {e["key"]: e for e in entries}
    axes = spec.axes or {"(base)": [None]}
    trials = max(p.config.trials for p in spec.points)
    tables = sorted({t for p in spec.points for t in p.config.tables})
    written = []
    for n, (axis, values) in enumerate(axes.items()):
        fig = Figure(figsize=(10, 4), layout="constrained")
        left, right = fig.subplots(1, 2)
        labels = ["all" if v is None else _show(v) for v in values]
        x = np.arange(len(values))
        for j, table in enumerate(tables):
            rates, lo, hi = [], [], []
            for value in values:
                runs, _ = _runs_at(spec, by_key, axis, value, table)
                w = wilson(
                    sum(r["after"]["success"] for r in runs),
                    sum(r["after"]["starts"] for r in runs),
                )
                rates.append(w["rate"])
                lo.append(w["rate"] - w["lo"])
                hi.append(w["hi"] - w["rate"])
            offset = (j - (len(tables) - 1) / 2) * 0.1
            left.errorbar(
                x + offset, rates, yerr=[lo, hi], fmt="o", capsize=4, label=f"Table {table}"
            )
            for value, label in zip(values, labels, strict=True):
                runs, _ = _runs_at(spec, by_key, axis, value, table)
                means, errs = [], []
                for k in range(trials):
                    got = [r["trials"][k]["C_S"] for r in runs if k < len(r["trials"])]
                    m = mean_interval(got) if got else {"mean": np.nan, "hi": np.nan}
                    means.append(m["mean"])
                    errs.append(m["hi"] - m["mean"])
                right.errorbar(
                    np.arange(1, trials + 1),
                    means,
                    yerr=errs,
                    marker="o",
                    capsize=3,
                    label=f"T{table}, {axis} = {label}",
                )
        left.set_xticks(x, labels)
        left.set_xlabel(axis)
        left.set_ylabel("success after the trials (fresh starts)")
        left.set_ylim(-0.05, 1.05)
        left.legend()
        right.set_xlabel("trial")
        right.set_ylabel("units inserted into C_S")
        right.set_xticks(np.arange(1, trials + 1))
        right.legend(fontsize="small")
        fig.suptitle(f"Sweep over {axis} ({len(spec.seeds)} seeds per point)")
        path = out / f"sweep_{n}.png"
        fig.savefig(path, dpi=100)
        written.append(path)
    return written


def report(spec: Spec, entries: Sequence[dict]) -> str:
    """sweep.md: per axis value and table, success after the trials and insertions per trial."""
    by_key = {e["key"]: e for e in entries}
    axes = spec.axes or {"(base)": [None]}
    trials = max(p.config.trials for p in spec.points)
    lines = [
        "# Sweep",
        "",
        f"{len(spec.points)} point(s) x {len(spec.seeds)} seed(s); base: "
        + (", ".join(f"{k} = {v!r}" for k, v in spec.base.items()) or "the replication's"),
        "",
        "Success: the refined skill from fresh starts after the trials, exploration off "
        "(Wilson 95% interval over all starts). C_S insertions per trial: mean over the "
        "points' seeds with a Student-t 95% interval.",
    ]
    tables = sorted({t for p in spec.points for t in p.config.tables})
    for axis, values in axes.items():
        for table in tables:
            lines += ["", f"## {axis}, Table {table} (`{TABLES[table][1]}`)", ""]
            head = f"| {axis} | tasks | failed | success after the trials | "
            head += " | ".join(f"C_S trial {k + 1}" for k in range(trials)) + " |"
            lines += [head, "|---|---|---|---|" + "---|" * trials]
            for value in values:
                runs, failed = _runs_at(spec, by_key, axis, value, table)
                label = "all" if value is None else _show(value)
                if not runs:
                    lines.append(f"| {label} | {failed} | {failed} | - |" + " - |" * trials)
                    continue
                w = wilson(
                    sum(r["after"]["success"] for r in runs),
                    sum(r["after"]["starts"] for r in runs),
                )
                cells = []
                for k in range(trials):
                    got = [r["trials"][k]["C_S"] for r in runs if k < len(r["trials"])]
                    if got:
                        m = mean_interval(got)
                        cells.append(f"{m['mean']:.1f} [{max(0.0, m['lo']):.1f}, {m['hi']:.1f}]")
                    else:
                        cells.append("-")
                lines.append(
                    f"| {label} | {len(runs) + failed} | {failed} | "
                    f"{w['rate']:.2f} [{w['lo']:.2f}, {w['hi']:.2f}] | " + " | ".join(cells) + " |"
                )
    failed = [e for e in entries if e["status"] != "ok"]
    if failed:
        lines += ["", "## Failed tasks (after their retries)", ""]
        for e in failed:
            lines.append(
                f"- point {e['point']} {e['settings']}, seed {e['seed']}: {e.get('error')} "
                f"({e.get('attempts')} attempt(s))"
            )
    return "\n".join(lines) + "\n"


def _show(value: Any) -> str:
    return ", ".join(map(str, value)) if isinstance(value, tuple) else str(value)


def write_outputs(out: Path, spec: Spec, entries: Sequence[dict]) -> list[str]:
    """sweep.parquet (when pyarrow imports) and sweep.md; returns the files written."""
    written = []
    if write_parquet(out / "sweep.parquet", rows(spec, entries)):
        written.append(str(out / "sweep.parquet"))
    else:
        print("sweep.parquet skipped: pyarrow is not importable", file=sys.stderr)
    (out / "sweep.md").write_text(report(spec, entries))
    written.append(str(out / "sweep.md"))
    written += [str(p) for p in plot(out, spec, entries)]
    return written


# --------------------------------------------------------------------------------------------
# The command


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "sweep",
        help="the replication over a grid of settings and seeds, locally or on a Ray cluster",
        description="Runs replicate's seed function once per (point, seed) of a TOML spec "
        "([base] settings, [axes] values per setting, seeds). Results are appended to "
        "DIR/sweep.jsonl as tasks finish (a rerun resumes); then DIR/sweep.parquet and "
        "DIR/sweep.md. Settings are dotted names: trials, tables, after_starts, user_actions, "
        "learn.min_valid, learn.delta_R, refine.r_min, refine.eta0, ...",
    )
    p.add_argument("spec", help="sweep spec, a TOML file")
    p.add_argument("--out", default="outputs/sweep", help="output folder (default outputs/sweep)")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local worker processes (default) or Ray tasks (" + _INSTALL_RAY + ")",
    )
    p.add_argument(
        "--address", default=None, help="Ray cluster address; none: a local Ray for the run"
    )
    p.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="worker processes (default: cores)"
    )
    p.add_argument(
        "--max-retries", type=int, default=2, help="Ray: retries of a failing task (default 2)"
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's sweep first (needed to sweep another spec into a folder)",
    )


OUTPUTS = ("sweep.jsonl", "sweep.parquet", "sweep.md", "sweep_*.png", "rerun")  # --overwrite


def spec_settings(spec: Spec) -> dict[str, Any]:
    """What a folder's sweep is of: the spec's base and axes (more seeds extend it)."""
    return json.loads(json.dumps({"base": spec.base, "axes": spec.axes}))


def run(args: argparse.Namespace) -> int:
    spec = load_spec(args.spec)
    if args.workers < 1:
        raise ValueError(f"--workers: expected an integer >= 1, got {args.workers}")
    if args.max_retries < 0:
        raise ValueError(f"--max-retries: expected an integer >= 0, got {args.max_retries}")
    if args.backend == "ray":
        import_ray()  # before any work: say how to install it
    elif args.address is not None:
        raise ValueError(
            f"--address: {args.address!r} names a Ray cluster, but --backend is local; "
            "add --backend ray, or drop --address"
        )
    from experiments.outfolder import check_folder, claim

    out = check_folder(args.out)
    with claim(out, "sweep", spec_settings(spec), args.overwrite, OUTPUTS):
        return _sweep(args, spec, out)


def _sweep(args: argparse.Namespace, spec: Spec, out: Path) -> int:
    total = len(spec.points) * len(spec.seeds)
    print(
        f"sweeping {len(spec.points)} point(s) x {len(spec.seeds)} seed(s) = {total} task(s) "
        f"on {args.backend} into {out}"
    )
    from tqdm import tqdm

    bar = tqdm(total=total, desc="tasks", unit="task")
    start = time.perf_counter()
    try:
        entries, resumed = sweep(
            spec,
            out,
            args.backend,
            min(args.workers, max(total, 1)),
            args.address,
            args.max_retries,
            progress=lambda entry: bar.update(1),
        )
    except KeyboardInterrupt:
        bar.close()
        kept = len(Journal(out / "sweep.jsonl").finished())
        print(
            f"interrupted: {kept} finished task(s) kept in {out / 'sweep.jsonl'}; the same "
            "command resumes",
            file=sys.stderr,
        )
        return 130
    bar.update(resumed)
    bar.close()
    seconds = time.perf_counter() - start
    if resumed:
        print(f"resumed: {resumed} task(s) were already finished in {out / 'sweep.jsonl'}")
    written = write_outputs(out, spec, entries)
    print((out / "sweep.md").read_text())
    failed = sum(e["status"] != "ok" for e in entries)
    print(f"wrote {', '.join(written)} in {seconds:.1f} s; {failed} task(s) failed")
    return 1 if failed else 0
