"""No process outlives a command killed with SIGKILL: rerun's web viewer under `priamos review
--web`, and Ray's local cluster (GCS, raylet, its agents, its workers) under a `--backend ray`
run. Real processes: each test starts the command, waits until its children are up, kills the
command with -9, and looks for what is left (the local pool's workers:
test_pool.py)."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from priamos.experiments import rerun_files as recordings
from priamos.experiments.runs.child_processes import LOOK_S, ChildReaper

ROOT = Path(__file__).parents[2]
GONE_WITHIN_S = 10  # everything the command started is gone this long after its SIGKILL


def _stat(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command name (state first), or None."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _identity(pid: int) -> tuple[int, str] | None:
    """(pid, start time): a pid the system has not reused since, while alive and no zombie."""
    fields = _stat(pid)
    if fields is None or fields[0] in ("Z", "X"):
        return None
    return pid, fields[19]


def _descendants(pid: int) -> set[tuple[int, str]]:
    """The identities of every live process under `pid`."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        fields = _stat(int(stat.parent.name))
        if fields is not None:
            children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            identity = _identity(child)
            if identity is not None:
                found.add(identity)
                todo.append(child)
    return found


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _alive(processes: set[tuple[int, str]]) -> set[tuple[int, str]]:
    return {p for p in processes if _identity(p[0]) == p}


def _listening(port: int) -> bool:
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.rsplit(":", 1)[1], 16) == port:
                return True
    return False


def _kill(processes: set[tuple[int, str]]) -> None:
    """SIGKILL what is left, so that a failing test leaves nothing behind either."""
    for pid, _ in _alive(processes):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def _wait_until(condition, seconds: float, step: float = 0.1) -> float:
    """Poll `condition` until it holds or `seconds` pass; the seconds it took (inf: never)."""
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        if condition():
            return time.monotonic() - start
        time.sleep(step)
    return float("inf")


def test_closing_the_reaper_ends_the_marked_processes_and_their_children_only():
    reaper = ChildReaper()
    # A marked shell whose child clears its environment: found as the marked one's child.
    shell = "env -i sleep 60 & wait"
    marked = subprocess.Popen(["sh", "-c", shell], env=reaper.env(), start_new_session=True)
    other = subprocess.Popen(["sleep", "60"])
    try:
        assert _wait_until(lambda: len(_descendants(marked.pid)) == 1, 10) < 10
        ended = {_identity(marked.pid), *_descendants(marked.pid)}
        time.sleep(2 * LOOK_S)  # the watchdog has looked
        start = time.monotonic()
        reaper.close()
        print(f"closed in {time.monotonic() - start:.2f} s")
        assert marked.wait(5) == -signal.SIGKILL
        assert _wait_until(lambda: not _alive(ended), 5) < 5
        assert reaper.watchdog is None and other.poll() is None
    finally:
        reaper.close()
        for process in (marked, other):
            process.kill()
            process.wait()


def test_the_web_viewer_ends_with_a_killed_review(tmp_path):
    from priamos.data import rerun_log
    from priamos.sim.scene_geometry import top_view

    poses = np.column_stack([np.zeros(3), np.linspace(1.2, 1.6, 3), np.full(3, np.pi / 2)])
    rerun_log.log_trial(
        tmp_path / "rerun" / "1" / "0" / "trial_1.rrd",
        top_view("corner_l"),
        poses,
        np.full((3, 24), 5.0),
    )
    web = recordings.free_port("127.0.0.1")
    printed = tmp_path / "printed.txt"
    argv = ["review", str(tmp_path), "--web", "--port", str(web)]
    with printed.open("w") as out:
        review = subprocess.Popen(
            [sys.executable, "-m", "priamos.cli.main", *argv],
            cwd=ROOT,
            stdout=out,
            stderr=subprocess.STDOUT,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
    started: set[tuple[int, str]] = set()
    try:
        address = re.compile(r"serving rerun's web viewer at \S+%3A(\d+)%2Fproxy")
        assert _wait_until(lambda: address.search(printed.read_text()), 60) < 60, (
            printed.read_text()
        )
        grpc = int(address.search(printed.read_text()).group(1))
        assert _wait_until(lambda: _listening(web) and _listening(grpc), 60) < 60
        assert review.poll() is None
        started = _descendants(review.pid)
        assert any("rerun" in _cmdline(pid) for pid, _ in started)
        os.kill(review.pid, signal.SIGKILL)
        review.wait()
        took = _wait_until(
            lambda: not _alive(started) and not _listening(web) and not _listening(grpc),
            GONE_WITHIN_S,
        )
        left = {pid: _cmdline(pid) for pid, _ in _alive(started)}
        assert took <= GONE_WITHIN_S, f"left {GONE_WITHIN_S} s after kill -9: {left}"
        print(f"nothing left {took:.2f} s after kill -9 of review")
        assert recordings.port_free("127.0.0.1", web) and recordings.port_free("127.0.0.1", grpc)
    finally:
        review.kill()
        review.wait()
        _kill(started)


_RAY_DRIVER = """
import time
from priamos.experiments.runs.backends import Backend, run_tasks

if __name__ == "__main__":
    for outcome in run_tasks(time.sleep, {k: (600,) for k in range(2)}, Backend("ray", 1)):
        pass
"""

# The processes of a local Ray: the driver's children, and the raylet's (whose agents retitle
# themselves once started).
_RAY_PARTS = (
    ("gcs_server",),
    ("raylet",),
    ("dashboard/agent.py", "ray::DashboardAgent"),
    ("runtime_env/agent/main.py", "ray::RuntimeEnvAgent"),
)


def test_a_local_ray_ends_with_a_killed_driver(tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")
    script = tmp_path / "driver.py"
    script.write_text(_RAY_DRIVER)
    driver = subprocess.Popen([sys.executable, str(script)], cwd=ROOT)
    started: set[tuple[int, str]] = set()

    def up() -> bool:
        nonlocal started
        started = _descendants(driver.pid)
        lines = [_cmdline(pid) for pid, _ in started]
        parts = all(any(name in line for line in lines for name in part) for part in _RAY_PARTS)
        return parts and any("ray::timed_call" in line for line in lines)  # a task runs

    try:
        assert _wait_until(up, 120, step=0.5) < 120, "Ray did not start within 120 s"
        assert driver.poll() is None
        sessions = {
            m.group(1)
            for pid, _ in started
            if (m := re.search(r"--session[-_]dir=(\S+)", _cmdline(pid)))
        }
        assert len(sessions) == 1, sessions
        (session,) = sessions

        def of_the_session() -> set[tuple[int, str]]:
            found = set()
            for entry in Path("/proc").glob("[0-9]*"):
                identity = _identity(int(entry.name))
                if identity and session in _cmdline(identity[0]):
                    found.add(identity)
            return found

        started |= of_the_session()
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait()
        took = _wait_until(lambda: not _alive(started) and not of_the_session(), GONE_WITHIN_S)
        left = {pid: _cmdline(pid)[:120] for pid, _ in _alive(started) | of_the_session()}
        assert took <= GONE_WITHIN_S, f"left {GONE_WITHIN_S} s after kill -9: {left}"
        print(f"nothing left {took:.2f} s after kill -9 of the Ray driver")
    finally:
        driver.kill()
        driver.wait()
        _kill(started)
