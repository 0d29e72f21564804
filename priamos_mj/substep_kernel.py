"""A control period's sub-steps in one compiled call (`priamos_mj/_substep_kernel.c`).

`suite.Physics.step` runs a period's sub-steps through `mujoco.rollout`, which records every
sub-step's state and sets it up anew each call: about 6% of the period's physics again.
The kernel calls MuJoCo's own `mj_step` in a loop with the period's set-points, as
`Physics._substeps` does in Python, so the trajectory is the same bit for bit
(`tests/priamos_mj/test_step_equivalence.py`).

It calls the `mj_step` of the libmujoco that the `mujoco` package loaded, at the address
ctypes finds there, on the MjModel and MjData at the addresses the bindings give. Where the
extension was not built or the library is not found, `available()` is False and the suite
keeps the rollout; `status()` says why.
"""

from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path

import mujoco
import numpy as np

try:
    from priamos_mj import _substep_kernel
except ImportError as error:  # not built (no compiler at install): the rollout
    _substep_kernel = None
    _UNAVAILABLE = f"the compiled sub-steps are not built ({error})"
else:
    _UNAVAILABLE = ""

# PRIAMOS_SUBSTEP_KERNEL=0 keeps the rollout (e.g. to time or compare it).
_enabled = os.environ.get("PRIAMOS_SUBSTEP_KERNEL", "1") != "0"
_LIBRARY_PATTERNS = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")


def set_enabled(enabled: bool) -> bool:
    """Use the kernel where it is available (True) or always the rollout; returns the old."""
    global _enabled
    old, _enabled = _enabled, bool(enabled)
    return old


@functools.cache
def _mj_step_address() -> tuple[int, str]:
    """(address of mj_step in the loaded libmujoco, "") or (0, why not)."""
    folder = Path(mujoco.__file__).parent
    libraries = sorted(p for pattern in _LIBRARY_PATTERNS for p in folder.glob(pattern))
    if len(libraries) > 1:  # the one of the bindings' version (libmujoco.so.4.1.0)
        libraries = [p for p in libraries if mujoco.mj_versionString() in p.name]
    if len(libraries) != 1:
        return 0, f"not one libmujoco of version {mujoco.mj_versionString()} in {folder}"
    try:
        # The file the bindings loaded: the loader hands back the library already mapped.
        library = ctypes.CDLL(str(libraries[0]))
        address = ctypes.cast(library.mj_step, ctypes.c_void_p).value
    except (OSError, AttributeError) as error:
        return 0, f"mj_step not found in {libraries[0].name}: {error}"
    return int(address or 0), "" if address else f"mj_step has no address in {libraries[0]}"


def enabled() -> bool:
    """Whether the kernel is turned on (set_enabled; cheap: asked every control step)."""
    return _enabled


def available() -> bool:
    """Whether `run` can step (built, library found, not turned off)."""
    return _enabled and _substep_kernel is not None and _mj_step_address()[0] != 0


def status() -> str:
    """One line: how `Physics.step` runs a period's sub-steps, and why."""
    if _substep_kernel is None:
        return f"mujoco.rollout: {_UNAVAILABLE}"
    if not _enabled:
        return "mujoco.rollout: the compiled sub-steps are turned off (PRIAMOS_SUBSTEP_KERNEL=0)"
    address, why = _mj_step_address()
    return "compiled (mj_step in a loop)" if address else f"mujoco.rollout: {why}"


class Loop:
    """The compiled sub-step loop bound to one MjData and what stays fixed for it: called
    once per control period with that period's set-points."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        actuators: np.ndarray,
        dofs: np.ndarray,
        contact: int,
        bad_warning: int,
        speed_limit: float,
    ) -> None:
        self._model, self._data = model, data  # kept alive while their addresses are used
        self._head = (_mj_step_address()[0], model._address, data._address)
        self._ctrl = data.ctrl
        self._tail = (
            np.ascontiguousarray(actuators, dtype=np.int32),
            data.qvel,
            np.ascontiguousarray(dofs, dtype=np.int32),
            data.sensordata,
            int(contact),
            data.warning.number,
            int(bad_warning),
            float(speed_limit),
        )

    def __call__(
        self, blend: np.ndarray | None, start: np.ndarray, target: np.ndarray, nstep: int
    ) -> tuple[int, bool, bool]:
        """Step `nstep` times: sub-step k's set-points are `start + blend[k] * (target -
        start)` (`base.OffsetCommand.setpoint`'s arithmetic), or, with `blend` None, the ones
        ctrl holds. Returns (sub-steps run, the robot touched anything, it got faster than
        the speed limit); stops after the sub-step where it got too fast or MuJoCo's
        `bad_warning` counter rose, as `suite.Physics._substeps` does."""
        return _substep_kernel.run(
            *self._head, blend, start, target, nstep, self._ctrl, *self._tail
        )
