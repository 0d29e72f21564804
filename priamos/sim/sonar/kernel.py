"""The sonar scan against upright walls, compiled (`priamos/sim/sonar/_kernel.c`).

`priamos.sim.sonar.scan`'s wall path (the rays' hits from `wall_rays.WallSet`, the corner
echoes of `model._corner_echoes`) costs about two hundred numpy operations per scan, each about a
microsecond of call overhead around a few nanoseconds of arithmetic. The kernel does the same
arithmetic in one call, operation for operation, so that its readings and echo geoms are the
numpy path's bit for bit: the same scan, faster, not a different sonar model.

Two sums are numpy's own: np.einsum's three-term sum (the incidence cosine) and OpenBLAS's
three-term dot (np.vecdot, in the corner echoes) add in an order that depends on the CPU and
the BLAS build. `plan` measures both orders on this machine, on random rows of the shapes
`scan` uses, and hands the kernel the order that matched on every row. Where none matches,
or the extension was not built, there is no plan and `scan` takes the numpy path; `status()`
says which and why (`priamos bench` prints it).
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np

from priamos.sim.sonar.wall_rays import WallSet

try:
    from priamos.sim.sonar import _kernel as _sonar_kernel
except ImportError as error:  # not built (no compiler at install): the numpy path
    _sonar_kernel = None
    _UNAVAILABLE = f"the compiled scan is not built ({error}); reinstall with a C compiler"
else:
    _UNAVAILABLE = ""

# PRIAMOS_SONAR_KERNEL=0 turns the kernel off (the numpy path, e.g. to time or compare it).
_enabled = os.environ.get("PRIAMOS_SONAR_KERNEL", "1") != "0"
_ORDERS = {0: "(01)2", 1: "(02)1", 2: "0(12)", 3: "fused multiply-adds"}
_PROBE_ROWS = 512


def set_enabled(enabled: bool) -> bool:
    """Use the kernel where it can serve (True) or always the numpy path; returns the old."""
    global _enabled
    old, _enabled = _enabled, bool(enabled)
    return old


def enabled() -> bool:
    """Whether `sonar.scan` may use the kernel (it is built, and not turned off)."""
    return _enabled and _sonar_kernel is not None


def status() -> str:
    """One line: which path `sonar.scan` takes on upright walls, and why."""
    if _sonar_kernel is None:
        return f"numpy: {_UNAVAILABLE}"
    if not _enabled:
        return "numpy: the compiled scan is turned off (PRIAMOS_SONAR_KERNEL=0 or set_enabled)"
    dot = _dot_order()
    if dot is None:
        return "numpy: no order of np.vecdot's three-term sum matched on this machine"
    return f"compiled (np.vecdot sums as {_ORDERS[dot]})"


def _orders_matching(numpy_sums: np.ndarray, a: np.ndarray, b: np.ndarray) -> set[int]:
    """The kernel's sum orders that give `numpy_sums` for every row of a . b."""
    rows_a, rows_b = np.ascontiguousarray(a.reshape(-1, 3)), np.ascontiguousarray(b.reshape(-1, 3))
    want = numpy_sums.reshape(-1)
    got = np.empty(len(rows_a))
    matching = set()
    for order in _ORDERS:
        _sonar_kernel.sums(rows_a, rows_b, order, got)
        if np.array_equal(got, want):
            matching.add(order)
    return matching


def _one_order(matching: set[int]) -> int | None:
    """The order every probe matched; None where none did, or the probes could not tell
    two apart (then the kernel is not trusted)."""
    return matching.pop() if len(matching) == 1 else None


def _probe_rows(shape: tuple[int, ...], seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(*shape, 3)), rng.normal(size=(*shape, 3))


@functools.cache
def _dot_order() -> int | None:
    """np.vecdot's order on (M, 3) rows, as `sonar._dot` and `sonar._norm` call it."""
    matching = set(_ORDERS)
    for m in (1, 7, _PROBE_ROWS):
        a, b = _probe_rows((m,), m)
        matching &= _orders_matching(np.vecdot(a, b), a, b)
    return _one_order(matching)


@functools.lru_cache(maxsize=64)
def _einsum_order(rays_per_sensor: int) -> int | None:
    """np.einsum("knj,knj->kn")'s order on (24, n, 3), as `sonar.scan` calls it."""
    matching = set(_ORDERS)
    for seed in range(8):
        a, b = _probe_rows((24, rays_per_sensor), seed)
        matching &= _orders_matching(np.einsum("knj,knj->kn", a, b), a, b)
    return _one_order(matching)


def plan(
    walls: WallSet,
    sites: np.ndarray,
    n_sites: int,
    n_geoms: int,
    fan: tuple[np.ndarray, np.ndarray],
    config: Any,
    cos_crit: float,
    cos_beam: float,
) -> Any | None:
    """A compiled plan for scans against `walls` with `config`, or None (the numpy path)."""
    if not enabled() or config.rays_per_sensor > _sonar_kernel.MAX_RAYS:
        return None
    einsum, dot = _einsum_order(config.rays_per_sensor), _dot_order()
    if einsum is None or dot is None:
        return None
    table = np.column_stack(
        [
            getattr(walls, name)[:, 0]
            for name in ("px", "py", "pz", "m0", "m1", "m3", "m4", "s0", "s1", "reach")
        ]
    )
    int32 = functools.partial(np.ascontiguousarray, dtype=np.int32)
    f64 = functools.partial(np.ascontiguousarray, dtype=np.float64)
    return _sonar_kernel.Plan(
        fan=f64(np.concatenate(fan)),
        walls=f64(table),
        normals=f64(walls.normals),
        face_geoms=int32(walls.face_geoms),
        sites=int32(sites),
        static_ids=int32(walls.static),
        static_xpos=f64(walls.static_xpos),
        static_xmat=f64(walls.static_xmat),
        moving_ids=int32(walls.moving),
        moving_reach=f64(walls.moving_reach),
        n_sites=int(n_sites),
        n_geoms=int(n_geoms),
        heights=walls.heights,
        max_range=float(config.max_range),
        cos_crit=float(cos_crit),
        # model._corner_echoes's bound, `cos_beam - 1e-9`, rounded as numpy rounds it.
        cos_beam_limit=float(np.float64(cos_beam) - 1e-9),
        corner_tolerance=float(config.corner_tolerance),
        corner_echoes=bool(config.corner_echoes),
        einsum_order=einsum,
        dot_order=dot,
    )
