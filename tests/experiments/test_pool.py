"""The worker pool: workers do not outlive a main process killed with SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

_MAIN = """
import sys, time
from priamos.experiments.runs.pool import run_pool

def main():
    run_pool(time.sleep, {k: (60,) for k in range(2)}, 2, lambda key, future: None)

if __name__ == "__main__":
    main()
"""


def _children(pid: int) -> set[int]:
    found = set()
    for status in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = status.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(status.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited; only its parent's wait is missing


def test_workers_exit_when_the_main_process_is_killed(tmp_path):
    script = tmp_path / "main.py"
    script.write_text(_MAIN)
    main = subprocess.Popen([sys.executable, str(script)], cwd=Path(__file__).parents[2])
    try:
        deadline = time.monotonic() + 60
        while len(_children(main.pid)) < 3:  # the resource tracker and two workers
            assert time.monotonic() < deadline and main.poll() is None
            time.sleep(0.2)
        time.sleep(3)  # the workers have imported torch and run their initializer
        children = _children(main.pid)
        os.kill(main.pid, signal.SIGKILL)
        main.wait()
        deadline = time.monotonic() + 5
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = [c for c in children if _alive(c)]
        for c in left:
            os.kill(c, signal.SIGKILL)
        assert not left, f"processes {left} outlived their main process"
    finally:
        main.kill()
