"""MuJoCo's ray casts against a scene's upright walls, many rays per numpy operation.

A scan of the sonar casts 168 rays from 24 origins, then one more from every point where a
ray reflected specularly (a corner-echo candidate). `mj_multiRay` takes one origin per call
and `mj_ray` one ray, so a scan costs about a hundred calls, each a few microseconds of call
overhead around a few hundred nanoseconds of geometry. `WallSet.cast` does the geometry of all
of them at once, with the arithmetic of MuJoCo's `ray_box` (src/engine/engine_ray.c: the
ray mapped into the box's frame, each face's `(side * size - lpnt) / lvec`, the other
coordinates checked against the face, the nearest face, then the nearest geom; ties to the
first, as MuJoCo's strict `<` gives), operation for operation, so its distances, normals and
geom ids are MuJoCo's bit for bit (`tests/sim/test_wall_rays.py` holds it to that).

It is exact only where every geom a ray could reach is such a wall, and `WallSet.covers`
says, for the current state, whether that holds:

* a wall is a static box (welded to the world, not mocap) standing upright (its frame a
  rotation about z, entries exactly 0 and 1 where MuJoCo's arithmetic then adds exact zeros)
  that the sensors' horizontal plane crosses at least `_MARGIN` from its top and bottom;
* every other geom MuJoCo would test (visible, not on the excluded body) is either a finite
  horizontal plane, or a geom whose bounding sphere lies at least `_MARGIN` above or below the
  sensors' plane, where a horizontal ray cannot reach it: the parked operator, the floor;
* the rays are horizontal to within `_MAX_SLOPE`.

Why the omitted parts of `ray_box` cannot change a result under those conditions: an
accepted face point lies inside the box, so it is within the box's bounding sphere (its
sphere test passes) and at most `|origin - centre| + rbound` away, where a slope of
`_MAX_SLOPE` moves a ray less than `_MARGIN` vertically: the top and bottom faces are never
the nearest and the vertical coordinate is always within the face. Anything else the caller
casts with MuJoCo itself.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

_MINVAL = 1e-15  # MuJoCo's mjMINVAL: an axis the ray runs parallel to has no faces to hit
_MARGIN = 1e-3  # m between the sensors' plane and anything it must clear or cross
_MAX_SLOPE = 1e-9  # |vertical component| of a unit ray that still counts as horizontal
_MAX_EXTENT = 1e4  # m: scenes larger than this fall back to MuJoCo (see the module docstring)


@dataclasses.dataclass(frozen=True)
class WallSet:
    """The walls of one model as seen from one sensor height band, ready for `cast`."""

    geoms: np.ndarray  # (W,) geom ids, in MuJoCo's order
    heights: tuple[float, float]  # the sensor heights (lowest, highest) this set is for
    # Per wall, as (W, 1) columns against (N,) rays: centre x, y; xmat entries 0, 1, 3, 4
    # (the others are exactly 0, 0, 0, 0, 1).
    px: np.ndarray
    py: np.ndarray
    m0: np.ndarray
    m1: np.ndarray
    m3: np.ndarray
    m4: np.ndarray
    s0: np.ndarray  # half sizes along the box's x and y
    s1: np.ndarray
    neg0: np.ndarray  # -size, as `side * size[i]` in ray_box for side -1
    neg1: np.ndarray
    reach: np.ndarray  # rbound: multiRay skips a geom beyond cutoff + rbound
    pz: np.ndarray  # centre z, for the cutoff distance
    normals: np.ndarray  # (4W + 1, 3): each face's world normal, as ray_box computes it; zeros
    face_geoms: np.ndarray  # (4W + 1,) int32: each face's geom id; -1
    # Static geoms whose pose the set was built from (walls and the ones proved unreachable),
    # to notice a model edited in place; and the moving ones to check every scan.
    static: np.ndarray
    static_xpos: np.ndarray
    static_xmat: np.ndarray
    moving: np.ndarray
    moving_reach: np.ndarray
    workspaces: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def build(
        cls, model: mujoco.MjModel, data: mujoco.MjData, exclude_body: int, heights: np.ndarray
    ) -> WallSet | None:
        """The walls MuJoCo's ray casts would meet from `heights` (sensor origins' z), or None
        where some geom is neither a wall nor provably out of reach (then cast with MuJoCo)."""
        lo, hi = float(np.min(heights)), float(np.max(heights))
        walls, static, moving = [], [], []
        for g in range(model.ngeom):
            body = int(model.geom_bodyid[g])
            if body == exclude_body or _invisible(model, g):
                continue  # ray_eliminate's exclusions (no geomgroup, static geoms included)
            pos, mat = data.geom_xpos[g], data.geom_xmat[g]
            fixed = model.body_weldid[body] == 0  # mocap bodies are welded to themselves
            kind = model.geom_type[g]
            if not fixed:
                if kind == mujoco.mjtGeom.mjGEOM_PLANE:
                    return None  # no bounding sphere to keep clear of the sensors' plane
                moving.append(g)
                continue
            static.append(g)
            if np.any(np.abs(pos) > _MAX_EXTENT) or model.geom_rbound[g] > _MAX_EXTENT:
                return None
            upright = mat[2] == 0 and mat[5] == 0 and mat[6] == 0 and mat[7] == 0
            if kind == mujoco.mjtGeom.mjGEOM_PLANE:
                # A finite horizontal plane: a ray this flat would meet its plane far outside it.
                size = model.geom_size[g]
                if not (upright and 0 < size[0] < _MAX_EXTENT and 0 < size[1] < _MAX_EXTENT):
                    return None
                if min(abs(lo - pos[2]), abs(hi - pos[2])) < _MARGIN or lo <= pos[2] <= hi:
                    return None
                continue
            if _clear_of_plane(pos[2], model.geom_rbound[g], lo, hi):
                continue
            half = model.geom_size[g]
            crosses = pos[2] - half[2] + _MARGIN <= lo and hi <= pos[2] + half[2] - _MARGIN
            if kind != mujoco.mjtGeom.mjGEOM_BOX or not (upright and mat[8] == 1) or not crosses:
                return None
            walls.append(g)
        if not walls:
            return None
        ids = np.array(walls)
        xmat = data.geom_xmat[ids]
        size = model.geom_size[ids]
        normals = np.array([_face_normals(data.geom_xmat[g]) for g in walls]).reshape(-1, 3)
        normals = np.concatenate([normals, np.zeros((1, 3))])
        face_geoms = np.append(np.repeat(ids, 4), -1).astype(np.int32)
        static_ids = np.array(static)
        moving_ids = np.array(moving, dtype=int)
        return cls(
            geoms=ids,
            heights=(lo, hi),
            px=data.geom_xpos[ids, 0, None].copy(),
            py=data.geom_xpos[ids, 1, None].copy(),
            m0=xmat[:, 0, None].copy(),
            m1=xmat[:, 1, None].copy(),
            m3=xmat[:, 3, None].copy(),
            m4=xmat[:, 4, None].copy(),
            s0=size[:, 0, None].copy(),
            s1=size[:, 1, None].copy(),
            neg0=-size[:, 0, None],
            neg1=-size[:, 1, None],
            reach=model.geom_rbound[ids, None].copy(),
            pz=data.geom_xpos[ids, 2, None].copy(),
            normals=normals,
            face_geoms=face_geoms,
            static=static_ids,
            static_xpos=data.geom_xpos[static_ids].copy(),
            static_xmat=data.geom_xmat[static_ids].copy(),
            moving=moving_ids,
            moving_reach=model.geom_rbound[moving_ids] + _MARGIN,
        )

    def covers(self, data: mujoco.MjData, heights: tuple[float, float]) -> bool:
        """Whether `cast` gives MuJoCo's results in this state: the same sensor heights, the
        static geoms where they were, and every moving geom clear of the sensors' plane."""
        if heights != self.heights:
            return False
        # Static geoms move only if the model is edited in place; checked all the same.
        if not (data.geom_xpos[self.static] == self.static_xpos).all():
            return False
        if not (data.geom_xmat[self.static] == self.static_xmat).all():
            return False
        if len(self.moving):
            z = data.geom_xpos[self.moving, 2]
            lo, hi = heights
            if not ((z + self.moving_reach < lo) | (z - self.moving_reach > hi)).all():
                return False
        return True

    def cast(
        self, pnt: np.ndarray, vec: np.ndarray, cutoff: float | None = None, repeat: int = 1
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(geom id, distance, normal) of the nearest wall along each ray, -1, -1 and zeros
        where none is hit: what `mj_multiRay` (with `cutoff`) or `mj_ray` (without) returns.

        `vec` is (N, 3), the rays' directions; `pnt` is (N / repeat, 3), their origins, each
        shared by `repeat` consecutive rays (a sensor's fan). The rays must be horizontal (see
        `covers` and the module docstring).
        """
        n = len(vec)
        if n == 0:
            return np.empty(0, np.int32), np.empty(0), np.empty((0, 3))
        if repeat == 1 and n % _PAD:
            # The corner candidates' count varies scan to scan: pad it (with copies of the
            # last ray) to a multiple of _PAD, so that a few workspaces serve every scan.
            extra = _PAD - n % _PAD
            pnt = np.concatenate([pnt, np.repeat(pnt[-1:], extra, axis=0)])
            vec = np.concatenate([vec, np.repeat(vec[-1:], extra, axis=0)])
            geom, dist, normal = self.cast(pnt, vec, cutoff)
            return geom[:n], dist[:n], normal[:n]
        # Each operation runs on whole (walls, rays) arrays, rays innermost, mostly of one
        # shape and into buffers kept between scans (so one WallSet serves one thread at a
        # time, as its model's MjData does): at this size numpy's cost is per call, and
        # broadcasting or allocating costs about as much again.
        at = self._workspace(len(pnt))  # terms of the origins alone, per (wall, origin)
        ws = self._workspace(n)
        b = ws.buffers
        # ray_map: lpnt = mat' (pnt - pos), lvec = mat' vec, in MuJoCo's order of operations;
        # the terms with mat[2], mat[5], mat[6], mat[7] are exact zeros and left out.
        d0 = np.subtract(at.row(0, pnt[:, 0]), at.px, out=at.buffers[0])
        d1 = np.subtract(at.row(1, pnt[:, 1]), at.py, out=at.buffers[1])
        lp0 = at.m0 * d0
        lp0 += at.m3 * d1
        lp1 = at.m1 * d0
        lp1 += at.m4 * d1
        far = None
        if cutoff is not None:
            # mj_multiRay leaves out a geom whose bounding sphere lies beyond the cutoff.
            d2 = np.subtract(at.row(2, pnt[:, 2]), at.pz, out=at.buffers[2])
            dist2 = d0 * d0
            dist2 += d1 * d1
            dist2 += d2 * d2
            far = np.sqrt(dist2, out=dist2) > at.reach + cutoff
        if repeat > 1:
            lp0, lp1 = np.repeat(lp0, repeat, axis=1), np.repeat(lp1, repeat, axis=1)
            far = None if far is None else np.repeat(far, repeat, axis=1)
        v0, v1 = ws.row(0, vec[:, 0]), ws.row(1, vec[:, 1])
        tmp = b[2]
        lv0 = np.multiply(ws.m0, v0, out=b[3])
        lv0 += np.multiply(ws.m3, v1, out=tmp)
        lv1 = np.multiply(ws.m1, v0, out=b[4])
        lv1 += np.multiply(ws.m4, v1, out=tmp)
        # ray_box skips an axis the ray runs parallel to: NaN in place of lvec fails every
        # test below, as skipping does; so does a geom the cutoff leaves out.
        skip0 = np.abs(lv0) <= _MINVAL
        skip1 = np.abs(lv1) <= _MINVAL
        if far is not None:
            skip0 |= far
            skip1 |= far
        lv0n = np.where(skip0, np.nan, lv0)
        lv1n = np.where(skip1, np.nan, lv1)
        # Faces across the box's x axis (sides -1, +1), then across its y axis: per face
        # `sol = (side * size - lpnt) / lvec`, kept where it is ahead and the crossing lies
        # within the face. Per wall, the nearest face so far and its index (ray_box's `sol < x`
        # is strict: the first face wins ties).
        best = ws.best
        best.fill(np.inf)
        which = ws.which
        which.fill(0)
        num, sol, cross = b[5], b[6], b[7]
        ok, ahead = ws.flags[0], ws.flags[1]
        faces = (
            (ws.neg0, lp0, lv0n, lp1, lv1, ws.s1),
            (ws.s0, lp0, lv0n, lp1, lv1, ws.s1),
            (ws.neg1, lp1, lv1n, lp0, lv0, ws.s0),
            (ws.s1, lp1, lv1n, lp0, lv0, ws.s0),
        )
        with np.errstate(invalid="ignore"):
            for face, (side_size, lp, lv, lp_o, lv_o, size_o) in enumerate(faces):
                np.subtract(side_size, lp, out=num)
                np.divide(num, lv, out=sol)
                np.multiply(sol, lv_o, out=cross)
                cross += lp_o
                np.less_equal(np.abs(cross, out=cross), size_o, out=ok)
                ok &= np.greater_equal(sol, 0.0, out=ahead)
                ok &= np.less(sol, best, out=ahead)
                np.copyto(best, sol, where=ok)
                np.copyto(which, face, where=ok)
        # Then the nearest wall, the first of equals as mj_ray's strict `<` keeps it; a ray
        # that hits nothing takes the last rows of the tables: geom -1, a zero normal.
        wall = best.argmin(axis=0)
        dist = best[wall, ws.columns]
        hit = dist < np.inf
        face = np.where(hit, 4 * wall + which[wall, ws.columns], len(self.normals) - 1)
        return (
            self.face_geoms[face],
            np.where(hit, dist, -1.0),
            self.normals[face],
        )

    def _workspace(self, n: int) -> _Workspace:
        workspace = self.workspaces.get(n)
        if workspace is None:
            if len(self.workspaces) >= _MAX_WORKSPACES:
                self.workspaces.clear()
            workspace = self.workspaces[n] = _Workspace.of(self, n)
        return workspace


_MAX_WORKSPACES = 64  # ray counts with buffers kept
_PAD = 8  # rays from origins of their own are cast in multiples of this many


@dataclasses.dataclass(frozen=True)
class _Workspace:
    """A WallSet's per-wall numbers tiled to (W, n), and scratch arrays, for n rays."""

    px: np.ndarray
    py: np.ndarray
    pz: np.ndarray
    m0: np.ndarray
    m1: np.ndarray
    m3: np.ndarray
    m4: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    neg0: np.ndarray
    neg1: np.ndarray
    reach: np.ndarray
    rows: np.ndarray  # (3, W, n): numbers of the rays, repeated for every wall
    buffers: np.ndarray  # (8, W, n) scratch
    flags: np.ndarray  # (2, W, n) booleans
    best: np.ndarray
    which: np.ndarray
    columns: np.ndarray

    @classmethod
    def of(cls, walls: WallSet, n: int) -> _Workspace:
        w = len(walls.geoms)
        names = ("px", "py", "pz", "m0", "m1", "m3", "m4", "s0", "s1", "neg0", "neg1", "reach")
        tiles = {
            name: np.ascontiguousarray(np.broadcast_to(getattr(walls, name), (w, n)))
            for name in names
        }
        return cls(
            rows=np.empty((3, w, n)),
            buffers=np.empty((8, w, n)),
            flags=np.empty((2, w, n), dtype=bool),
            best=np.empty((w, n)),
            which=np.empty((w, n), dtype=np.intp),
            columns=np.arange(n),
            **tiles,
        )

    def row(self, k: int, values: np.ndarray) -> np.ndarray:
        """`values` (n,) repeated for every wall, in the k-th row buffer."""
        np.copyto(self.rows[k], values)
        return self.rows[k]


def _invisible(model: mujoco.MjModel, g: int) -> bool:
    """ray_eliminate's invisibility: alpha 0 in the geom's rgba, or in its material's."""
    mat = model.geom_matid[g]
    if mat < 0:
        return model.geom_rgba[g, 3] == 0
    return model.mat_rgba[mat, 3] == 0


def _clear_of_plane(z: float, reach: float, lo: float, hi: float) -> bool:
    """Whether a bounding sphere at height z lies at least _MARGIN above or below [lo, hi]."""
    return z + reach + _MARGIN < lo or z - reach - _MARGIN > hi


def _face_normals(xmat: np.ndarray) -> np.ndarray:
    """(4, 3): `mju_mulMatVec3(normal, mat, n_local)` for the faces -x, +x, -y, +y, in
    MuJoCo's order of operations (Python floats are IEEE doubles, as mjtNum is)."""
    m = [float(v) for v in xmat]
    faces = []
    for axis in (0, 1):
        for side in (-1.0, 1.0):
            n = [0.0, 0.0, 0.0]
            n[axis] = side
            faces.append(
                [m[3 * j] * n[0] + m[3 * j + 1] * n[1] + m[3 * j + 2] * n[2] for j in range(3)]
            )
    return np.array(faces)
