"""Child processes that end with the command, SIGKILL of the command included.

No handler runs when a process is killed with SIGKILL, so a command cannot stop its children
itself. Those it starts directly could be told to die with it (Linux's
`prctl(PR_SET_PDEATHSIG)`, which Ray already uses for its GCS and raylet, or a thread that
watches the parent, as the local pool's workers do: `priamos.experiments.runs.pool.watch_parent`),
but that
reaches one generation only, and the processes that outlived a killed command were
grandchildren: rerun's viewer, started by the `rerun` launcher script (a Python process that
waits for it), and Ray's agents and workers, started by the raylet, which poll it and then wait
for a dead GCS for 30 to 75 s.

So a `ChildReaper` marks the processes it is to end, and keeps a watchdog that ends them:

- The mark is an environment variable of a name unique to the reaper. A process started with
  it passes it to its children, whatever their session, process group or parent after a
  reparenting; a process that merely reuses a pid does not have it.
- The watchdog is a small stdlib-only Python process (this file run as a script) in a session
  of its own, so that Ctrl-C or a hang-up sent to the terminal's process group leaves it to do
  its work. Every `LOOK_S` it notes the marked processes and every process under one of them,
  by pid and start time: a process that retitles itself (Ray's agents do) overwrites the
  environment /proc shows, and is found as the child of the marked raylet that started it.
- It reads a pipe whose only writer is the command. The kernel closes that end when the
  command ends in any way, so the watchdog reads end-of-file at once (no polling interval for
  the death itself); it then sends SIGKILL to every process it noted that still runs, and to
  their children, until none is left, and exits. `close()` (also on leaving a `with` block)
  closes the pipe itself: the same clean-up on a normal exit, waited for.

Why not the process group: Ray starts processes in their own sessions, and no signal reaches a
group when its leader is killed. Why not the process tree alone: a process whose parent dies
is reparented at once, before a look after the death could see whose it was.

Linux reads /proc; elsewhere psutil is used if it is installed (else nothing is ended).
Escapes: a process that clears its environment, retitles itself and is orphaned within one
`LOOK_S` of starting, or that a marked process asks another service to start.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Collection, Iterator, Mapping

PROC = os.path.isdir("/proc/self")  # Linux: the processes are read from /proc
if PROC:
    psutil = None
else:  # elsewhere psutil reads them, if it is installed
    try:
        import psutil
    except ImportError:
        psutil = None

MARK_PREFIX = "PRIAMOS_CHILD_OF_"
LOOK_S = 0.5  # how often the watchdog looks for marked processes and their children
REAP_TIMEOUT_S = 10.0  # the watchdog stops looking for marked processes after this long


class ChildReaper:
    """Ends every process started with its mark when this process ends (see the module's
    docstring); `with ChildReaper() as reaper: Popen(command, env=reaper.env())`."""

    def __init__(self) -> None:
        self.name = f"{MARK_PREFIX}{os.getpid()}_{uuid.uuid4().hex}"
        self.watchdog: subprocess.Popen | None = subprocess.Popen(
            [sys.executable, "-I", os.path.abspath(__file__), self.name, str(os.getpid())],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            start_new_session=True,
            env={k: v for k, v in os.environ.items() if not k.startswith(MARK_PREFIX)},
        )

    def env(self, base: Mapping[str, str] | None = None) -> dict[str, str]:
        """`base` (default: this process's environment) with the mark added."""
        return {**(os.environ if base is None else base), self.name: "1"}

    @contextlib.contextmanager
    def marking(self) -> Iterator[None]:
        """Within the block, this process's environment carries the mark, so that processes a
        library starts (e.g. `ray.init`) and all their descendants are marked."""
        os.environ[self.name] = "1"
        try:
            yield
        finally:
            os.environ.pop(self.name, None)

    def close(self) -> None:
        """End every marked process now, and the watchdog."""
        watchdog, self.watchdog = self.watchdog, None
        if watchdog is None:
            return
        watchdog.stdin.close()
        try:
            watchdog.wait(timeout=REAP_TIMEOUT_S + 5)
        except subprocess.TimeoutExpired:
            watchdog.kill()
            watchdog.wait()

    def __enter__(self) -> ChildReaper:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def processes() -> dict[int, tuple[int, float]]:
    """Every live process (zombies left out): pid -> (parent pid, start time)."""
    table: dict[int, tuple[int, float]] = {}
    if PROC:
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue  # gone meanwhile
            if fields[0] not in ("Z", "X"):
                table[int(entry)] = (int(fields[1]), float(fields[19]))
        return table
    if psutil is None:
        return table
    for process in psutil.process_iter(["ppid", "create_time", "status"]):
        info = process.info
        if info["ppid"] is not None and info["status"] != psutil.STATUS_ZOMBIE:
            table[process.pid] = (info["ppid"], info["create_time"])
    return table


def has_mark(pid: int, name: str) -> bool:
    """Whether the environment `pid` started with has the variable `name`."""
    if PROC:
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                variables = f.read().split(b"\0")
        except OSError:  # gone, or another user's
            return False
        return any(v.startswith(f"{name}=".encode()) for v in variables)
    if psutil is None:
        return False
    try:
        return name in psutil.Process(pid).environ()
    except psutil.Error:
        return False


class Tracker:
    """The processes a watchdog is to end: those with the mark `name`, and every process seen
    under one of them. A process that retitles itself (Ray's agents do) overwrites the
    environment /proc shows, so a mark alone would miss it; looking regularly finds it as a
    child of the marked process that started it, before that one ends and it is reparented."""

    def __init__(self, name: str, spare: Collection[int] = ()) -> None:
        self.name = name
        self.spare = set(spare)
        self.checked: dict[int, float] = {}  # pid -> start time, of processes already looked at
        self.tracked: dict[int, float] = {}  # pid -> start time, of processes to end

    def look(self) -> set[int]:
        """Update what is tracked from the processes now; the pids of those alive."""
        table = processes()
        for pid, (_, start) in table.items():
            if self.checked.get(pid) != start:
                self.checked[pid] = start
                if pid not in self.spare and has_mark(pid, self.name):
                    self.tracked[pid] = start
        children: dict[int, list[int]] = {}
        for pid, (parent, _) in table.items():
            children.setdefault(parent, []).append(pid)
        alive = {pid for pid, start in self.tracked.items() if table.get(pid, (0, 0.0))[1] == start}
        todo = list(alive)
        while todo:
            for child in children.get(todo.pop(), []):
                if child not in alive and child not in self.spare:
                    self.tracked[child] = table[child][1]
                    alive.add(child)
                    todo.append(child)
        self.checked = {pid: start for pid, start in self.checked.items() if pid in table}
        self.tracked = {pid: start for pid, start in self.tracked.items() if pid in alive}
        return alive

    def reap(self, timeout: float = REAP_TIMEOUT_S) -> int:
        """SIGKILL every tracked process until none is left, or for `timeout` seconds; how many
        were killed. One may start another between a look and the kill, so it looks again
        until a look finds none."""
        killed: set[int] = set()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            alive = self.look()
            if not alive:
                break
            for pid in alive:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.kill(pid, signal.SIGKILL)
            killed |= alive
            time.sleep(0.05)
        return len(killed)


def _watch(name: str, parent: int) -> None:
    """The watchdog: look at the processes every `LOOK_S` until end-of-file on stdin (the
    command has ended, or closed it), then end every tracked process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    tracker = Tracker(name, {os.getpid(), parent})
    while True:
        tracker.look()
        readable, _, _ = select.select([0], [], [], LOOK_S)
        if readable and not os.read(0, 4096):
            break
    tracker.reap()


if __name__ == "__main__":
    _watch(sys.argv[1], int(sys.argv[2]))
