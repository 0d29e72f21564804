"""Ctrl-C and SIGTERM in any command: one line saying what was kept, exit status 130.

A command says what is safe on disk as it goes (`keep("3 of 10 episodes kept in x.hdf5")`);
`main` turns SIGTERM into the same KeyboardInterrupt as Ctrl-C and prints that line.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager

EXIT_STATUS = 130  # 128 + SIGINT, what a shell reports for Ctrl-C

_kept: str | Callable[[], str] = "nothing was written"
_main_pid: int | None = None


def keep(message: str | Callable[[], str]) -> None:
    """What an interrupt now would leave on disk, said in a few words, or a function that says
    it when asked (for state that changes between two lines of the command, such as a file
    being appended to)."""
    global _kept
    _kept = message


def kept() -> str:
    return _kept() if callable(_kept) else _kept


def _terminate(signum: int, frame: object) -> None:
    if os.getpid() != _main_pid:
        # A forked worker (replicate's pool) dies as it would without us: quietly.
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    raise KeyboardInterrupt


@contextmanager
def handled() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt in this process while the block runs."""
    global _main_pid, _kept
    _main_pid = os.getpid()
    _kept = "nothing was written"
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def message() -> str:
    """The one line printed on an interrupt."""
    return f"interrupted: {kept()}"
