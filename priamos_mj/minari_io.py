"""Demonstrations as Minari datasets (Farama's format for offline RL and imitation data).

`export_dataset` writes a demonstration file as a local Minari dataset; `import_dataset` reads
one back into a demonstration file, ours or one that someone collected with
`minari.DataCollector(gymnasium.make("PRIAMOS/CornerT-v0"))` and a policy of their own.

A demonstration of T samples is a Minari episode of T - 1 steps:

- ``observations``: what our Gymnasium environment (`priamos_mj.gym`) observes, ``sonar``
  (T, 24) as stored and ``odometry`` (T, 3), the body-frame offset from the pose before
  (zero at the start, as after a reset), computed from the poses;
- ``actions`` (T - 1, 3) and ``rewards`` (T - 1,): the file's, without the last sample's
  (the null action after the final state), which the episode's metadata keeps
  (``final_action``, ``final_reward``) so that an import gives the file back;
- ``terminations`` / ``truncations``: the last step terminates where the demonstration
  succeeded (the robot in the goal region: the task's end) and is truncated otherwise;
- ``infos``: ``pose`` (T, 3), the file's poses (a recording's true ones: privileged, so not an
  observation), and ``timestamp`` (T,), seconds;
- episode metadata: ``seed``, Minari's name for the seed `reset(seed=...)` takes (our
  environment seed: the same start), ``success`` and ``operator_sensors``.

The dataset's ``env_spec`` is our registered ID with the file's environment settings, so that
`dataset.recover_environment()` makes it; its metadata holds ``sample_period`` (s), the
author, a code link, and under ``priamos`` the rest of the file's attributes (task, seed,
sensor layout, settings, source file and its checksum).

An import accepts any dataset whose environment is one of our IDs and whose observations hold
``sonar``: without ``infos["pose"]`` the poses are dead-reckoned from the odometry (marked as
such), the sample period and sensor layout come from the environment, the success from the
last reward (1 exactly in the goal region), and a seed that `suite.load` cannot take (2**32
or more: `DataCollector` draws 64-bit ones) is kept in the file's attributes only.

`minari` (the [minari] extra: Minari with its HDF5 back end, and jax for `DataCollector`) is
imported where it is used, so that the rest of the project works without it. Unlike
`priamos_mj.demos` this module loads MuJoCo: a foreign dataset's sensor layout and sample
period are read from the environment it names.
"""

from __future__ import annotations

import contextlib
import dataclasses
import getpass
import importlib.metadata
import json
import math
import os
import shutil
import subprocess
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium
import h5py
import numpy as np

from priamos_mj import demos
from priamos_mj.angles import wrap_angle
from priamos_mj.readings import NUM_SENSORS
from priamos_mj.registration import IDS
from priamos_mj.rosbag.conversions import pose_offsets
from priamos_mj.sonar import sensor_layout

DATASETS_PATH_VAR = "MINARI_DATASETS_PATH"
DATA_FOLDER = "data"  # a dataset's folder holds data/metadata.json and data/main_data.hdf5
METADATA_FILE = "metadata.json"
TASKS = {env_id: task for task, env_id in IDS.items()}
_SEED_LIMIT = 2**32  # suite.load's random seeds (dm_control's RandomState)
_LAYOUT = (NUM_SENSORS, 3)


class MinariError(ValueError):
    """A Minari dataset that cannot be read or written as demonstrations; one line."""


def require_minari() -> Any:
    """The `minari` module, or a RuntimeError saying how to install it."""
    try:
        import minari
    except ImportError:
        raise RuntimeError(
            "Minari datasets need the minari library: pip install 'priamos[minari]' "
            "(or make install-extras)"
        ) from None
    return minari


def datasets_root(root: str | os.PathLike[str] | None = None) -> Path:
    """Where local datasets live: `root`, else MINARI_DATASETS_PATH, else ~/.minari/datasets
    (Minari's own rule)."""
    if root is not None:
        return Path(root)
    env = os.environ.get(DATASETS_PATH_VAR)
    return Path(env) if env else Path.home() / ".minari" / "datasets"


@contextlib.contextmanager
def _root_for_minari(root: Path) -> Iterator[None]:
    """Minari's writers find the datasets' folder through MINARI_DATASETS_PATH: set it to
    `root` while they run."""
    old = os.environ.get(DATASETS_PATH_VAR)
    os.environ[DATASETS_PATH_VAR] = str(root)
    try:
        yield
    finally:
        if old is None:
            del os.environ[DATASETS_PATH_VAR]
        else:
            os.environ[DATASETS_PATH_VAR] = old


def _one_line(exc: BaseException, limit: int = 240) -> str:
    text = f"{type(exc).__name__}: " + " ".join(str(exc).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- observations


def odometry(poses: np.ndarray) -> np.ndarray:
    """The environment's odometry at each sample: the body-frame offset from the pose before,
    zero at the first (as after a reset)."""
    offsets = pose_offsets(poses)
    return np.concatenate([np.zeros((1, 3)), offsets[:-1]])


def dead_reckoning(offsets: np.ndarray) -> np.ndarray:
    """Poses from the origin through body-frame offsets; offsets[k] leads to pose k (offsets[0]
    is ignored: the start)."""
    poses = np.zeros((len(offsets), 3))
    x = y = yaw = 0.0
    for k in range(1, len(offsets)):
        dx, dy, da = (float(v) for v in offsets[k])
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = x + c * dx - s * dy, y + s * dx + c * dy
        yaw = float(wrap_angle(yaw + da))
        poses[k] = (x, y, yaw)
    return poses


# --------------------------------------------------------------------------- export


@dataclasses.dataclass
class Exported:
    """Where a dataset was written, and what it holds."""

    dataset_id: str
    path: Path  # the dataset's folder (holding data/)
    root: Path  # the datasets' folder: MINARI_DATASETS_PATH for minari.load_dataset
    episodes: int
    steps: int


def _env_spec(task: str, env_kwargs: dict[str, Any]) -> gymnasium.envs.registration.EnvSpec:
    spec = gymnasium.spec(IDS[task])
    return dataclasses.replace(spec, kwargs={**spec.kwargs, **env_kwargs})


def _file_digest(path: Path) -> str | None:
    """The content checksum a demonstration file carries (`priamos_mj.demos`)."""
    try:
        with h5py.File(path, "r") as f:
            value = f.attrs.get(demos._DIGEST_ATTR)
    except OSError:
        return None
    if isinstance(value, bytes):
        return value.decode("utf-8")
    return None if value is None else str(value)


def _check_dataset_id(dataset_id: str) -> None:
    from minari.dataset.minari_dataset import parse_dataset_id

    try:  # minari raises ValueError or AssertionError
        version = parse_dataset_id(dataset_id)[2]
    except Exception:
        version = None
    if version is None:
        raise MinariError(
            f"--dataset-id: expected NAMESPACE/NAME-vN like priamos/corner_t/teacher-v0, "
            f"got {dataset_id!r}"
        )


def episode_buffer(index: int, episode: demos.Episode) -> Any:
    """One demonstration as Minari's EpisodeBuffer (see the module's docstring)."""
    from minari.data_collector import EpisodeBuffer

    steps = episode.num_samples - 1
    if steps < 1:
        raise MinariError(f"episode {index}: one sample, no step; a Minari episode needs one")
    last_terminates = episode.success
    return EpisodeBuffer(
        id=index,
        seed=episode.env_seed,
        observations={"odometry": odometry(episode.poses), "sonar": episode.sonar},
        actions=episode.actions[:steps],
        rewards=[float(r) for r in episode.rewards[:steps]],
        terminations=[k == steps - 1 and last_terminates for k in range(steps)],
        truncations=[k == steps - 1 and not last_terminates for k in range(steps)],
        infos={"pose": episode.poses, "timestamp": episode.timestamps},
    )


def _episode_metadata(episode: demos.Episode) -> dict[str, Any]:
    return {
        "success": np.bool_(episode.success),
        "operator_sensors": np.array(episode.operator_sensors, dtype=np.int64),
        "final_action": episode.actions[-1],
        "final_reward": np.float64(episode.rewards[-1]),
    }


def _priamos_metadata(demo_set: demos.DemoSet, source_digest: str | None) -> dict[str, Any]:
    return {
        "task": demo_set.task,
        "seed": demo_set.seed,
        "env_kwargs": demo_set.env_kwargs,
        "extra_attrs": demo_set.extra_attrs,
        "sensor_positions": demo_set.sensor_positions.tolist(),
        "sensor_directions": demo_set.sensor_directions.tolist(),
        "source_file": str(demo_set.path),
        "source_sha256": source_digest,
        "format_version": demo_set.format_version,
    }


def export_dataset(
    demo_set: demos.DemoSet,
    dataset_id: str,
    *,
    root: str | os.PathLike[str] | None = None,
    author: str | None = None,
    author_email: str | None = None,
    code_permalink: str | None = None,
    description: str | None = None,
) -> Exported:
    """Write `demo_set` as the local Minari dataset `dataset_id` under `root` (default:
    MINARI_DATASETS_PATH, else Minari's ~/.minari/datasets). Refuses to replace a dataset;
    a failed export leaves none behind."""
    minari = require_minari()
    _check_dataset_id(dataset_id)
    if demo_set.task not in IDS:
        raise MinariError(
            f"{demo_set.path}: task {demo_set.task!r} has no Gymnasium environment; a Minari "
            f"export names one of {', '.join(IDS)} (import bags with --task to name it)"
        )
    folder = datasets_root(root).absolute()  # minari mis-joins relative paths
    if folder.exists() and not folder.is_dir():
        raise MinariError(f"--out: {folder} exists and is not a folder")
    target = folder / dataset_id
    if target.exists():
        raise FileExistsError(
            f"{target} exists: Minari dataset {dataset_id} is there already; remove it "
            "(minari delete) or choose another --dataset-id"
        )
    for i, episode in enumerate(demo_set.episodes):
        if episode.num_samples < 2:
            raise MinariError(
                f"{demo_set.path}: episode {i} has one sample and so no step; a Minari "
                "episode holds at least one"
            )
    buffers = [episode_buffer(i, e) for i, e in enumerate(demo_set.episodes)]
    spec = _env_spec(demo_set.task, demo_set.env_kwargs)
    digest = _file_digest(Path(demo_set.path))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        with _root_for_minari(folder), warnings.catch_warnings():
            # Minari warns of every optional field left empty (e-mail, evaluation env...).
            warnings.simplefilter("ignore", UserWarning)
            dataset = minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=spec,
                algorithm_name=str(demo_set.extra_attrs.get("teacher", "demonstration")),
                author=author,
                author_email=author_email,
                code_permalink=code_permalink,
                description=description
                or (
                    f"PRIAMOS demonstrations of {demo_set.task} ({len(buffers)} episodes), "
                    f"exported from {Path(demo_set.path).name}"
                ),
            )
            dataset.storage.update_episode_metadata(
                [_episode_metadata(e) for e in demo_set.episodes]
            )
            dataset.storage.update_metadata(
                {
                    "sample_period": demo_set.sample_period,
                    "priamos": _priamos_metadata(demo_set, digest),
                }
            )
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)
        raise
    return Exported(
        dataset_id=dataset_id,
        path=target,
        root=folder,
        episodes=dataset.total_episodes,
        steps=dataset.total_steps,
    )


# --------------------------------------------------------------------------- import


@dataclasses.dataclass
class Imported:
    """A Minari dataset read as demonstrations, before anything is written."""

    source: str
    dataset_id: str
    env_id: str
    task: str
    sample_period: float
    sensor_positions: np.ndarray
    sensor_directions: np.ndarray
    env_kwargs: dict[str, Any]
    seed: int
    episodes: list[demos.Episode]
    extra_attrs: dict[str, Any] = dataclasses.field(default_factory=dict)


def _data_folder(source: str) -> Path:
    """The data/ folder of a dataset given by ID (local) or by its folder."""
    path = Path(source)
    if path.exists():
        if not path.is_dir():
            raise MinariError(
                f"{source}: expected a Minari dataset folder (holding {DATA_FOLDER}/"
                f"{METADATA_FILE}) or a dataset ID, got a file"
            )
        for data in (path / DATA_FOLDER, path):
            if (data / METADATA_FILE).is_file():
                return data
        raise MinariError(
            f"{source}: not a Minari dataset folder: no {DATA_FOLDER}/{METADATA_FILE} in it"
        )
    root = datasets_root()
    data = root / source / DATA_FOLDER
    if not (data / METADATA_FILE).is_file():
        raise MinariError(
            f"{source}: no local Minari dataset of that ID in {root} ({DATASETS_PATH_VAR}); "
            "expected the ID of a local dataset (minari download fetches remote ones) or a "
            "dataset folder"
        )
    return data


def _open(minari: Any, source: str) -> Any:
    data = _data_folder(source)
    where = f"{data.name}/{METADATA_FILE}"
    try:
        json.loads((data / METADATA_FILE).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MinariError(
            f"{source}: cannot read {where} ({_one_line(exc)}); expected a Minari dataset's "
            "JSON metadata"
        ) from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return minari.MinariDataset(data)
    except KeyError as exc:
        raise MinariError(
            f"{source}: its {where} lacks {exc}; expected a Minari dataset's metadata"
        ) from None
    except Exception as exc:  # minari's errors include bare asserts
        raise MinariError(
            f"{source}: cannot read it as a Minari dataset ({_one_line(exc)})"
        ) from None


def _sonar_space(space: Any) -> Any:
    if isinstance(space, gymnasium.spaces.Dict) and "sonar" in space.spaces:
        sonar = space.spaces["sonar"]
        if isinstance(sonar, gymnasium.spaces.Box) and sonar.shape == (NUM_SENSORS,):
            return sonar
    return None


def _check_dataset(source: str, dataset: Any) -> str:
    """The dataset's environment ID, once it is checked to be ours, with sonar and actions."""
    spec = dataset.env_spec
    expected = ", ".join(IDS.values())
    if spec is None:
        raise MinariError(
            f"{source}: records no environment (env_spec); expected a dataset collected on "
            f"one of {expected}"
        )
    if spec.id not in TASKS:
        raise MinariError(
            f"{source}: collected on {spec.id}; expected a dataset of one of {expected}"
        )
    obs_space = dataset.observation_space
    if _sonar_space(obs_space) is None:
        shown = " ".join(str(obs_space).split())
        raise MinariError(
            f"{source}: its observations hold no 'sonar' ({NUM_SENSORS} readings), only "
            f"{shown}; expected {spec.id}'s observations with 'sonar' and 'odometry'"
        )
    act = dataset.action_space
    if not isinstance(act, gymnasium.spaces.Box) or act.shape != (3,):
        raise MinariError(
            f"{source}: its actions are {act}; expected {spec.id}'s (Dx, Dy, Dalpha) offsets, "
            "a Box of shape (3,)"
        )
    return spec.id


def _environment_facts(env_id: str, env_kwargs: dict[str, Any]) -> tuple[float, Any, Any]:
    """(sample period, sensor positions, sensor directions) of our environment."""
    env = gymnasium.make(env_id, **env_kwargs)
    try:
        dm_env = env.unwrapped._env
        positions, directions = sensor_layout(dm_env.physics)
        return float(dm_env.control_timestep()), positions, directions
    finally:
        env.close()


def _rows(where: str, name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MinariError(f"{where}: {name} is not numeric") from None
    if arr.shape != shape:
        raise MinariError(f"{where}: {name} has shape {arr.shape}; expected {shape}")
    return arr


def _optional_rows(value: Any, shape: tuple[int, ...]) -> np.ndarray | None:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return arr if arr.shape == shape and np.all(np.isfinite(arr)) else None


def _to_episode(
    where: str, ep: Any, meta: dict[str, Any], period: float
) -> tuple[demos.Episode, bool]:
    """One Minari episode as a demonstration; and whether its poses are the true ones."""
    obs = ep.observations
    steps = len(ep.rewards)
    T = steps + 1
    sonar = _rows(where, "observations['sonar']", obs["sonar"], (T, NUM_SENSORS))
    actions = _rows(where, "actions", ep.actions, (steps, 3))
    rewards = _rows(where, "rewards", ep.rewards, (steps,))
    infos = ep.infos if isinstance(ep.infos, dict) else {}
    poses = _optional_rows(infos.get("pose"), (T, 3))
    true_poses = poses is not None
    if poses is None:
        odom = _optional_rows(obs.get("odometry"), (T, 3)) if isinstance(obs, dict) else None
        if odom is None:  # the commanded offsets, one sample late: odometry[k + 1] ~ actions[k]
            odom = np.concatenate([np.zeros((1, 3)), actions])
        poses = dead_reckoning(odom)
    timestamps = _optional_rows(infos.get("timestamp"), (T,))
    if timestamps is None:
        timestamps = period * np.arange(T)
    final_action = _optional_rows(meta.get("final_action"), (3,))
    final_reward = meta.get("final_reward")
    success = meta.get("success")
    if success is None:
        # Our environment's reward is 1 exactly in the goal region (Navigate.get_reward).
        success = bool(steps and rewards[-1] == 1.0)
    sensors = np.asarray(meta.get("operator_sensors", []))
    seed = meta.get("seed")
    env_seed = int(seed) if seed is not None and 0 <= int(seed) < _SEED_LIMIT else None
    try:
        episode = demos.Episode(
            sonar=sonar,
            actions=np.concatenate(
                [actions, (np.zeros(3) if final_action is None else final_action)[None]]
            ),
            rewards=np.append(rewards, 0.0 if final_reward is None else float(final_reward)),
            dones=np.arange(T) == T - 1,
            poses=poses,
            timestamps=timestamps,
            operator_sensors=[int(i) for i in sensors.ravel()],
            success=bool(success),
            env_seed=env_seed,
        )
    except ValueError as exc:
        raise MinariError(f"{where}: not a demonstration: {exc}") from None
    return episode, true_poses


def read_dataset(source: str) -> Imported:
    """A local Minari dataset (its ID or its folder) as demonstrations, checked throughout."""
    minari = require_minari()
    dataset = _open(minari, source)
    env_id = _check_dataset(source, dataset)
    spec_kwargs = dict(dataset.env_spec.kwargs)
    task = TASKS[env_id]
    if spec_kwargs.pop("task", task) != task:
        raise MinariError(
            f"{source}: environment {env_id} names task {dataset.env_spec.kwargs['task']!r}; "
            f"expected {task!r}"
        )
    metadata = dataset.storage.metadata
    ours = metadata.get("priamos") if isinstance(metadata.get("priamos"), dict) else None
    if ours is not None and "sample_period" in metadata:
        try:
            period = float(metadata["sample_period"])
            layout = ours["sensor_positions"], ours["sensor_directions"]
            positions = _rows(source, "metadata's sensor_positions", layout[0], _LAYOUT)
            directions = _rows(source, "metadata's sensor_directions", layout[1], _LAYOUT)
            ours = {**ours, "seed": int(ours["seed"]), "env_kwargs": dict(ours["env_kwargs"])}
            ours["extra_attrs"] = dict(ours.get("extra_attrs", {}))
        except MinariError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise MinariError(
                f"{source}: its metadata 'priamos' (written by priamos demo export) is "
                f"damaged ({_one_line(exc)})"
            ) from None
    else:
        period, positions, directions = _environment_facts(env_id, spec_kwargs)
    if len(dataset) == 0:
        raise MinariError(f"{source}: holds no episodes")
    indices = [int(i) for i in dataset.episode_indices]
    try:
        metas = list(dataset.storage.get_episode_metadata(indices))
        episodes_data = list(dataset.iterate_episodes())
    except Exception as exc:  # h5py's and minari's, on a damaged file
        raise MinariError(
            f"{source}: cannot read its episodes in {DATA_FOLDER}/main_data.hdf5 "
            f"({_one_line(exc)}); the dataset is damaged or incomplete"
        ) from None
    episodes, seeds, true = [], [], []
    for index, ep, meta in zip(indices, episodes_data, metas, strict=True):
        episode, true_poses = _to_episode(f"{source}, episode {index}", ep, meta, period)
        episodes.append(episode)
        seeds.append(None if meta.get("seed") is None else int(meta["seed"]))
        true.append(true_poses)
    # Our export carries the file's attributes: what it says of its source and its poses (a
    # bag's are odometry) stands; the passage through Minari is added.
    extra = ours["extra_attrs"] if ours is not None else {}
    extra.setdefault("source", "minari")
    if not all(true):
        extra["poses"] = "dead-reckoned from odometry (not ground truth)"
    extra.setdefault("poses", "true (episode infos)")
    extra.update(
        {
            "minari_dataset": {"id": dataset.id, "path": str(source)},
            "minari_seeds": seeds,
            "num_sensors": NUM_SENSORS,
        }
    )
    if ours is None:
        extra["operator_ground_truth"] = "none"
    return Imported(
        source=str(source),
        dataset_id=dataset.id,
        env_id=env_id,
        task=task,
        sample_period=period,
        sensor_positions=positions,
        sensor_directions=directions,
        env_kwargs=ours["env_kwargs"] if ours is not None else spec_kwargs,
        seed=ours["seed"] if ours is not None else 0,
        episodes=episodes,
        extra_attrs=extra,
    )


def write_imported(
    imported: Imported, out: str | os.PathLike[str], *, overwrite: bool = False
) -> Path:
    """Write what `read_dataset` read to the demonstration file `out`."""
    out = Path(out)
    with demos.DemoWriter(
        out,
        task=imported.task,
        seed=imported.seed,
        sample_period=imported.sample_period,
        sensor_positions=imported.sensor_positions,
        sensor_directions=imported.sensor_directions,
        overwrite=overwrite,
        env_kwargs=imported.env_kwargs,
        extra_attrs=imported.extra_attrs,
    ) as writer:
        for episode in imported.episodes:
            writer.add(episode)
    return out


def import_dataset(
    source: str, out: str | os.PathLike[str], *, overwrite: bool = False
) -> Imported:
    """Read the Minari dataset `source` (ID or folder), then write it to the demonstration
    file `out`; a bad dataset leaves `out` as it was."""
    out = Path(out)
    if out.exists() and not overwrite:
        raise FileExistsError(f"{out} exists; pass --overwrite to replace it")
    imported = read_dataset(source)
    write_imported(imported, out, overwrite=overwrite)
    return imported


# --------------------------------------------------------------------------- provenance


def login_name() -> str:
    """The default author: who runs the export."""
    try:
        return getpass.getuser()
    except (KeyError, OSError):  # no name for the user id (a container)
        return "unknown"


def code_link() -> str:
    """The default code link: this priamos version, and its git commit in a checkout."""
    try:
        version = importlib.metadata.version("priamos")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown version"
    text = f"priamos {version}"
    repo = Path(__file__).resolve().parents[1]
    if (repo / ".git").exists():
        try:
            done = subprocess.run(
                ["git", "-C", str(repo), "rev-parse", "HEAD"],
                capture_output=True,
                text=True,
                timeout=10,
                check=True,
            )
        except (OSError, subprocess.SubprocessError):
            return text
        text += f", commit {done.stdout.strip()}"
    return text
