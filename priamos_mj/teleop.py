"""Keyboard driving for a real person: bang-bang keys, recorded at the sample period.

Keys (GLFW key codes, as MuJoCo's viewer reports them):
  Up / Down      forward / backward by the current step
  Left / Right   sideways left / right
  Q / E          turn left / right
  1 / 2 / 3      small / medium / large steps
  Space          wait one sample (an explicit null action)
  Enter          end the run and keep it       Backspace   end the run and discard it
  Escape         stop driving
Each sample period executes the last movement key pressed during it (none: a null action).
`TeleopSession` holds all of that logic and is tested headlessly with scripted key presses;
`run_viewer` only connects it to MuJoCo's interactive viewer.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from priamos_mj import demos
from priamos_mj.operator import OperatorConfig
from priamos_mj.recording import EpisodeBuffer, demonstration_env
from priamos_mj.sonar import sensor_layout

# GLFW key codes.
KEY_SPACE, KEY_ESCAPE, KEY_ENTER, KEY_BACKSPACE = 32, 256, 257, 259
KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 262, 263, 264, 265
KEY_1, KEY_2, KEY_3, KEY_Q, KEY_E = 49, 50, 51, 81, 69

# Unit directions of the movement keys in (Dx, Dy, Dalpha).
MOVES = {
    KEY_UP: (1, 0, 0),
    KEY_DOWN: (-1, 0, 0),
    KEY_LEFT: (0, 1, 0),
    KEY_RIGHT: (0, -1, 0),
    KEY_Q: (0, 0, 1),
    KEY_E: (0, 0, -1),
    KEY_SPACE: (0, 0, 0),
}
SPEEDS = {KEY_1: 0, KEY_2: 1, KEY_3: 2}


@dataclasses.dataclass(frozen=True)
class KeyConfig:
    """Step sizes per speed level: translation in m, rotation in degrees."""

    translation_steps: tuple[float, float, float] = (0.05, 0.1, 0.2)
    rotation_steps_deg: tuple[float, float, float] = (5.0, 10.0, 20.0)
    initial_speed: int = 1


class TeleopSession:
    """The state of a keyboard demonstration: keys in, samples and kept episodes out."""

    def __init__(
        self,
        task: str,
        seed: int,
        out: str | Path,
        *,
        overwrite: bool = False,
        keys: KeyConfig | None = None,
        operator: OperatorConfig | None = None,
    ) -> None:
        keys = keys or KeyConfig()
        self.task, self.seed, self.keys = task, seed, keys
        self.operator = operator or OperatorConfig()
        self.speed = keys.initial_speed
        self.runs = 0
        self.kept: list[demos.Episode] = []
        self.discarded = 0
        self.stopped = False
        self._pending: tuple[int, int, int] | None = None
        self._end: str | None = None
        self.env = demonstration_env(task, seed, self.operator)
        positions, directions = sensor_layout(self.env.physics)
        self.writer = demos.DemoWriter(
            out,
            task=task,
            seed=seed,
            sample_period=self.env.control_timestep(),
            sensor_positions=positions,
            sensor_directions=directions,
            overwrite=overwrite,
            extra_attrs={"teacher": "keyboard", "episode_seed": "one seeded stream per session"},
        )
        self.buffer = self._new_run()

    def _new_run(self) -> EpisodeBuffer:
        # Later runs start from the next poses of the environment's seeded random stream.
        self.runs += 1
        return EpisodeBuffer(self.env, self.env.reset())

    def handle_key(self, keycode: int) -> None:
        """React to one key press (called from the viewer's key callback)."""
        if keycode in MOVES:
            self._pending = MOVES[keycode]
        elif keycode in SPEEDS:
            self.speed = SPEEDS[keycode]
        elif keycode == KEY_ENTER:
            self._end = "keep"
        elif keycode == KEY_BACKSPACE:
            self._end = "discard"
        elif keycode == KEY_ESCAPE:
            self.stopped = True

    def action(self) -> np.ndarray:
        """The offset that the last movement key asks for (zeros if none)."""
        if self._pending is None:
            return np.zeros(3)
        t = self.keys.translation_steps[self.speed]
        r = np.deg2rad(self.keys.rotation_steps_deg[self.speed])
        return np.asarray(self._pending, dtype=float) * np.array([t, t, r])

    def tick(self) -> None:
        """One sample period: end the run if asked, else execute the pending key."""
        if self._end is not None:
            self._finish(keep=self._end == "keep")
            return
        timestep = self.buffer.step(self.action())
        self._pending = None
        if timestep.last():
            # A run the task ended (goal or collision) is kept only if it reached the goal.
            self._finish(keep=bool(self.buffer.episode().success))

    def _finish(self, keep: bool) -> None:
        episode = self.buffer.episode()
        if keep:
            self.writer.add(episode)
            self.kept.append(episode)
        else:
            self.discarded += 1
        self._end = None
        self._pending = None
        self.buffer = self._new_run()


def run_viewer(task: str, seed: int, out: str | Path, *, overwrite: bool = False) -> int:
    """Drive `task` in MuJoCo's interactive viewer (needs a display); returns an exit status."""
    import mujoco.viewer

    session = TeleopSession(task, seed, out, overwrite=overwrite)
    print(__doc__)
    period = session.env.control_timestep()
    physics = session.env.physics  # one environment for the session: runs share its physics
    with mujoco.viewer.launch_passive(
        physics.model.ptr, physics.data.ptr, key_callback=session.handle_key
    ) as viewer:
        while viewer.is_running() and not session.stopped:
            started = time.monotonic()
            session.tick()
            viewer.sync()
            time.sleep(max(0.0, period - (time.monotonic() - started)))
    print(f"kept {len(session.kept)} runs, discarded {session.discarded}; file: {out}")
    return 0
