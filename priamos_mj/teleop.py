"""Keyboard driving for a real person: bang-bang keys, recorded at the sample period.

Keys (GLFW key codes, as MuJoCo's viewer reports them). MuJoCo's viewer already uses Space
(pause), Backspace and Delete (reset), Page Up/Down (keyframes), the letters (visual flags)
and the digits (geom groups), so the driving keys keep clear of them:
  Up / Down, keypad 8 / 2        forward / backward by the current step
  Left / Right, keypad 4 / 6     sideways left / right
  comma / period, keypad 7 / 9   turn left / right
  keypad 5 or 0                  wait one sample (an explicit null action)
  = / -, keypad + / -            larger / smaller steps (three sizes)
  Enter                          end the run and keep it
  keypad * or Insert             end the run and discard it
  Escape                         stop driving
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
KEY_ESCAPE, KEY_ENTER, KEY_KP_ENTER, KEY_INSERT = 256, 257, 335, 260
KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 262, 263, 264, 265
KEY_COMMA, KEY_PERIOD, KEY_MINUS, KEY_EQUAL = 44, 46, 45, 61
KEY_KP_0, KEY_KP_2, KEY_KP_4, KEY_KP_5, KEY_KP_6 = 320, 322, 324, 325, 326
KEY_KP_7, KEY_KP_8, KEY_KP_9 = 327, 328, 329
KEY_KP_MULTIPLY, KEY_KP_SUBTRACT, KEY_KP_ADD = 332, 333, 334

# Unit directions of the movement keys in (Dx, Dy, Dalpha).
MOVES = {
    KEY_UP: (1, 0, 0),
    KEY_KP_8: (1, 0, 0),
    KEY_DOWN: (-1, 0, 0),
    KEY_KP_2: (-1, 0, 0),
    KEY_LEFT: (0, 1, 0),
    KEY_KP_4: (0, 1, 0),
    KEY_RIGHT: (0, -1, 0),
    KEY_KP_6: (0, -1, 0),
    KEY_COMMA: (0, 0, 1),
    KEY_KP_7: (0, 0, 1),
    KEY_PERIOD: (0, 0, -1),
    KEY_KP_9: (0, 0, -1),
    KEY_KP_5: (0, 0, 0),
    KEY_KP_0: (0, 0, 0),
}
FASTER = (KEY_EQUAL, KEY_KP_ADD)
SLOWER = (KEY_MINUS, KEY_KP_SUBTRACT)
KEEP = (KEY_ENTER, KEY_KP_ENTER)
DISCARD = (KEY_KP_MULTIPLY, KEY_INSERT)


@dataclasses.dataclass(frozen=True)
class KeyConfig:
    """Step sizes per speed level: translation in m, rotation in degrees."""

    # As the scripted teacher's keys: the smallest step lies above the null threshold delta_R.
    translation_steps: tuple[float, ...] = (0.06, 0.1, 0.2)
    rotation_steps_deg: tuple[float, ...] = (5.0, 10.0, 20.0)
    initial_speed: int = 1  # index into the step sizes

    def __post_init__(self) -> None:
        n = len(self.translation_steps)
        if n == 0 or len(self.rotation_steps_deg) != n:
            raise ValueError(
                "KeyConfig: translation_steps and rotation_steps_deg must be non-empty and of "
                f"equal length, got {self.translation_steps} and {self.rotation_steps_deg}"
            )
        if any(
            not (np.isfinite(v) and v > 0)
            for v in (*self.translation_steps, *self.rotation_steps_deg)
        ):
            raise ValueError(f"KeyConfig: step sizes must be positive, got {self}")
        if not 0 <= self.initial_speed < n:
            raise ValueError(
                f"KeyConfig.initial_speed must be in 0..{n - 1}, got {self.initial_speed}"
            )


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
        elif keycode in FASTER:
            self.speed = min(self.speed + 1, len(self.keys.translation_steps) - 1)
        elif keycode in SLOWER:
            self.speed = max(self.speed - 1, 0)
        elif keycode in KEEP:
            self._end = "keep"
        elif keycode in DISCARD:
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
        if keep and not self.buffer.actions:
            # A run without a single sample of driving teaches nothing; keep driving instead.
            print("nothing to keep yet: drive first, then press Enter")
            self._end = None
            return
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
        # Show the motion within each period, not only where it ends (20 frames per second).
        physics.substep_callback = viewer.sync
        physics.substep_callback_every = max(1, round(0.05 / physics.timestep()))
        while viewer.is_running() and not session.stopped:
            started = time.monotonic()
            session.tick()
            viewer.sync()
            time.sleep(max(0.0, period - (time.monotonic() - started)))
        physics.substep_callback = None
    print(f"kept {len(session.kept)} runs, discarded {session.discarded}; file: {out}")
    return 0
