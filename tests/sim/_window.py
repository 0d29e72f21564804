"""What the window tests share: a virtual X display, xdotool, screenshots, and a command whose
printed lines a test waits for (the state it needs, never a number of seconds)."""

from __future__ import annotations

import contextlib
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

MISSING = [tool for tool in ("Xvfb", "xdotool") if shutil.which(tool) is None]
SCREEN = (1280, 900)  # smaller than MIN_WINDOW's height allows at MuJoCo's two thirds
# How long a state may take to come at most: long enough for a machine busy with other work,
# short enough that a hung window fails the test instead of the CI run.
PATIENCE = 180.0


@contextlib.contextmanager
def virtual_display() -> Iterator[str]:
    """A fresh virtual display (its number chosen by Xvfb); yields ":N"."""
    if MISSING:
        pytest.skip(
            f"the window test needs {' and '.join(MISSING)} "
            "(Debian: apt-get install xvfb xdotool; .ci/run installs them)"
        )
    read, write = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", f"{SCREEN[0]}x{SCREEN[1]}x24"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        server.kill()
        pytest.fail("Xvfb did not start")
    try:
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(timeout=10)


def xdotool(display: str, *args: str) -> str:
    result = subprocess.run(
        ["xdotool", *args],
        env={**os.environ, "DISPLAY": display},
        capture_output=True,
        text=True,
        timeout=30,
    )
    return result.stdout.strip()


def screenshot(display: str, window: str, path) -> np.ndarray:
    """The window's pixels (height, width, 3) as the X server shows them, also saved to `path`."""
    from PIL import ImageGrab

    geometry = dict(
        line.split("=") for line in xdotool(display, "getwindowgeometry", "--shell", window).split()
    )
    x, y, w, h = (int(geometry[k]) for k in ("X", "Y", "WIDTH", "HEIGHT"))
    image = ImageGrab.grab(bbox=(x, y, x + w, y + h), xdisplay=display)
    image.save(path)
    return np.asarray(image.convert("RGB"))


def until(condition: Callable[[], object], what: str, patience: float = PATIENCE):
    """Poll `condition` until it returns anything but None or False (returned); fail naming
    `what`."""
    deadline = time.monotonic() + patience
    while True:
        value = condition()
        if value is not None and value is not False:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"waited {patience:.0f} s for {what}")
        time.sleep(0.1)


class App:
    """`priamos ARGS` on a virtual display, as on a person's desktop; its lines read as they
    come."""

    def __init__(self, display: str, *argv: str) -> None:
        env = {**os.environ, "DISPLAY": display, "PYTHONUNBUFFERED": "1"}
        env.pop("MUJOCO_GL", None)  # a desktop has a GL of its own
        self.display = display
        self.process = subprocess.Popen(
            [sys.executable, "-m", "priamos.cli.main", *argv],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.lines: list[str] = []
        self._new: queue.SimpleQueue[str | None] = queue.SimpleQueue()
        threading.Thread(target=self._read, daemon=True).start()
        self.window = ""

    def _read(self) -> None:
        for line in self.process.stdout:
            self._new.put(line.rstrip("\n"))
        self._new.put(None)

    def wait_for(self, pattern: str, patience: float = PATIENCE) -> re.Match:
        """The next printed line that matches the regular expression `pattern`."""
        deadline = time.monotonic() + patience
        while True:
            try:
                line = self._new.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                line = ""
            if line is None or (not line and time.monotonic() > deadline):
                tail = "\n".join(self.lines[-30:])
                why = "the command ended" if line is None else f"waited {patience:.0f} s"
                pytest.fail(f"{why} before a line matching {pattern!r}; its last lines:\n{tail}")
            if line:
                self.lines.append(line)
                found = re.search(pattern, line)
                if found:
                    return found

    def find_window(self) -> str:
        window = xdotool(self.display, "search", "--sync", "--name", "MuJoCo")
        assert window, "no MuJoCo window appeared"
        self.window = window.split()[0]
        return self.window

    def press(self, *keys: str) -> None:
        xdotool(self.display, "key", "--window", self.window, *keys)

    def finish(self, patience: float = PATIENCE) -> str:
        """Wait for the command to end; all it printed."""
        self.process.wait(timeout=patience)
        while True:
            line = self._new.get(timeout=10)
            if line is None:
                break
            self.lines.append(line)
        return "\n".join(self.lines)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
