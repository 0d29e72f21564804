"""Demonstration files: HDF5 in robomimic's layout, checksummed and written atomically.

Layout (format version 1)::

    /                         attrs: sha256 (content digest, see below)
    data/                     attrs: format_version, task, seed, sample_period, total,
                                     num_episodes, env_kwargs (JSON), extra_attrs (JSON),
                                     env_args (JSON, robomimic's), sensor_positions (24, 3),
                                     sensor_directions (24, 3)
    data/demo_<i>/            attrs: num_samples, success, operator_sensors (int64 array)
    data/demo_<i>/obs/sonar           (T, 24) float64, metres
    data/demo_<i>/next_obs/sonar      (T, 24) float64, the reading after each action
    data/demo_<i>/actions             (T, 3)  float64, (Dx m, Dy m, Dalpha rad), body frame
    data/demo_<i>/rewards             (T,)    float64
    data/demo_<i>/dones               (T,)    bool
    data/demo_<i>/timestamps          (T,)    float64, seconds, stepping by sample_period
    data/demo_<i>/privileged/pose     (T, 3)  float64, (x m, y m, yaw rad), world frame

The true pose lives under ``privileged/``, outside ``obs/``, so that a learner that feeds every
observation key to a network (as robomimic does) cannot use it by accident. ``data`` holds only
``demo_<i>`` groups, again as robomimic expects; the sensor layout is therefore stored as
attributes. Every dataset is chunked with HDF5's fletcher32 filter; the file is written with
the v110 format, whose metadata blocks carry their own checksums. Attributes are not covered by
fletcher32, so ``/`` carries a SHA-256 over a canonical serialisation of every group, dataset
and attribute, which ``load`` recomputes.

robomimic (version 0.3's documentation: "Dataset Structure" and `env_utils`) reads a dataset
through ``data.attrs["env_args"]``, a JSON string with ``env_name``, ``type`` (its `EnvType`;
2 is a Gym environment) and ``env_kwargs``; ``data.attrs["total"]``; per demonstration the
``num_samples`` attribute and ``obs/``, ``next_obs/``, ``actions``, ``rewards`` and ``dones``.
``env_name`` is our Gymnasium ID (`priamos_mj.gym`). robomimic's optional ``states`` (flattened
MuJoCo states, for playback) is not written: the true pose is under ``privileged/``. Files
written before ``env_args`` and ``next_obs`` were added are still read.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from priamos_mj.sonar import MAX_RANGE, MIN_VALID, NUM_SENSORS, valid

FORMAT_VERSION = 1

_DIGEST_ATTR = "sha256"
_DIGEST_SALT = b"priamos-demo-digest-v1\0"
_LIBVER = ("v110", "latest")
_DEMO_RE = re.compile(r"^demo_(0|[1-9][0-9]*)$")
# robomimic's environment type of a Gym environment (robomimic.envs.env_base.EnvType.GYM_TYPE).
ROBOMIMIC_GYM_TYPE = 2
# A temporary file of an unfinished atomic write: ".<name>.<random>.tmp". Never data.
_TEMP_RE = re.compile(r"^\..+\.tmp$")
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_EPISODE_DATASETS = {
    "obs/sonar": (NUM_SENSORS,),
    "actions": (3,),
    "rewards": (),
    "dones": (),
    "timestamps": (),
    "privileged/pose": (3,),
}


class DemoFileError(ValueError):
    """A demonstration file is missing, truncated, corrupt, or of an unsupported version."""


def _float_array(name: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return `value` as a fresh float64 array of `shape` (None: any length), finite."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a float array of shape {_fmt(shape)}: {exc}") from None
    _check_shape(name, arr, shape)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name}: expected finite values; element {tuple(bad)} is {arr[tuple(bad)]}"
        )
    return arr


def _fmt(shape: tuple[int | None, ...]) -> str:
    return (
        "("
        + ", ".join("T" if s is None else str(s) for s in shape)
        + ("," if len(shape) == 1 else "")
        + ")"
    )


def _check_shape(name: str, arr: np.ndarray, shape: tuple[int | None, ...]) -> None:
    ok = arr.ndim == len(shape) and all(
        e is None or e == s for e, s in zip(shape, arr.shape, strict=True)
    )
    if not ok:
        raise ValueError(f"{name}: expected shape {_fmt(shape)}, got {arr.shape}")


def _sensor_list(name: str, value: Any) -> list[int]:
    """Sorted, unique sensor indices in [0, 24)."""
    try:
        items = [int(v) for v in value]
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}: expected a list of sensor indices 0..23, got {value!r}"
        ) from None
    if any(float(v) != i for v, i in zip(value, items, strict=True)):
        raise ValueError(f"{name}: expected integer sensor indices, got {value!r}")
    bad = [i for i in items if not 0 <= i < NUM_SENSORS]
    if bad:
        raise ValueError(f"{name}: sensor indices must lie in 0..{NUM_SENSORS - 1}, got {bad}")
    return sorted(set(items))


@dataclass
class Episode:
    """One demonstration: T samples, each a sonar scan and the action taken after it."""

    sonar: np.ndarray  # (T, 24) float64, metres; MAX_RANGE means no echo
    actions: np.ndarray  # (T, 3) float64: Dx [m], Dy [m], Dalpha [rad], body frame
    rewards: np.ndarray  # (T,) float64
    dones: np.ndarray  # (T,) bool
    poses: np.ndarray  # (T, 3) float64: x [m], y [m], yaw [rad]; privileged, never an observation
    timestamps: np.ndarray  # (T,) float64 seconds
    operator_sensors: list[int] = field(default_factory=list)  # ground truth, may be empty
    success: bool = False

    def __post_init__(self) -> None:
        self.sonar = _float_array("sonar", self.sonar, (None, NUM_SENSORS))
        T = self.sonar.shape[0]
        if T < 1:
            raise ValueError("sonar: expected shape (T, 24) with T >= 1, got T = 0")
        # A negative distance is a leaked rangefinder miss (-1), not a reading.
        if np.any(self.sonar < 0):
            raise ValueError(f"sonar: readings must be >= 0 metres, min is {self.sonar.min()}")
        self.actions = _float_array("actions", self.actions, (T, 3))
        self.rewards = _float_array("rewards", self.rewards, (T,))
        self.poses = _float_array("poses", self.poses, (T, 3))
        self.timestamps = _float_array("timestamps", self.timestamps, (T,))
        if T > 1 and np.any(np.diff(self.timestamps) <= 0):
            raise ValueError("timestamps: expected strictly increasing values")
        dones = np.array(self.dones)
        _check_shape("dones", dones, (T,))
        if dones.dtype != np.bool_:
            if dones.dtype.kind not in "iuf" or not np.all((dones == 0) | (dones == 1)):
                raise ValueError(
                    f"dones: expected booleans of shape ({T},), got dtype {dones.dtype}"
                )
            dones = dones.astype(np.bool_)
        self.dones = dones
        self.operator_sensors = _sensor_list("operator_sensors", self.operator_sensors)
        if not isinstance(self.success, bool | np.bool_):
            raise ValueError(f"success: expected a bool, got {self.success!r}")
        self.success = bool(self.success)

    @property
    def num_samples(self) -> int:
        """T, the number of samples."""
        return int(self.sonar.shape[0])


@dataclass
class DemoSet:
    """The content of a demonstration file."""

    path: Path
    task: str
    seed: int
    sample_period: float
    sensor_positions: np.ndarray  # (24, 3) robot frame, metres
    sensor_directions: np.ndarray  # (24, 3) robot frame, unit vectors
    env_kwargs: dict[str, Any]
    extra_attrs: dict[str, Any]
    format_version: int
    episodes: list[Episode]


# --------------------------------------------------------------------------- canonical tree
# A file is modelled as {path: (attrs, data or None)}; the same tree is hashed before writing and
# after reading, so the digest is independent of HDF5's byte layout.

_Tree = dict[str, tuple[dict[str, Any], np.ndarray | None]]


def _feed(h: Any, b: bytes) -> None:
    # Length-prefixed, so that no two different trees serialise to the same byte stream.
    h.update(len(b).to_bytes(8, "little"))
    h.update(b)


def _feed_value(h: Any, value: Any) -> None:
    if isinstance(value, str):
        _feed(h, b"str")
        _feed(h, value.encode("utf-8"))
        return
    arr = np.asarray(value)
    if arr.dtype.kind in "OSUV":
        # Never written by this module; hash its repr so that a foreign value cannot match.
        _feed(h, b"obj")
        _feed(h, repr(value).encode("utf-8"))
        return
    arr = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))
    _feed(h, b"arr")
    _feed(h, arr.dtype.str.encode())
    _feed(h, repr(arr.shape).encode())
    _feed(h, arr.tobytes())


def _digest(tree: _Tree) -> str:
    h = hashlib.sha256(_DIGEST_SALT)
    for path in sorted(tree):
        attrs, data = tree[path]
        _feed(h, b"dataset" if data is not None else b"group")
        _feed(h, path.encode("utf-8"))
        if data is not None:
            _feed_value(h, data)
        for name in sorted(attrs):
            if path == "/" and name == _DIGEST_ATTR:
                continue
            _feed(h, name.encode("utf-8"))
            _feed_value(h, attrs[name])
    return h.hexdigest()


def _read_attrs(obj: Any) -> dict[str, Any]:
    out = {}
    for key, value in obj.attrs.items():
        if isinstance(value, bytes):  # fixed-length strings come back as bytes
            value = value.decode("utf-8")
        out[key] = value
    return out


def _read_tree(f: h5py.File) -> _Tree:
    tree: _Tree = {"/": (_read_attrs(f), None)}

    def visit(name: str, obj: Any) -> None:
        if isinstance(obj, h5py.Dataset):
            tree[name] = (_read_attrs(obj), obj[()])  # reading verifies fletcher32
        elif isinstance(obj, h5py.Group):
            tree[name] = (_read_attrs(obj), None)
        else:  # named datatypes and the like are never written by this module
            raise DemoFileError(f"unexpected object {name!r} of type {type(obj).__name__}")

    f.visititems(visit)
    return tree


def _write_tree(path: Path, tree: _Tree) -> None:
    with h5py.File(path, "w", libver=_LIBVER) as f:
        for name in sorted(tree):  # parents sort before their children
            attrs, data = tree[name]
            if name == "/":
                obj: Any = f
            elif data is None:
                obj = f.create_group(name)
            else:
                obj = f.create_dataset(name, data=data, chunks=True, fletcher32=True)
            for key, value in attrs.items():
                _set_attr(obj, key, value)
        _set_attr(f, _DIGEST_ATTR, _digest(tree))
        f.flush()


def _set_attr(obj: Any, key: str, value: Any) -> None:
    if isinstance(value, str):
        # Fixed-length, not h5py's default variable-length strings: those live in HDF5's global
        # heap, which has no checksum, and a flipped byte in it can send the HDF5 library into an
        # endless loop. Fixed-length strings sit in the checksummed object header.
        raw = value.encode("utf-8")
        obj.attrs.create(key, np.bytes_(raw), dtype=h5py.string_dtype("utf-8", max(1, len(raw))))
    else:
        obj.attrs[key] = value


# --------------------------------------------------------------------------- writing


def _check_timestamps(where: str, timestamps: np.ndarray, sample_period: float) -> None:
    steps = np.diff(timestamps)
    bad = np.flatnonzero(~np.isclose(steps, sample_period, rtol=1e-6, atol=1e-9))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{where}: timestamps must step by the sample period {sample_period} s; "
            f"step {i} -> {i + 1} is {steps[i]} s"
        )


def _json_attr(name: str, value: Mapping[str, Any] | None) -> str:
    if value is None:
        return "{}"
    if not isinstance(value, Mapping):
        raise ValueError(f"{name}: expected a mapping, got {type(value).__name__}")
    try:
        return json.dumps(dict(value), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected JSON-serialisable values: {exc}") from None


class DemoWriter:
    """Write episodes to an HDF5 demonstration file, each one durable as soon as it is added.

    Every `add` rewrites the whole file to a temporary file in the same folder, fsyncs it and
    `os.replace`s it over `path`, so the file on disk is always complete: a recording killed
    mid-way keeps every finished episode. Demonstration sets are small (tens of episodes of
    tens of samples), so the quadratic cost of rewriting is negligible.

    With `overwrite` over an existing file, the old file stays whole until the new recording
    is complete: episodes go to a hidden staging file beside it, which `close` moves over
    `path`; leaving the `with` block by an exception (Ctrl-C included) discards the staging
    file and keeps the old one. Temporary names carry the writer's process id
    (`.<name>.<pid>.<random>.tmp`), so that a later run can tell a dead writer's leftovers
    from a live one's.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        task: str,
        seed: int,
        sample_period: float,
        sensor_positions: Any,
        sensor_directions: Any,
        overwrite: bool = False,
        env_kwargs: Mapping[str, Any] | None = None,
        extra_attrs: Mapping[str, Any] | None = None,
    ) -> None:
        self.path = Path(path)
        if not isinstance(task, str) or not task:
            raise ValueError(f"task: expected a non-empty task name, got {task!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise ValueError(f"seed: expected an int, got {seed!r}")
        if not (isinstance(sample_period, int | float) and math.isfinite(sample_period)):
            raise ValueError(
                f"sample_period: expected a positive number of seconds, got {sample_period!r}"
            )
        if sample_period <= 0:
            raise ValueError(
                f"sample_period: expected a positive number of seconds, got {sample_period!r}"
            )
        positions = _float_array("sensor_positions", sensor_positions, (NUM_SENSORS, 3))
        directions = _float_array("sensor_directions", sensor_directions, (NUM_SENSORS, 3))
        norms = np.linalg.norm(directions, axis=1)
        if not np.allclose(norms, 1.0, atol=1e-3):
            raise ValueError(
                "sensor_directions: expected unit vectors, norms range "
                f"{norms.min():.4g}..{norms.max():.4g}"
            )
        if self.path.exists() and not overwrite:
            raise FileExistsError(_exists_message(self.path))
        self.overwrite = overwrite
        # Replacing an existing file: stage the new one, keep the old until `close`.
        self._staging: Path | None = (
            self.path.parent / f".{self.path.name}.{os.getpid()}.staging.tmp"
            if overwrite and self.path.exists()
            else None
        )
        self._data_attrs: dict[str, Any] = {
            "format_version": np.int64(FORMAT_VERSION),
            "task": task,
            "seed": np.int64(seed),
            "sample_period": np.float64(sample_period),
            "env_kwargs": _json_attr("env_kwargs", env_kwargs),
            "env_args": robomimic_env_args(task, env_kwargs),
            "extra_attrs": _json_attr("extra_attrs", extra_attrs),
            "sensor_positions": positions,
            "sensor_directions": directions,
        }
        self.sample_period = float(sample_period)
        self.episodes: list[Episode] = []
        self._closed = False

    def __enter__(self) -> DemoWriter:
        return self

    def __exit__(self, exc_type: object, *exc_info: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()

    @property
    def target(self) -> Path:
        """Where the episodes are on disk so far: `path`, or the staging file when replacing."""
        return self.path if self._staging is None else self._staging

    def close(self) -> None:
        """Refuse further episodes; when replacing a file, move the new one over it now."""
        if self._closed:
            return
        self._closed = True
        if self._staging is not None and self.episodes:
            os.replace(self._staging, self.path)
            _fsync_dir(self.path.parent)

    def discard(self) -> None:
        """Refuse further episodes; when replacing a file, keep the old one, drop the new."""
        self._closed = True
        if self._staging is not None:
            with contextlib.suppress(OSError):
                self._staging.unlink()

    def add(self, episode: Episode) -> None:
        """Append `episode` and make the file on disk hold it before returning."""
        if self._closed:
            raise ValueError(f"{self.path}: writer is closed")
        if not isinstance(episode, Episode):
            raise TypeError(f"expected an Episode, got {type(episode).__name__}")
        _check_timestamps(f"episode {len(self.episodes)}", episode.timestamps, self.sample_period)
        # Checked again here, not only in __init__: another process may have created the file since.
        if not self.episodes and not self.overwrite and self.path.exists():
            raise FileExistsError(_exists_message(self.path))
        self._replace_file(self._tree([*self.episodes, episode]))
        self.episodes.append(episode)

    def _tree(self, episodes: Sequence[Episode]) -> _Tree:
        data_attrs = dict(self._data_attrs)
        data_attrs["num_episodes"] = np.int64(len(episodes))
        data_attrs["total"] = np.int64(sum(e.num_samples for e in episodes))  # robomimic's name
        tree: _Tree = {"/": ({}, None), "data": (data_attrs, None)}
        for i, ep in enumerate(episodes):
            g = f"data/demo_{i}"
            tree[g] = (
                {
                    "num_samples": np.int64(ep.num_samples),
                    "success": np.bool_(ep.success),
                    "operator_sensors": np.array(ep.operator_sensors, dtype=np.int64),
                },
                None,
            )
            tree[f"{g}/obs"] = ({}, None)
            tree[f"{g}/next_obs"] = ({}, None)
            tree[f"{g}/privileged"] = ({}, None)
            tree[f"{g}/obs/sonar"] = ({}, ep.sonar)
            tree[f"{g}/next_obs/sonar"] = ({}, next_observations(ep.sonar))
            tree[f"{g}/actions"] = ({}, ep.actions)
            tree[f"{g}/rewards"] = ({}, ep.rewards)
            tree[f"{g}/dones"] = ({}, ep.dones)
            tree[f"{g}/timestamps"] = ({}, ep.timestamps)
            tree[f"{g}/privileged/pose"] = ({}, ep.poses)
        return tree

    def _replace_file(self, tree: _Tree) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.{os.getpid()}.", suffix=".tmp"
        )
        os.close(fd)
        tmp = Path(tmp_name)
        try:
            # mkstemp creates the file 0600; give it the mode an ordinary new file would get.
            os.chmod(tmp, 0o666 & ~_umask())
            _write_tree(tmp, tree)
            # h5py's flush only reaches the OS cache; fsync makes the bytes durable before the
            # rename.
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, self.target)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        _fsync_dir(self.path.parent)


def _exists_message(path: Path) -> str:
    return f"{path} exists; pass --overwrite (overwrite=True in Python) to replace it"


def next_observations(obs: np.ndarray) -> np.ndarray:
    """robomimic's next_obs: the reading after each sample's action; the last one repeats."""
    return np.concatenate([obs[1:], obs[-1:]])


def robomimic_env_args(task: str, env_kwargs: Mapping[str, Any] | None = None) -> str:
    """robomimic's `env_args` attribute: JSON with env_name (our Gymnasium ID), type, env_kwargs."""
    from priamos_mj.gym import IDS

    env_name = IDS.get(task, task)
    args = {"env_name": env_name, "type": ROBOMIMIC_GYM_TYPE, "env_kwargs": {}}
    if env_kwargs is not None:
        args["env_kwargs"] = json.loads(_json_attr("env_kwargs", env_kwargs))
    return json.dumps(args, sort_keys=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    # Makes the rename itself durable; not every platform lets a folder be opened.
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# --------------------------------------------------------------------------- reading


def load(path: str | os.PathLike[str]) -> DemoSet:
    """Read a demonstration file completely, or raise DemoFileError naming it."""
    p = Path(path)
    if not p.exists():
        raise DemoFileError(f"{p}: no such demonstration file")
    if not p.is_file():
        raise DemoFileError(f"{p}: not a regular file")
    if _TEMP_RE.match(p.name):
        raise DemoFileError(
            f"{p}: a temporary file left by an interrupted write, not a demonstration file"
        )
    if p.stat().st_size == 0:
        raise DemoFileError(f"{p}: empty file (0 bytes); not a demonstration file")
    foreign = _foreign_kind(p)
    if foreign is not None:
        raise DemoFileError(
            f"{p}: not an HDF5 file ({foreign}); expected a demonstration file "
            "written by `priamos demo record` or `priamos demo teleop`"
        )
    try:
        with h5py.File(p, "r") as f:
            tree = _read_tree(f)
    except DemoFileError as exc:
        raise DemoFileError(f"{p}: corrupt file: {exc}") from None
    except Exception as exc:  # h5py raises OSError, KeyError, RuntimeError... on damaged files
        raise DemoFileError(
            f"{p}: cannot read the HDF5 file; it is truncated or corrupt "
            f"({type(exc).__name__}: {exc})"
        ) from None
    try:
        return _parse(p, tree)
    except DemoFileError:
        raise
    except Exception as exc:  # a damaged value of an unexpected type must not escape as a traceback
        raise DemoFileError(f"{p}: corrupt file ({type(exc).__name__}: {exc})") from None


def _foreign_kind(p: Path) -> str | None:
    """What `p` is if it is not an HDF5 file; None if it is one."""
    size = p.stat().st_size
    with open(p, "rb") as f:
        head = f.read(4096)
        # HDF5's signature sits at 0 or, after a user block, at 512, 1024, 2048...
        offset = 0
        while offset + 8 <= size:
            f.seek(offset)
            if f.read(8) == _HDF5_SIGNATURE:
                return None
            offset = 512 if offset == 0 else 2 * offset
    return describe_bytes(head)


def describe_bytes(head: bytes) -> str:
    """A few words on what a file starting with `head` is, for error messages."""
    if head.startswith(b"PK\x03\x04"):
        return "a zip archive, such as a torch.save checkpoint"
    if len(head) > 1 and head[0] == 0x80 and 2 <= head[1] <= 5:
        return "a Python pickle; it is never unpickled"
    if len(head) > 8 and head[8:9] == b"{" and int.from_bytes(head[:8], "little") < 10**8:
        if b"priamos-skill" in head:
            return "a skill file; skills go to `priamos apply` and `priamos refine`"
        return "a safetensors file"
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not merely a character cut at the end
            return "a binary file of an unknown kind"
    return "a text file"


def _attr(p: Path, tree: _Tree, node: str, name: str, kind: str) -> Any:
    """Attribute `name` of `node`, checked to be a scalar of `kind` (int, float, bool, str)."""
    attrs = tree[node][0]
    if name not in attrs:
        raise DemoFileError(f"{p}: missing attribute {name!r} on {node!r}")
    v = attrs[name]
    ok = {
        "str": isinstance(v, str),
        "int": isinstance(v, np.integer | int) and not isinstance(v, bool | np.bool_),
        "float": isinstance(v, np.floating | float),
        "bool": isinstance(v, np.bool_ | bool),
    }[kind]
    if not ok:
        article = "an" if kind == "int" else "a"
        raise DemoFileError(
            f"{p}: attribute {name!r} on {node!r} should be {article} {kind}, got {_plain(v)}"
        )
    return v


def _plain(value: Any) -> str:
    """`value` as a reader would write it: 3, not np.int64(3)."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def _check_robomimic(p: Path, tree: _Tree, task: str, num_episodes: int) -> None:
    """robomimic's env_args and next_obs, where present (files of before they were added lack
    them); checked like everything else, so that robomimic never reads a wrong one."""
    attrs = tree["data"][0]
    if "env_args" in attrs:
        try:
            args = json.loads(_attr(p, tree, "data", "env_args", "str"))
        except json.JSONDecodeError as exc:
            raise DemoFileError(f"{p}: attribute env_args is not valid JSON: {exc}") from None
        if not isinstance(args, dict) or not {"env_name", "type", "env_kwargs"} <= set(args):
            raise DemoFileError(
                f"{p}: attribute env_args should hold env_name, type and env_kwargs, got {args!r}"
            )
        from priamos_mj.gym import IDS

        if args["env_name"] != IDS.get(task, task):
            raise DemoFileError(
                f"{p}: env_args names {args['env_name']!r}, but the file's task is {task!r}"
            )
    for i in range(num_episodes):
        key = f"data/demo_{i}/next_obs/sonar"
        if key not in tree:
            continue
        sonar = tree[f"data/demo_{i}/obs/sonar"][1]
        nxt = tree[key][1]
        if nxt is None or sonar is None or not np.array_equal(nxt, next_observations(sonar)):
            raise DemoFileError(f"{p}: dataset {key!r} does not follow obs/sonar by one sample")


def _parse(p: Path, tree: _Tree) -> DemoSet:
    if "data" not in tree or tree["data"][1] is not None:
        raise DemoFileError(f"{p}: missing group 'data'; not a demonstration file")
    # The version decides how to read everything else, so it is checked first.
    version = int(_attr(p, tree, "data", "format_version", "int"))
    if version > FORMAT_VERSION:
        raise DemoFileError(
            f"{p}: written by a newer version (format_version {version}; this one reads up to "
            f"{FORMAT_VERSION}); upgrade priamos to read it"
        )
    if version < 1:
        raise DemoFileError(f"{p}: invalid format_version {version}")
    if _DIGEST_ATTR not in tree["/"][0]:
        raise DemoFileError(f"{p}: missing content checksum attribute {_DIGEST_ATTR!r} on '/'")

    attrs = tree["data"][0]
    task = str(_attr(p, tree, "data", "task", "str"))
    seed = int(_attr(p, tree, "data", "seed", "int"))
    sample_period = float(_attr(p, tree, "data", "sample_period", "float"))
    num_episodes = int(_attr(p, tree, "data", "num_episodes", "int"))
    layout = {}
    for name in ("sensor_positions", "sensor_directions"):
        if name not in attrs:
            raise DemoFileError(f"{p}: missing attribute {name!r} on 'data'")
        arr = np.asarray(attrs[name])
        if arr.shape != (NUM_SENSORS, 3) or arr.dtype != np.float64:
            raise DemoFileError(
                f"{p}: attribute {name!r} should be float64 (24, 3), got {arr.dtype} {arr.shape}"
            )
        layout[name] = arr
    try:
        env_kwargs = json.loads(_attr(p, tree, "data", "env_kwargs", "str"))
        extra = json.loads(_attr(p, tree, "data", "extra_attrs", "str"))
    except json.JSONDecodeError as exc:
        raise DemoFileError(
            f"{p}: attribute env_kwargs or extra_attrs is not valid JSON: {exc}"
        ) from None

    demo_names = [k[len("data/") :] for k in tree if k.count("/") == 1 and k.startswith("data/")]
    unexpected = [n for n in demo_names if not _DEMO_RE.match(n)]
    if unexpected:
        raise DemoFileError(f"{p}: unexpected entries in 'data': {unexpected}")
    expected = [f"demo_{i}" for i in range(num_episodes)]
    if sorted(demo_names) != sorted(expected):
        missing = sorted(set(expected) - set(demo_names))
        extra_demos = sorted(set(demo_names) - set(expected))
        raise DemoFileError(
            f"{p}: data.num_episodes is {num_episodes} but the file holds "
            f"{len(demo_names)} episodes"
            + (f"; missing {missing}" if missing else "")
            + (f"; unexpected {extra_demos}" if extra_demos else "")
        )

    episodes = []
    for i in range(num_episodes):
        g = f"data/demo_{i}"
        arrays = {}
        for rel, tail in _EPISODE_DATASETS.items():
            key = f"{g}/{rel}"
            if key not in tree or tree[key][1] is None:
                raise DemoFileError(f"{p}: missing dataset {key!r}")
            arr = tree[key][1]
            if arr.ndim != 1 + len(tail) or arr.shape[1:] != tail:
                raise DemoFileError(
                    f"{p}: dataset {key!r} should have shape {_fmt((None, *tail))}, got {arr.shape}"
                )
            want = np.bool_ if rel == "dones" else np.float64
            if arr.dtype != want:
                raise DemoFileError(
                    f"{p}: dataset {key!r} should be {np.dtype(want)}, got {arr.dtype}"
                )
            arrays[rel] = arr
        T = int(_attr(p, tree, g, "num_samples", "int"))
        lengths = {rel: a.shape[0] for rel, a in arrays.items()}
        if any(n != T for n in lengths.values()):
            raise DemoFileError(
                f"{p}: inconsistent lengths in {g!r}: num_samples is {T}, datasets have {lengths}"
            )
        sensors = np.asarray(tree[g][0].get("operator_sensors", None))
        if sensors.dtype.kind not in "iu" or sensors.ndim != 1:
            raise DemoFileError(
                f"{p}: attribute 'operator_sensors' on {g!r} missing or not an int array"
            )
        try:
            ep = Episode(
                sonar=arrays["obs/sonar"],
                actions=arrays["actions"],
                rewards=arrays["rewards"],
                dones=arrays["dones"],
                poses=arrays["privileged/pose"],
                timestamps=arrays["timestamps"],
                operator_sensors=sensors.tolist(),
                success=bool(_attr(p, tree, g, "success", "bool")),
            )
            _check_timestamps(g, ep.timestamps, sample_period)
        except ValueError as exc:
            raise DemoFileError(f"{p}: invalid episode {g!r}: {exc}") from None
        episodes.append(ep)

    _check_robomimic(p, tree, task, num_episodes)
    # Verified last: structural errors above say more precisely what is wrong.
    stored = tree["/"][0][_DIGEST_ATTR]
    if not isinstance(stored, str) or stored != _digest(tree):
        raise DemoFileError(
            f"{p}: content checksum mismatch; the file was altered or corrupted after writing"
        )

    return DemoSet(
        path=p,
        task=task,
        seed=seed,
        sample_period=sample_period,
        sensor_positions=layout["sensor_positions"],
        sensor_directions=layout["sensor_directions"],
        env_kwargs=env_kwargs,
        extra_attrs=extra,
        format_version=version,
        episodes=episodes,
    )


# --------------------------------------------------------------------------- summary


def summarize(demo_set: DemoSet, *, detect: bool = True) -> str:
    """A human-readable summary for `priamos demo show`."""
    from priamos_mj import impairment  # numpy only; imported here to keep file I/O standalone

    eps = demo_set.episodes
    lines = [
        f"demonstration file: {demo_set.path}",
        f"task: {demo_set.task}   seed: {demo_set.seed}   "
        f"sample period: {demo_set.sample_period:g} s"
        f"   format version: {demo_set.format_version}",
    ]
    n = len(eps)
    # Bags carry neither a success judgement nor the operator's true position.
    imported = demo_set.extra_attrs.get("source") == "rosbag"
    if imported:
        lines.append(f"episodes: {n}   successful: not recorded (imported from bags)")
    else:
        lines.append(f"episodes: {n}   successful: {sum(e.success for e in eps)}/{n}")
    if not eps:
        return "\n".join(lines)
    counts = np.array([e.num_samples for e in eps])
    lines.append(
        f"samples per episode: min {counts.min()}, mean {counts.mean():.1f}, max {counts.max()}"
        f"   (total {counts.sum()})"
    )
    sonar = np.concatenate([e.sonar for e in eps])
    valid_counts = valid(sonar).sum(axis=0)
    lines.append(
        f"valid readings per sensor ({MIN_VALID} <= y < {MAX_RANGE} m, of {counts.sum()} samples):"
    )
    for row in range(0, NUM_SENSORS, 6):
        lines.append(
            "  " + "  ".join(f"s{j:02d} {valid_counts[j]:5d}" for j in range(row, row + 6))
        )
    truth = sorted({s for e in eps for s in e.operator_sensors})
    varies = len({tuple(e.operator_sensors) for e in eps}) > 1
    lines.append("operator-impaired sensors:")
    if imported:
        lines.append("  recorded (ground truth): none (imported from bags)")
    else:
        lines.append(
            f"  recorded (ground truth): {truth}"
            + ("  (union; varies by episode)" if varies else "")
        )
    if detect:
        try:
            found = impairment.detect_impaired_sensors([e.sonar for e in eps])
        except ValueError as exc:
            lines.append(f"  detected from readings:  not available ({exc})")
        else:
            if imported:
                lines.append(f"  detected from readings:  {found}")
                return "\n".join(lines)
            a = impairment.agreement(found, truth)
            lines.append(
                f"  detected from readings:  {found}   (precision {a['precision']:.2f}, "
                f"recall {a['recall']:.2f}, jaccard {a['jaccard']:.2f})"
            )
    return "\n".join(lines)
