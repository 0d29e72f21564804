"""Each result is the same whatever the backend and the number of workers (minutes)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.slow
pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")

ARGS = ["--seed-list", "0,1", "--trials", "2", "--starts", "2", "--tables", "1,3"]


def replicate(out, *extra: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "priamos.cli.main", "replicate", "--out", str(out), *ARGS, *extra],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads((out / "results.json").read_text())
    return {table: data[table]["runs"] for table in ("1", "3")}


def test_results_are_byte_for_byte_the_same_on_one_and_two_local_workers_and_ray(tmp_path):
    one = replicate(tmp_path / "one", "--workers", "1", "--no-rerun")
    two = replicate(tmp_path / "two", "--workers", "2", "--no-rerun")
    ray = replicate(tmp_path / "ray", "--backend", "ray", "--workers", "2", "--no-rerun")
    text = json.dumps(one, sort_keys=True)
    assert json.dumps(two, sort_keys=True) == text
    assert json.dumps(ray, sort_keys=True) == text
    assert one["1"][0]["trials"] != one["1"][1]["trials"] or one["3"][0] != one["3"][1]


def test_ray_writes_the_recordings_and_a_resume_on_local_redoes_nothing(tmp_path):
    out = tmp_path / "R"
    first = replicate(out, "--backend", "ray", "--workers", "2")
    assert sorted(p.name for p in (out / "rerun" / "1" / "0").iterdir()) == [
        "trial_1.rrd",
        "trial_2.rrd",
    ]
    again = subprocess.run(
        [sys.executable, "-m", "priamos.cli.main", "replicate", "--out", str(out), *ARGS],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert again.returncode == 0 and "resumed: seeds [0, 1]" in again.stdout
    data = json.loads((out / "results.json").read_text())
    assert {t: data[t]["runs"] for t in ("1", "3")} == first


def test_an_interrupted_ray_run_keeps_finished_seeds_and_resumes(tmp_path):
    out = tmp_path / "R"
    cmd = [sys.executable, "-m", "priamos.cli.main", "replicate", "--out", str(out), "--no-rerun"]
    cmd += ["--seed-list", "0,1,2,3,4,5", "--tables", "3", "--trials", "1", "--starts", "1"]
    proc = subprocess.Popen(
        [*cmd, "--backend", "ray", "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.time() + 900
    while not (out / "runs" / "seed_0.json").exists():
        assert proc.poll() is None and time.time() < deadline, proc.stderr.read()
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C at a terminal reaches the whole group
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "Traceback" not in err
    kept = sorted(p.name for p in (out / "runs").glob("seed_*.json"))
    assert "seed_0.json" in kept
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr
    seeds = sorted(int(name[len("seed_") : -len(".json")]) for name in kept)
    assert f"resumed: seeds {seeds}" in again.stdout


def test_compare_gives_the_same_runs_on_ray_as_on_local(tmp_path):
    argv = ["compare", "--seeds", "2", "--tasks", "docking", "--methods", "rbf,bc-mlp"]
    argv += ["--starts", "2"]
    data = {}
    for name, extra in (("local", ["--workers", "1"]), ("ray", ["--backend", "ray"])):
        out = tmp_path / name
        done = subprocess.run(
            [sys.executable, "-m", "priamos.cli.main", *argv, "--out", str(out), *extra],
            capture_output=True,
            text=True,
            timeout=1800,
        )
        assert done.returncode == 0, done.stderr
        runs = json.loads((out / "compare.json").read_text())["runs"]
        for run in runs:  # wall times, the one field that may differ
            for method in run["methods"].values():
                method.pop("seconds", None)
        data[name] = json.dumps(runs, sort_keys=True)
    assert data["ray"] == data["local"]
