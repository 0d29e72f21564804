"""A window to drive or watch a suite task's robot in: MuJoCo's viewer, set up for a person.

MuJoCo's passive viewer (`mujoco.viewer.launch_passive`) opens on a free camera wherever the
model's statistics put it, with its two side panels over most of the window and nothing on
screen about what a program's keys do. `open_viewer` sets it up for driving instead:

* the side panels hidden (Tab and Shift+Tab show them, as always in MuJoCo's viewer);
* at least `MIN_WINDOW` pixels where the screen allows (MuJoCo makes it two thirds of the screen);
* a view one can drive from: a camera that follows the robot from behind and turns with it, so
  that "forward" is up the screen, or the scene's `top` camera; the period key switches;
* text overlaid on the scene (`TaskViewer.set_overlay`), and the sonar beams drawn the way
  `priamos.sim.window.render` draws them in the pictures (`TaskViewer.set_readings`).

`priamos demo teleop` uses it (`priamos.sim.window.teleop`); anything else that lets a person watch
or steer an episode, such as interactive refinement, opens the same window with `open_viewer`.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import dataclasses
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import mujoco
import numpy as np

from priamos.sim.lookup import ROBOT_BODY, name_id, raw
from priamos.sim.pose import get_pose
from priamos.sim.window.render import beam_drawer

VIEWS = ("follow", "top")
KEY_VIEW = 46  # period (GLFW code): MuJoCo's viewer binds nothing to it
MIN_WINDOW = (1280, 800)

# Corners of the window for overlay text, as MuJoCo's mjr_overlay places it.
CORNERS = {
    "top left": mujoco.mjtGridPos.mjGRID_TOPLEFT,
    "top right": mujoco.mjtGridPos.mjGRID_TOPRIGHT,
    "bottom left": mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
    "bottom right": mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT,
}


@dataclasses.dataclass(frozen=True)
class FollowCamera:
    """Where the following camera sits: behind the robot, looking down at it."""

    distance: float = 7.0  # m from the robot's centre of mass
    elevation_deg: float = -58.0  # below the horizon

    def __post_init__(self) -> None:
        if not (np.isfinite(self.distance) and self.distance > 0):
            raise ValueError(f"FollowCamera.distance must be positive, got {self.distance}")
        if not -90.0 <= self.elevation_deg < 0.0:
            raise ValueError(
                f"FollowCamera.elevation_deg must be in [-90, 0), got {self.elevation_deg}"
            )


@dataclasses.dataclass(frozen=True)
class OverlayText:
    """One block of text in a corner of the window: two columns, as mjr_overlay draws them."""

    corner: str
    left: str
    right: str = ""
    big: bool = False  # MuJoCo's big font, for what the person must read at a glance

    def __post_init__(self) -> None:
        if self.corner not in CORNERS:
            raise ValueError(
                f"OverlayText.corner must be one of {list(CORNERS)}, got {self.corner!r}"
            )


class TaskViewer:
    """An open viewer window on one physics; see `open_viewer`."""

    def __init__(self, physics: Any, view: str, follow: FollowCamera) -> None:
        if view not in VIEWS:
            raise ValueError(f"view must be one of {list(VIEWS)}, got {view!r}")
        self.physics = physics
        self.follow = follow
        self.handle: Any = None  # mujoco.viewer.Handle, set once the window is open
        self._view = view
        self._view_changed = True
        self._readings: np.ndarray | None = None
        self._texts: list[tuple[int, int, str, str]] | None = None
        model, _ = raw(physics)
        self._robot = name_id(model, mujoco.mjtObj.mjOBJ_BODY, ROBOT_BODY)
        self._top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top")

    @property
    def view(self) -> str:
        """The current view: "follow" or "top"."""
        return self._view

    def next_view(self) -> str:
        """Switch to the next view (from the next `sync` on); returns its name."""
        self._view = VIEWS[(VIEWS.index(self._view) + 1) % len(VIEWS)]
        self._view_changed = True
        return self._view

    def set_overlay(self, texts: Sequence[OverlayText]) -> None:
        """Text to show from the next `sync` on (replaces what was shown)."""
        font = mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtFont.mjFONT_BIG
        self._texts = [(font[t.big], CORNERS[t.corner], t.left, t.right) for t in texts]

    def set_readings(self, readings: np.ndarray | None, sensor: str = "sonar") -> None:
        """Readings (24,) of `sensor` ("sonar" or "laser") to draw as beams from the next
        `sync` on; None draws none."""
        self._readings = None if readings is None else np.array(readings, dtype=float)
        self._sensor = sensor

    def is_running(self) -> bool:
        """False once the person has closed the window."""
        return self.handle is not None and self.handle.is_running()

    def sync(self) -> None:
        """Show the physics' current state, with the camera, beams and text set so far."""
        if not self.is_running():
            return
        with self.handle.lock():
            self._place_camera(self.handle.cam)
        scene = self.handle.user_scn
        scene.ngeom = 0
        if self._readings is not None:
            beam_drawer(self._readings, getattr(self, "_sensor", "sonar"))(self.physics, scene)
        if self._texts is not None:
            self.handle.set_texts(self._texts)
            self._texts = None
        self.handle.sync()

    def _place_camera(self, cam: mujoco.MjvCamera) -> None:
        if self._view == "top" and self._top >= 0:
            if self._view_changed:  # then leave it to the person (mouse, [ and ] keys)
                cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
                cam.fixedcamid = self._top
        else:
            # MuJoCo's Escape frees the camera: follow again at once, keeping the person's zoom.
            if self._view_changed or cam.type != mujoco.mjtCamera.mjCAMERA_TRACKING:
                cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
                cam.trackbodyid = self._robot
            if self._view_changed:
                cam.distance = self.follow.distance
                cam.elevation = self.follow.elevation_deg
            # Behind the robot, turning with it: "forward" stays up the screen.
            cam.azimuth = float(np.rad2deg(get_pose(self.physics)[2]))
        self._view_changed = False


@contextlib.contextmanager
def open_viewer(
    env: Any,
    *,
    key_callback: Callable[[int], None] | None = None,
    view: str = "follow",
    follow: FollowCamera | None = None,
    min_window: tuple[int, int] = MIN_WINDOW,
) -> Iterator[TaskViewer]:
    """Open a viewer window on a suite environment's physics (needs a display).

    `key_callback(keycode)` gets every key pressed in the window (GLFW key codes) except the
    view key, and runs on the viewer's thread: it should only record what was asked. The
    window closes when the block ends. The caller steps the environment and calls `sync()`.
    """
    import mujoco.viewer

    physics = env.physics
    viewer = TaskViewer(physics, view, follow or FollowCamera())

    def on_key(keycode: int) -> None:
        if keycode == KEY_VIEW:
            viewer.next_view()
        elif key_callback is not None:
            key_callback(keycode)

    model, data = raw(physics)
    before = set(threading.enumerate())
    handle = mujoco.viewer.launch_passive(
        model, data, key_callback=on_key, show_left_ui=False, show_right_ui=False
    )
    window_threads = [t for t in threading.enumerate() if t not in before]
    viewer.handle = handle
    try:
        _grow_window(min_window)
        viewer.sync()
        yield viewer
    finally:
        handle.close()
        # Let the window's thread finish with GLFW before the interpreter may exit.
        for thread in window_threads:
            thread.join(timeout=5.0)


def _grow_window(size: tuple[int, int], timeout: float = 2.0) -> bool:
    """Grow this process's MuJoCo window to at least `size`, within the screen.

    GLFW offers no way to reach the viewer's window from Python, so this asks the X server
    directly; it does nothing (and returns False) without an X display.
    """
    library = ctypes.util.find_library("X11")
    if not library or not os.environ.get("DISPLAY"):
        return False
    x11 = _x11(library)
    display = x11.XOpenDisplay(None)
    if not display:
        return False
    try:
        deadline = time.monotonic() + timeout
        while True:
            window = _find_window(x11, display, os.getpid())
            if window or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        if not window:
            return False
        x, y, width, height, parent = _geometry(x11, display, window)
        screen_w, screen_h = x11.XDisplayWidth(display, 0), x11.XDisplayHeight(display, 0)
        new_w = min(max(width, size[0]), screen_w)
        new_h = min(max(height, size[1]), screen_h)
        if (new_w, new_h) == (width, height):
            return True
        if parent == x11.XDefaultRootWindow(display):  # no window manager: keep it on screen
            x, y = max(0, min(x, screen_w - new_w)), max(0, min(y, screen_h - new_h))
            x11.XMoveResizeWindow(display, window, x, y, new_w, new_h)
        else:
            x11.XResizeWindow(display, window, new_w, new_h)
        x11.XSync(display, 0)
        return True
    finally:
        x11.XCloseDisplay(display)


def _x11(library: str) -> ctypes.CDLL:
    x11 = ctypes.CDLL(library)
    ptr, ulong, uint = ctypes.c_void_p, ctypes.c_ulong, ctypes.c_uint
    x11.XOpenDisplay.restype = ptr
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XCloseDisplay.argtypes = [ptr]
    x11.XDefaultRootWindow.restype = ulong
    x11.XDefaultRootWindow.argtypes = [ptr]
    x11.XDisplayWidth.argtypes = x11.XDisplayHeight.argtypes = [ptr, ctypes.c_int]
    x11.XInternAtom.restype = ulong
    x11.XInternAtom.argtypes = [ptr, ctypes.c_char_p, ctypes.c_int]
    x11.XQueryTree.argtypes = [ptr, ulong, *[ctypes.POINTER(t) for t in (ulong, ulong, ptr, uint)]]
    x11.XFetchName.argtypes = [ptr, ulong, ctypes.POINTER(ptr)]
    x11.XGetWindowProperty.argtypes = [
        ptr,
        ulong,
        ulong,
        ctypes.c_long,
        ctypes.c_long,
        ctypes.c_int,
        ulong,
        ctypes.POINTER(ulong),
        ctypes.POINTER(ctypes.c_int),
        ctypes.POINTER(ulong),
        ctypes.POINTER(ulong),
        ctypes.POINTER(ptr),
    ]
    x11.XGetGeometry.argtypes = [
        ptr,
        ulong,
        ctypes.POINTER(ulong),
        *[ctypes.POINTER(ctypes.c_int)] * 2,
        *[ctypes.POINTER(uint)] * 4,
    ]
    x11.XMoveResizeWindow.argtypes = [ptr, ulong, ctypes.c_int, ctypes.c_int, uint, uint]
    x11.XResizeWindow.argtypes = [ptr, ulong, uint, uint]
    x11.XSync.argtypes = [ptr, ctypes.c_int]
    x11.XFree.argtypes = [ptr]
    return x11


def _find_window(x11: ctypes.CDLL, display: int, pid: int) -> int:
    """The first window titled "MuJoCo..." that process `pid` owns (0 if none yet)."""
    pid_atom = x11.XInternAtom(display, b"_NET_WM_PID", 1)
    stack = [x11.XDefaultRootWindow(display)]
    while stack:
        window = stack.pop()
        name = ctypes.c_void_p()
        if x11.XFetchName(display, window, ctypes.byref(name)) and name.value:
            title = ctypes.string_at(name.value)
            x11.XFree(name)
            owner = _window_pid(x11, display, window, pid_atom)
            if title.startswith(b"MuJoCo") and owner in (pid, None):
                return window
        root, parent, nchildren = ctypes.c_ulong(), ctypes.c_ulong(), ctypes.c_uint()
        children = ctypes.c_void_p()
        refs = map(ctypes.byref, (root, parent, children, nchildren))
        if x11.XQueryTree(display, window, *refs) and children.value:
            array = ctypes.cast(children, ctypes.POINTER(ctypes.c_ulong))
            stack.extend(array[i] for i in range(nchildren.value))
            x11.XFree(children)
    return 0


def _window_pid(x11: ctypes.CDLL, display: int, window: int, pid_atom: int) -> int | None:
    if not pid_atom:
        return None
    kind, fmt = ctypes.c_ulong(), ctypes.c_int()
    nitems, after, prop = ctypes.c_ulong(), ctypes.c_ulong(), ctypes.c_void_p()
    status = x11.XGetWindowProperty(
        display, window, pid_atom, 0, 1, 0, 6, *map(ctypes.byref, (kind, fmt, nitems, after, prop))
    )  # 6: XA_CARDINAL
    if status != 0 or not prop.value:
        return None
    pid = ctypes.cast(prop, ctypes.POINTER(ctypes.c_ulong))[0] if nitems.value else None
    x11.XFree(prop)
    return pid


def _geometry(x11: ctypes.CDLL, display: int, window: int) -> tuple[int, int, int, int, int]:
    """(x, y, width, height, parent) of a window, x and y relative to its parent."""
    root, x, y = ctypes.c_ulong(), ctypes.c_int(), ctypes.c_int()
    width, height, border, depth = (ctypes.c_uint() for _ in range(4))
    x11.XGetGeometry(
        display, window, *map(ctypes.byref, (root, x, y, width, height, border, depth))
    )
    parent, children, nchildren = ctypes.c_ulong(), ctypes.c_void_p(), ctypes.c_uint()
    if (
        x11.XQueryTree(display, window, *map(ctypes.byref, (root, parent, children, nchildren)))
        and children.value
    ):
        x11.XFree(children)
    return x.value, y.value, width.value, height.value, parent.value
