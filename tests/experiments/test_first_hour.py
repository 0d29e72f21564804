"""A new user's first hour: errors that say what is wrong, safe interrupts, output checks."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from priamos.cli import main as cli

PRIAMOS = [sys.executable, "-c", "from priamos.cli.main import main; main()"]


def error_of(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(list(argv))
    assert exit_info.value.code != 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "corner_t.hdf5"
    subprocess.run(
        [*PRIAMOS, "demo", "record", "--task", "corner_t", "--demos", "2", "--out", str(path)],
        check=True,
        capture_output=True,
    )
    return path


def test_learn_on_a_text_file_says_it_is_not_hdf5(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# PRIAMOS\n")
    err = error_of(capsys, "learn", str(readme), "--out", str(tmp_path / "s.safetensors"))
    assert "README.md: not an HDF5 file (a text file)" in err


def test_apply_on_a_demonstration_file_says_what_it_is(demo_file, capsys):
    err = error_of(capsys, "apply", str(demo_file), "--task", "corner_t")
    assert f"{demo_file}: not a skill file; it is an HDF5 file, such as a demonstration" in err
    assert "skills come from `priamos learn" in err


def test_demo_show_on_a_skill_file_says_what_it_is(tmp_path, capsys):
    header = b'{"__metadata__":{"format":"priamos-skill"}}'
    skill = tmp_path / "s.safetensors"
    skill.write_bytes(len(header).to_bytes(8, "little") + header)
    err = error_of(capsys, "demo", "show", str(skill))
    assert "s.safetensors: not an HDF5 file (a skill file" in err


def test_the_same_input_twice_is_refused(demo_file, tmp_path, capsys):
    out = tmp_path / "s.safetensors"
    err = error_of(capsys, "learn", str(demo_file), str(demo_file), "--out", str(out))
    assert "is given twice" in err and str(demo_file) in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("make_out", "message"),
    [
        (lambda t: t, r"is a folder; expected a demonstration file name"),
        (lambda t: t / "x.txt", r"expected a demonstration file ending in \.hdf5 or \.h5"),
        (lambda t: t / "afile" / "x.hdf5", r"afile is a file, so .* cannot be created"),
    ],
)
def test_bad_output_paths_are_refused_before_any_work(tmp_path, capsys, make_out, message):
    (tmp_path / "afile").write_text("")
    out = make_out(tmp_path)
    started = time.monotonic()
    err = error_of(capsys, "demo", "record", "--task", "corner_t", "--out", str(out))
    assert time.monotonic() - started < 2.0  # refused before recording anything
    import re

    assert re.search(message, err), err


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_folder_is_refused(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o500)
    err = error_of(capsys, "learn", "x.hdf5", "--out", str(folder / "s.safetensors"))
    assert "no permission to write in" in err


def test_skill_suffix_and_one_wording_for_counts(tmp_path, capsys):
    err = error_of(capsys, "learn", "x.hdf5", "--out", str(tmp_path / "s.pt"))
    assert "expected a skill file ending in .safetensors" in err
    for argv in (
        ["demo", "record", "--task", "corner_t", "--out", "x.hdf5", "--demos", "0"],
        ["apply", "s.safetensors", "--task", "corner_t", "--starts", "0"],
    ):
        assert f"argument {argv[-2]}: expected an integer >= 1, got 0" in error_of(capsys, *argv)


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.startswith("priamos 0.")


def test_every_option_has_help():
    parser = cli._parser()
    stack = [parser]
    while stack:
        p = stack.pop()
        for action in p._actions:
            if action.choices and isinstance(action.choices, dict):
                stack += list(action.choices.values())
            elif action.dest not in ("help", "version", "command", "demo_command"):
                assert action.help, f"{p.prog} {action.option_strings or action.dest}: no help"


def test_teleop_without_a_display_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(
        [*PRIAMOS, "demo", "teleop", "--task", "corner_t", "--out", str(tmp_path / "t.hdf5")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().count("\n") == 0 and "needs a display" in proc.stderr
    assert "priamos demo record" in proc.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_stale_temp_files_of_a_dead_writer_are_removed(tmp_path):
    from priamos.experiments.runs.paths import remove_stale_temps

    out = tmp_path / "x.hdf5"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".x.hdf5.{dead.pid}.abc.tmp"
    live = tmp_path / f".x.hdf5.{os.getpid()}.def.tmp"
    stale.write_text("")
    live.write_text("")
    assert remove_stale_temps(out) == [stale]
    assert live.exists() and not stale.exists()


# --------------------------------------------------------------------------- interrupts


def _record_then_signal(tmp_path: Path, sig: int, overwrite: bool = False):
    out = tmp_path / "x.hdf5"
    argv = [*PRIAMOS, "demo", "record", "--task", "corner_t", "--demos", "30"]
    argv += ["--out", str(out)] + (["--overwrite"] if overwrite else [])
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60

    # Signal once the recording has started (a file on disk), not after a fixed time: on a
    # busy machine the program may still be importing after seconds.
    def started() -> bool:
        if overwrite:
            return any(p.name.endswith(".staging.tmp") for p in tmp_path.iterdir())
        return out.exists()

    while not started() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the recording ended before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err, out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_recording_keeps_every_finished_episode(tmp_path, sig):
    from priamos.data import demos

    status, err, out = _record_then_signal(tmp_path, sig)
    # On a failure, what the program said (its last lines, the progress bar's included).
    assert status == 130, err.replace("\r", "\n")[-1500:]
    last = err.strip().splitlines()[-1]  # tqdm's bar shares stderr; ours is the last line
    assert "Traceback" not in err
    kept = len(demos.load(out).episodes)
    assert last == f"interrupted: {kept} of 30 episodes kept in {out}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.hdf5"]


def test_an_interrupted_overwrite_keeps_the_old_file(demo_file, tmp_path):
    out = tmp_path / "x.hdf5"
    out.write_bytes(demo_file.read_bytes())
    status, err, _ = _record_then_signal(tmp_path, signal.SIGINT, overwrite=True)
    assert status == 130
    assert err.strip().splitlines()[-1] == (
        f"interrupted: {out} unchanged; the new recording was discarded"
    )
    assert out.read_bytes() == demo_file.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.hdf5"]


def test_an_interrupted_learn_writes_nothing(demo_file, tmp_path):
    out = tmp_path / "s.safetensors"
    proc = subprocess.Popen(
        [*PRIAMOS, "learn", str(demo_file), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Interrupt once the command is at work (its progress bar is on stderr), not after a
    # fixed time: learning may take less than a second here, or more on a busy machine.
    first = proc.stderr.read(1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    err = first + err
    if out.exists():
        pytest.skip("learning finished before the interrupt")
    assert proc.returncode == 130 and "Traceback" not in err
    assert err.strip().splitlines()[-1] == "interrupted: nothing was written"
    assert list(tmp_path.iterdir()) == []


def test_apply_writes_per_run_results(demo_file, tmp_path, capsys):
    skill = tmp_path / "s.safetensors"
    with pytest.raises(SystemExit) as e:
        cli.main(["learn", str(demo_file), "--out", str(skill)])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "legend: C_S the control function" in out
    results = tmp_path / "runs.json"
    with pytest.raises(SystemExit) as e:
        cli.main(
            [
                "apply",
                str(skill),
                "--task",
                "corner_t",
                "--starts",
                "2",
                "--max-steps",
                "5",
                "--out",
                str(results),
            ]
        )
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "outcomes:" in out
    runs = json.loads(results.read_text())["runs"]
    assert [r["seed"] for r in runs] == [100, 101]


class _DropsAnInterrupt:
    """Ctrl-C arriving while Python runs a finalizer: Python prints the KeyboardInterrupt as
    "Exception ignored" and runs on (the way an interrupt was lost in a weakref callback)."""

    def __del__(self) -> None:
        signal.raise_signal(signal.SIGINT)


@pytest.fixture
def dropped(monkeypatch) -> list[type]:
    """The exceptions Python drops (its "Exception ignored" hook), in order."""
    seen: list[type] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda info: seen.append(info.exc_type))
    return seen


def test_a_dropped_interrupt_is_raised_at_the_next_check(dropped):
    from priamos.experiments.runs import interrupts

    with interrupts.handled():
        _DropsAnInterrupt()  # its finalizer runs here, and the KeyboardInterrupt is dropped
        assert dropped == [KeyboardInterrupt]
        with pytest.raises(KeyboardInterrupt):
            interrupts.check()
        interrupts.check()  # noted once: the next unit of work goes on


def test_a_dropped_interrupt_after_the_last_check_still_ends_with_130(monkeypatch, capsys, dropped):
    from priamos.experiments.runs import interrupts

    def finishes_after_a_dropped_interrupt(argv):
        interrupts.keep("30 of 30 episodes kept in x.hdf5")
        _DropsAnInterrupt()
        return 0

    monkeypatch.setattr(cli, "run", finishes_after_a_dropped_interrupt)
    with pytest.raises(SystemExit) as exit_info:
        cli.main([])
    assert dropped == [KeyboardInterrupt]
    assert exit_info.value.code == interrupts.EXIT_STATUS
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last == "interrupted: 30 of 30 episodes kept in x.hdf5"


def test_a_command_without_a_signal_ends_as_it_says(monkeypatch):
    monkeypatch.setattr(cli, "run", lambda argv: 0)
    with pytest.raises(SystemExit) as exit_info:
        cli.main([])
    assert exit_info.value.code == 0
