"""A reader that goes away early (`priamos demo show FILE | head -1`) is not an error."""

from __future__ import annotations

import subprocess
import sys

from priamos_mj.recording import record


def test_a_closed_pipe_ends_quietly(tmp_path):
    path = tmp_path / "d.hdf5"
    list(record("docking", 1, 0, path))
    show = subprocess.Popen(
        [sys.executable, "-m", "experiments.cli", "demo", "show", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    # The reader leaves before the command writes its first line (it takes a second to start).
    show.stdout.close()
    err = show.stderr.read().decode()
    assert show.wait(timeout=60) == 141, err  # 128 + SIGPIPE, as a shell's writers end
    assert "Broken pipe" not in err and "Traceback" not in err
