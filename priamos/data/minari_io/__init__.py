"""Demonstrations as Minari datasets (Farama's format for offline RL and imitation data).

`export_dataset` writes a demonstration file as a local Minari dataset; `import_dataset` reads
one back into a demonstration file, ours or one that someone collected with
`minari.DataCollector(gymnasium.make("PRIAMOS/CornerT-v0"))` and a policy of their own.

A demonstration of T samples is a Minari episode of T - 1 steps:

- ``observations``: what our Gymnasium environment (`priamos.sim.gym`) observes, ``sonar``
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
a dataset that our export did not write has its sensor layout and sample period read from the
environment it names: the reader is given that as a function (`priamos.sim.gym.
environment_facts`), so that this package loads no MuJoCo.

Modules: `datasets` (where datasets live, errors, observations), `exporting`, `importing`.
"""

from priamos.data.minari_io.datasets import (
    DATASETS_PATH_VAR,
    TASKS,
    MinariError,
    datasets_root,
    dead_reckoning,
    odometry,
    require_minari,
)
from priamos.data.minari_io.exporting import (
    Exported,
    code_link,
    episode_buffer,
    export_dataset,
    login_name,
)
from priamos.data.minari_io.importing import (
    EnvironmentFacts,
    Imported,
    import_dataset,
    read_dataset,
    write_imported,
)

__all__ = [
    "DATASETS_PATH_VAR",
    "TASKS",
    "EnvironmentFacts",
    "Exported",
    "Imported",
    "MinariError",
    "code_link",
    "datasets_root",
    "dead_reckoning",
    "episode_buffer",
    "export_dataset",
    "import_dataset",
    "login_name",
    "odometry",
    "read_dataset",
    "require_minari",
    "write_imported",
]
