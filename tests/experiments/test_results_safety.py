"""Results safety, fourth step: known-policy keeps its results, a killed run's scratch folders
go, a setting given twice is refused, an interrupt says what is kept, absurd settings fail
early by name, a full disk leaves nothing behind, a sweep point counts once, and no command
writes into the installed package."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from priamos.cli.commands import replicate as replicate_command
from priamos.data.atomic import PACKAGE
from priamos.experiments.known_policy import Disturbance
from priamos.experiments.runs.scratch import remove_abandoned, scratch_folder
from priamos.experiments.sweeps import parse_spec
from priamos.sim.sonar import SonarConfig

PRIAMOS = [sys.executable, "-c", "from priamos.cli.main import main; main()"]
ONE = ["--tasks", "docking", "--workers", "1"]


def test_known_policy_keeps_its_results_resumes_and_refuses_other_settings(tmp_path, priamos_cli):
    out = tmp_path / "K"
    status, text, err = priamos_cli("known-policy", *ONE, "--seed-list", "0", "--out", str(out))
    assert status == 0, err
    first = out / "runs" / "docking_seed_0.json"
    assert first.is_file() and (out / "known_policy.json").is_file()
    before = first.read_bytes()
    # Another seed into the same folder: seed 0's check is kept and resumed, not redone.
    status, text, err = priamos_cli("known-policy", *ONE, "--seed-list", "0,1", "--out", str(out))
    assert status == 0, err
    assert "resumed: 1 task x seed check(s) already finished" in text
    assert first.read_bytes() == before and (out / "runs" / "docking_seed_1.json").is_file()
    assert [r["seed"] for r in json.loads((out / "known_policy.json").read_text())["runs"]] == [
        0,
        1,
    ]
    # Other settings: refused, nothing on disk changes; --overwrite clears first.
    status, _, err = priamos_cli(
        "known-policy", *ONE, "--seed-list", "0", "--base", "slip=0", "--out", str(out)
    )
    assert status == 1 and "holds results of other settings" in err and "--overwrite" in err
    assert first.read_bytes() == before
    status, _, err = priamos_cli(
        "known-policy", *ONE, "--seed-list", "2", "--base", "slip=0", "--overwrite",
        "--out", str(out),
    )  # fmt: skip
    assert status == 0, err
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["docking_seed_2.json"]


def test_a_second_known_policy_into_a_busy_folder_is_refused(tmp_path):
    out = tmp_path / "K"
    first = subprocess.Popen(
        [*PRIAMOS, "known-policy", *ONE, "--seeds", "4", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.time() + 60
        while not (out / "run.json").exists():
            assert first.poll() is None and time.time() < deadline, first.stderr.read()
            time.sleep(0.1)
        second = subprocess.run(
            [*PRIAMOS, "known-policy", *ONE, "--seed-list", "7", "--out", str(out)],
            capture_output=True,
            text=True,
        )
        assert second.returncode == 1, second.stderr
        assert "is in use by another run" in second.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(60)


def test_a_killed_runs_scratch_folders_are_removed_by_the_next_run(tmp_path):
    # A folder of a process that no longer runs (a child that has ended), one of a live one.
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                           capture_output=True, text=True, check=True)  # fmt: skip
    dead = tmp_path / f"priamos-known-policy-{ended.stdout.strip()}-abc"
    (dead / "teacher.hdf5").parent.mkdir()
    (dead / "teacher.hdf5").write_bytes(b"x")
    with scratch_folder("known-policy", tmp_path) as live:
        removed = remove_abandoned("known-policy", tmp_path)
        assert removed == [dead] and not dead.exists() and Path(live).is_dir()
    assert remove_abandoned("replicate", tmp_path) == []


def test_known_policy_removes_what_a_kill_left_in_the_temporary_folder(tmp_path):
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    run = subprocess.Popen(
        [*PRIAMOS, "known-policy", "--tasks", "corner_t", "--seeds", "3", "--workers", "1"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 120
    while not list(tmp_path.glob("priamos-known-policy-*")):
        assert run.poll() is None and time.time() < deadline
        time.sleep(0.1)
    os.killpg(run.pid, signal.SIGKILL)
    run.wait(30)
    left = list(tmp_path.glob("priamos-known-policy-*"))
    assert left, "the kill left nothing to remove"
    subprocess.run(
        [*PRIAMOS, "known-policy", "--tasks", "docking", "--seeds", "1", "--workers", "1"],
        env=env,
        capture_output=True,
        check=True,
    )
    assert not any(p.exists() for p in left)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--history", "2", "--learn", "p=0"], "--history and --learn p=0: one setting given"),
        (
            ["--start-states", "padded", "--learn", "start_states=full"],
            "--start-states and --learn start_states=full: one setting given twice",
        ),
        (["--disturbance", "-1,0"], "expected CM,DEG, two numbers in [0, 40] cm"),
        (["--disturbance", "1e308,0"], "translation: expected m in [0, 0.4]"),
    ],
)
def test_known_policy_refuses_a_setting_twice_and_an_absurd_push(priamos_cli, argv, words):
    status, _, err = priamos_cli("known-policy", *ONE, "--seeds", "1", *argv)
    assert status in (1, 2) and "Traceback" not in err
    assert words in err, err


def test_a_list_reaches_the_learner_through_learn(priamos_cli, tmp_path):
    status, _, err = priamos_cli(
        "known-policy", *ONE, "--seeds", "1", "--learn", "action_weights=1"
    )
    assert status == 1 and "--learn.action_weights: expected a list of numbers, got '1'" in err
    from priamos.cli.commands.known_policy import TREE

    for given in ("action_weights=[100,100,30]", "action_weights=100,100,30"):
        config = TREE.parse(TREE.split(["--learn", given])[1], TREE.config_type())
        assert config.learn.action_weights == (100.0, 100.0, 30.0), given
    assert Disturbance(0.4, 30.0).active


@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ({"noise_std": 1e308}, "noise_std: expected metres in [0, 0.5]"),
        ({"max_range": 1e308}, "max_range: expected metres in (0, 11]"),
        ({"corner_tolerance": 5.0}, "corner_tolerance: expected metres in [0, 1]"),
        ({"rays_per_sensor": 1000}, "rays_per_sensor: expected an integer in [1, 64]"),
    ],
)
def test_an_absurd_sonar_setting_is_refused_by_name_before_any_work(
    tmp_path, priamos_cli, setting, words
):
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace("[", r"\[")):
        SonarConfig(**setting)
    (name, value), out = next(iter(setting.items())), tmp_path / "R"
    status, _, err = priamos_cli(
        "replicate", "--seeds", "2", "--tables", "1", "--out", str(out),
        "--sonar", f"{name}={value}",
    )  # fmt: skip
    assert status == 1 and words in err and "Traceback" not in err
    assert not out.exists()  # refused before the folder was claimed


def test_an_interrupt_while_writing_the_results_says_what_is_kept(
    tmp_path, priamos_cli, monkeypatch
):
    write = replicate_command.write_outputs

    def interrupted(*args, **kwargs):  # Ctrl-C right after the outputs reached the disk
        write(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(replicate_command, "write_outputs", interrupted)
    out = tmp_path / "R"
    argv = ["replicate", "--seed-list", "0", "--tables", "3", "--trials", "1", "--starts", "1",
            "--no-rerun", "--workers", "1", "--out", str(out)]  # fmt: skip
    status, _, err = priamos_cli(*argv)
    assert status == 130
    assert "nothing was written" not in err
    assert "all 1 seeds are kept in" in err and "the same command resumes" in err
    monkeypatch.setattr(replicate_command, "write_outputs", write)
    status, text, _ = priamos_cli(*argv)
    assert status == 0 and "resumed: seeds [0]" in text


def test_a_sweep_refuses_a_value_given_twice_on_an_axis():
    with pytest.raises(ValueError, match=r"sonar.noise_std: the value 0.02 is given twice"):
        parse_spec('seeds = 1\n[axes]\n"sonar.noise_std" = [0.02, 0.02]\n')
    with pytest.raises(ValueError, match=r"trials: the value 2 is given twice"):
        parse_spec("seeds = 1\n[axes]\ntrials = [2, 1, 2]\n")


@pytest.mark.parametrize(
    "argv",
    [
        ["scenes", "--out", str(PACKAGE / "models")],
        ["demo", "record", "--task", "docking", "--out", str(PACKAGE / "d.hdf5")],
        ["replicate", "--seeds", "2", "--out", str(PACKAGE / "outputs")],
    ],
)
def test_no_command_writes_into_the_installed_package(priamos_cli, argv):
    before = sorted(p.name for p in PACKAGE.iterdir())
    status, _, err = priamos_cli(*argv)
    assert status == 1 and "is inside the installed package" in err
    assert sorted(p.name for p in PACKAGE.iterdir()) == before


@pytest.fixture
def full_disk():
    """A 200 kB filesystem: a disk that fills within a command's writes (root only)."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root")
    folder = Path(tempfile.mkdtemp(prefix="priamos-full-disk-"))
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(folder)],
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode:
        folder.rmdir()
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False)
        folder.rmdir()


def _fill(path: Path) -> None:
    """Take every byte the filesystem has left."""
    try:
        with open(path, "ab", buffering=0) as f:
            while True:
                f.write(b"\0" * 512)
    except OSError:
        pass


def test_a_full_disk_ends_each_writer_with_one_line_and_no_temporary(full_disk):
    def priamos(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run([*PRIAMOS, *argv], capture_output=True, text=True, timeout=300)

    demos = full_disk / "d.hdf5"
    done = priamos("demo", "record", "--task", "corner_t", "--demos", "10", "--out", str(demos))
    assert done.returncode == 1, done.stderr  # not a crash (139) of the HDF5 library
    assert "Traceback" not in done.stderr
    assert f"cannot write {demos}: No space left on device" in done.stderr.splitlines()[-1]
    assert not list(full_disk.glob(".*.tmp"))
    # The episodes finished before the disk filled are whole.
    from priamos.data import demos as demo_files

    kept = demo_files.load(demos).episodes
    assert 1 <= len(kept) < 10
    _fill(full_disk / "filler")  # whatever the failed write freed, taken again
    skill = full_disk / "s.safetensors"
    done = priamos("learn", str(demos), "--out", str(skill))
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert f"cannot write {skill}" in done.stderr.splitlines()[-1]
    pictures = full_disk / "scenes"
    done = priamos("scenes", "--out", str(pictures))
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert "No space left on device" in done.stderr.splitlines()[-1]
    assert not list(pictures.iterdir())  # a whole set of pictures or none
    assert not list(full_disk.rglob(".*.tmp"))
