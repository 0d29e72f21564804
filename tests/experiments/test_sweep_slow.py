"""`priamos sweep --backend ray` on a local Ray cluster the test starts: same rows, retries."""

from __future__ import annotations

import json

import pytest

from priamos.experiments import sweeps
from priamos.experiments.runs.backends import Backend, run_tasks

pytestmark = pytest.mark.slow
ray = pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")

SPEC = """\
seeds = [1]
[base]
tables = ["1"]
trials = 1
after_starts = 1
[axes]
"refine.r_min" = [0.3, 0.5]
"""


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_rows_equal_the_local_backends(cluster, tmp_path):
    spec = sweeps.parse_spec(SPEC)
    local, _ = sweeps.sweep(spec, tmp_path / "local", Backend("local", 1))
    remote, _ = sweeps.sweep(spec, tmp_path / "ray", Backend("ray", 2))
    assert [e["status"] for e in remote] == ["ok", "ok"]
    strip = [{k: v for k, v in e.items() if k != "seconds"} for e in local]
    assert [{k: v for k, v in e.items() if k != "seconds"} for e in remote] == strip
    a, b = sweeps.rows(spec, local), sweeps.rows(spec, remote)
    assert len(a) == 2 and json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_a_task_that_raises_is_reported_after_its_retries(cluster, tmp_path):
    attempts = tmp_path / "attempts"
    attempts.mkdir()

    def always_fails(seed, config, out=None):
        import os

        (attempts / f"{os.getpid()}-{len(list(attempts.iterdir()))}").touch()
        raise RuntimeError(f"task for seed {seed} broke")

    (point,) = sweeps.parse_spec("seeds = [7]").points
    tasks = {"only": (7, point.config)}
    (outcome,) = run_tasks(always_fails, tasks, Backend("ray", 2, max_retries=2))
    assert outcome.key == "only" and outcome.attempts == 3
    assert repr(outcome.error) == "RuntimeError('task for seed 7 broke')"
    assert len(list(attempts.iterdir())) == 3  # the first try and two retries
