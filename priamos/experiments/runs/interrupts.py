"""Ctrl-C and SIGTERM in any command: one line saying what was kept, exit status 130.

A command says what is safe on disk as it goes (`keep("3 of 10 episodes kept in x.hdf5")`);
`main` turns SIGTERM into the same KeyboardInterrupt as Ctrl-C and prints that line.

Python drops an exception raised where it cannot propagate (a weakref callback, a `__del__`,
a garbage-collector run): a KeyboardInterrupt that lands there is printed as "Exception
ignored" and the command runs on. So the handlers also note the signal, a command's loops ask
`check()` between units of work (an episode, a seed), and `main` reports a noted signal that
never surfaced as an interrupt.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager

EXIT_STATUS = 130  # 128 + SIGINT, what a shell reports for Ctrl-C

_kept: str | Callable[[], str] = "nothing was written"
_main_pid: int | None = None
_noted: int | None = None  # the last signal the handlers saw, until check() or taken()


def keep(message: str | Callable[[], str]) -> None:
    """What an interrupt now would leave on disk, said in a few words, or a function that says
    it when asked (for state that changes between two lines of the command, such as a file
    being appended to)."""
    global _kept
    _kept = message


def kept() -> str:
    return _kept() if callable(_kept) else _kept


def _terminate(signum: int, frame: object) -> None:
    global _noted
    if os.getpid() != _main_pid:
        # A forked worker (replicate's pool) dies as it would without us: quietly.
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    _noted = signum
    raise KeyboardInterrupt


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C or SIGTERM came and its KeyboardInterrupt was lost
    where Python drops exceptions; called between units of a command's work."""
    if taken():
        raise KeyboardInterrupt


def taken() -> bool:
    """Whether a signal was noted since the last call (and forget it)."""
    global _noted
    noted, _noted = _noted, None
    return noted is not None


@contextmanager
def handled() -> Iterator[None]:
    """Ctrl-C and SIGTERM raise KeyboardInterrupt in this process while the block runs (and
    are noted for `check`)."""
    global _main_pid, _kept, _noted
    _main_pid = os.getpid()
    _kept = "nothing was written"
    _noted = None
    previous = {sig: signal.signal(sig, _terminate) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def message() -> str:
    """The one line printed on an interrupt."""
    return f"interrupted: {kept()}"
