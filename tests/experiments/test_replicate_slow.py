"""The replication's guarantees that take minutes: workers, seeds, interrupts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ARGS = ["--trials", "2", "--starts", "2", "--no-rerun", "--tables", "1,2"]


def replicate(out, *extra):
    return subprocess.run(
        [sys.executable, "-m", "priamos.cli.main", "replicate", "--out", str(out), *ARGS, *extra],
        capture_output=True,
        text=True,
        timeout=900,
    )


def runs(out):
    data = json.loads((out / "results.json").read_text())
    return {t: data[t]["runs"] for t in ("1", "2")}


def test_same_seeds_same_bytes_with_one_and_two_workers(tmp_path):
    one = replicate(tmp_path / "one", "--seed-list", "0,1", "--workers", "1")
    two = replicate(tmp_path / "two", "--seed-list", "0,1", "--workers", "2")
    assert one.returncode == 0 and two.returncode == 0, one.stderr + two.stderr
    a, b = runs(tmp_path / "one"), runs(tmp_path / "two")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    # Two seeds are two different replications.
    assert a["1"][0]["trials"] != a["1"][1]["trials"] or a["2"][0] != a["2"][1]


def test_interrupted_run_keeps_finished_seeds_and_resumes(tmp_path):
    out = tmp_path / "rep"
    cmd = [sys.executable, "-m", "priamos.cli.main", "replicate", "--out", str(out), *ARGS]
    cmd += ["--seed-list", "0,1,2,3", "--workers", "2"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.time() + 600
    while not (out / "runs" / "seed_0.json").exists():
        assert proc.poll() is None and time.time() < deadline, proc.stderr.read()
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C at a terminal reaches the workers too
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted:" in err and "Traceback" not in err
    kept = sorted(p.name for p in (out / "runs").glob("seed_*.json"))
    assert "seed_0.json" in kept and len(kept) < 4
    again = replicate(out, "--seed-list", "0,1,2,3", "--workers", "1")
    assert again.returncode == 0, again.stderr
    assert "resumed: seeds [0" in again.stdout
    assert [r["seed"] for r in runs(out)["1"]] == [0, 1, 2, 3]


def test_recordings_verify_and_hold_the_entity_paths(tmp_path):
    out = tmp_path / "rec"
    cmd = [sys.executable, "-m", "priamos.cli.main", "replicate", "--out", str(out)]
    cmd += ["--seed-list", "1", "--trials", "1", "--starts", "1", "--tables", "2"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    (path,) = (out / "rerun" / "2" / "1").glob("trial_*.rrd")
    rerun = Path(sys.executable).parent / "rerun"
    verify = subprocess.run([rerun, "rrd", "verify", path], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
    printed = subprocess.run([rerun, "rrd", "print", path], capture_output=True, text=True)
    for entity in ("world/walls", "world/robot", "world/robot/sonar", "learner/activation_max"):
        assert entity in printed.stdout, entity
