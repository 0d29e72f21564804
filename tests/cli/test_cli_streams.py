"""The command line's standard streams: a reader that goes away early (`priamos demo show FILE |
head -1`) is not an error; questions with no one to read them are refused before any step."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys

import pytest

from priamos.experiments.suite_skills import learn_from_files
from priamos.sim.demo_recording import record


@pytest.fixture(scope="module")
def docking(tmp_path_factory):
    folder = tmp_path_factory.mktemp("streams")
    demos = folder / "d.hdf5"
    list(record("docking", 2, 0, demos))
    skill, *_ = learn_from_files([demos])
    skill.save(folder / "s.safetensors")
    return folder


def test_a_closed_pipe_ends_quietly(docking):
    show = subprocess.Popen(
        [sys.executable, "-m", "priamos.cli.main", "demo", "show", str(docking / "d.hdf5")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    # The reader leaves before the command writes its first line (it takes a second to start).
    show.stdout.close()
    err = show.stderr.read().decode()
    assert show.wait(timeout=60) == 141, err  # 128 + SIGPIPE, as a shell's writers end
    assert "Broken pipe" not in err and "Traceback" not in err


def test_interactive_refinement_without_a_terminal_is_refused_before_any_step(docking):
    out = docking / "refined.safetensors"
    command = [
        sys.executable, "-m", "priamos.cli.main", "refine", str(docking / "s.safetensors"),
        "--task", "docking", "--trials", "1", "--interactive", "--out", str(out),
    ]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run(
        ["bash", "-c", shlex.join(command) + " <&-"], capture_output=True, text=True, env=env
    )
    assert done.returncode == 1, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert "--interactive: no display and no terminal input (stdin is closed)" in line
    assert not out.exists()
