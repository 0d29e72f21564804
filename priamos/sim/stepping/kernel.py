"""A control period's sub-steps in one compiled call (`priamos/sim/stepping/_kernel.c`).

`physics.Physics.step` runs a period's sub-steps through `mujoco.rollout`, which records every
sub-step's state and sets it up anew each call: about 6% of the period's physics again.
The kernel calls MuJoCo's own `mj_step` in a loop with the period's set-points, as
`stepping.period._substeps` does in Python, so the trajectory is the same bit for bit
(`tests/sim/test_step_equivalence.py`).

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
    from priamos.sim.stepping import _kernel as _substep_kernel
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


_FUNCTIONS = ("mj_step", "mj_forward", "mj_getState")


@functools.cache
def _addresses() -> tuple[tuple[int, ...], str]:
    """(addresses of `_FUNCTIONS` in the loaded libmujoco, "") or ((), why not)."""
    folder = Path(mujoco.__file__).parent
    libraries = sorted(p for pattern in _LIBRARY_PATTERNS for p in folder.glob(pattern))
    if len(libraries) > 1:  # the one of the bindings' version (libmujoco.so.4.1.0)
        libraries = [p for p in libraries if mujoco.mj_versionString() in p.name]
    if len(libraries) != 1:
        return 0, f"not one libmujoco of version {mujoco.mj_versionString()} in {folder}"
    try:
        # The file the bindings loaded: the loader hands back the library already mapped.
        library = ctypes.CDLL(str(libraries[0]))
        addresses = [ctypes.cast(getattr(library, f), ctypes.c_void_p).value for f in _FUNCTIONS]
    except (OSError, AttributeError) as error:
        return (), f"{', '.join(_FUNCTIONS)} not all found in {libraries[0].name}: {error}"
    if not all(addresses):
        return (), f"{', '.join(_FUNCTIONS)} not all have an address in {libraries[0]}"
    return tuple(int(a) for a in addresses), ""


def enabled() -> bool:
    """Whether the kernel is turned on (set_enabled; cheap: asked every control step)."""
    return _enabled


def available() -> bool:
    """Whether `run` can step (built, library found, not turned off)."""
    return _enabled and _substep_kernel is not None and bool(_addresses()[0])


def status() -> str:
    """One line: how `Physics.step` runs a period's sub-steps, and why."""
    if _substep_kernel is None:
        return f"mujoco.rollout: {_UNAVAILABLE}"
    if not _enabled:
        return "mujoco.rollout: the compiled sub-steps are turned off (PRIAMOS_SUBSTEP_KERNEL=0)"
    addresses, why = _addresses()
    return "compiled (mj_step in a loop)" if addresses else f"mujoco.rollout: {why}"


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
        saved_spec: int | None = None,
    ) -> None:
        self._model, self._data = model, data  # kept alive while their addresses are used
        step, forward, get_state = _addresses()[0]
        self._head = (step, model._address, data._address)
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
        # For `period`: mj_forward after the period, and the state before it into `saved`.
        self.saved: np.ndarray | None = None
        if saved_spec is not None:
            self.saved = np.empty(mujoco.mj_stateSize(model, saved_spec))
            self._period_tail = (*self._tail, forward, get_state, int(saved_spec), self.saved)

    def __call__(
        self, blend: np.ndarray | None, start: np.ndarray, target: np.ndarray, nstep: int
    ) -> tuple[int, bool, bool]:
        """Step `nstep` times: sub-step k's set-points are `start + blend[k] * (target -
        start)` (`base.OffsetCommand.setpoint`'s arithmetic), or, with `blend` None, the ones
        ctrl holds. Returns (sub-steps run, the robot touched anything, it got faster than
        the speed limit); stops after the sub-step where it got too fast or MuJoCo's
        `bad_warning` counter rose, as `stepping.period._substeps` does."""
        return _substep_kernel.run(
            *self._head, blend, start, target, nstep, self._ctrl, *self._tail
        )[:3]

    def period(
        self, blend: np.ndarray | None, start: np.ndarray, target: np.ndarray, nstep: int
    ) -> tuple[bool, bool]:
        """A control period's whole physics in one call: the state first into `saved` (the
        spec given at construction), then `__call__`'s sub-steps, then, where the period ran
        whole, mj_forward. Returns (the robot touched anything, the period diverged: too
        fast, or the bad-warning counter rose; then no mj_forward ran)."""
        if self.saved is None:
            raise ValueError("period: this Loop was made without saved_spec")
        _, touched, too_fast, warned = _substep_kernel.run(
            *self._head, blend, start, target, nstep, self._ctrl, *self._period_tail
        )
        return touched, too_fast or warned
