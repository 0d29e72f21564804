"""The sonar scan with MuJoCo casting every ray: the reference the fast scan is held to.

`priamos.sim.sonar.scan` computes its rays' hits in the compiled kernel or on arrays
(`priamos.sim.sonar.wall_rays`) wherever every geom a ray could reach is an upright static wall,
and has MuJoCo cast them elsewhere (a moving geom in the sensors' plane, such as the operator
beside the robot). This module is not on that path: it is the scan as first written, with MuJoCo
casting every ray, kept whole so that the tests compare the two reading for reading, bit for
bit, and `priamos bench` times it as the "before" of `sonar_over_physics`.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from priamos.sim.lookup import raw
from priamos.sim.sonar.model import (
    _NO_GEOM,
    DEFAULT_CONFIG,
    NUM_SENSORS,
    Scan,
    SonarConfig,
    _dot,
    _fan,
    _layout,
    _norm,
)


def scan(physics: Any, random: Any = None, config: SonarConfig = DEFAULT_CONFIG) -> Scan:
    """`priamos.sim.sonar.scan` as first written: the same readings and echo geoms, with
    MuJoCo casting every ray (one `mj_multiRay` per sensor, one `mj_ray` per corner candidate)."""
    model, data = raw(physics)
    layout = _layout(model)
    n = config.rays_per_sensor
    cos_fan, sin_fan = _fan(config)
    cos_crit = np.cos(np.deg2rad(config.critical_angle_deg))

    # Every sensor's fan of rays at once: (24, n, 3), horizontal around each beam axis.
    origins = data.site_xpos[layout.sites]
    axes = data.site_xmat[layout.sites].reshape(-1, 3, 3)[:, :, 2]
    sides = np.cross([0.0, 0.0, 1.0], axes)
    sides /= np.maximum(np.linalg.norm(sides, axis=1, keepdims=True), 1e-12)
    rays = cos_fan[None, :, None] * axes[:, None] + sin_fan[None, :, None] * sides[:, None]
    geom_id = np.empty((NUM_SENSORS, n), dtype=np.int32)
    dist = np.empty((NUM_SENSORS, n))
    normal = np.empty((NUM_SENSORS, n * 3))
    flat_rays = rays.reshape(NUM_SENSORS, -1)
    for k in range(NUM_SENSORS):  # mj_multiRay casts from one origin
        mujoco.mj_multiRay(
            model,
            data,
            origins[k],
            flat_rays[k],
            None,
            1,
            layout.body,
            geom_id[k],
            dist[k],
            normal[k],
            n,
            config.max_range,
        )
    hit = dist >= 0
    cos_inc = np.abs(np.einsum("knj,knj->kn", rays, normal.reshape(NUM_SENSORS, n, 3)))
    direct = hit & (cos_inc >= cos_crit)
    echo = np.where(direct, dist, np.inf)
    if config.corner_echoes:
        # A twice-reflected echo travels at least as far as the first leg, so only rays whose
        # first hit is nearer than the sensor's best direct echo can change its reading.
        best_direct = echo.min(axis=1, keepdims=True)
        ks, rs = np.nonzero(hit & ~direct & (dist < best_direct))
        if len(ks):
            echo[ks, rs] = _corner_echoes(
                model,
                data,
                layout.body,
                origins[ks],
                axes[ks],
                rays[ks, rs],
                dist[ks, rs],
                normal.reshape(NUM_SENSORS, n, 3)[ks, rs],
                config,
            )
    first = echo.argmin(axis=1)
    best = echo[np.arange(NUM_SENSORS), first]
    heard = best < config.max_range
    readings = np.where(heard, best, config.max_range)
    echo_geoms = np.where(heard, geom_id[np.arange(NUM_SENSORS), first], _NO_GEOM).astype(np.int64)

    if random is not None and config.noise_std > 0:
        # Draw for every sensor, echo or not, so the random stream does not depend on the scene.
        noise = random.normal(0.0, config.noise_std, NUM_SENSORS)
        echoed = echo_geoms != _NO_GEOM
        readings[echoed] = np.clip(readings[echoed] + noise[echoed], 0.0, config.max_range)
        echo_geoms[readings >= config.max_range] = _NO_GEOM
    return Scan(readings=readings, echo_geoms=echo_geoms)


def _corner_echoes(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    body: int,
    origin: np.ndarray,
    axis: np.ndarray,
    ray: np.ndarray,
    dist: np.ndarray,
    normal: np.ndarray,
    config: SonarConfig,
) -> np.ndarray:
    """Ranges of the echoes that return after two specular reflections (inf where none does),
    for M candidate rays at once: origin, axis, ray, normal (M, 3), dist (M,).

    The pulse is a spherical wave: after reflecting off both walls it seems to come from the
    transducer's image in the two walls, and it is heard when the ray that reaches the
    transducer from that image left it within the beam (for a right-angled corner: when the
    corner's vertex lies in the cone). A traced ray that returns within `corner_tolerance` of
    the transducer is heard as well. Only the second legs' ray casts run one by one (they
    start from different points, which `mj_multiRay` cannot take); the rest is array work.
    """
    d = dist[:, None]
    hit1 = origin + d * ray
    out1 = ray - (2.0 * _dot(ray, normal))[:, None] * normal
    starts = hit1 + 1e-6 * out1
    dist2 = np.empty(len(dist))
    normal2 = np.zeros_like(out1)
    geom = np.empty(1, dtype=np.int32)
    for m in range(len(dist)):
        dist2[m] = mujoco.mj_ray(model, data, starts[m], out1[m], None, 1, body, geom, normal2[m])
    # No second wall, or the ray left through the inside of one (it hit the vertex itself).
    heard = (dist2 >= 0) & (_dot(out1, normal2) < 0) & (dist + dist2 < 2.0 * config.max_range)
    hit2 = hit1 + dist2[:, None] * out1
    out2 = out1 - (2.0 * _dot(out1, normal2))[:, None] * normal2
    back = origin - hit2
    along = _dot(back, out2)
    heard &= along > 0
    miss = _norm(back - along[:, None] * out2)
    traced = heard & (miss <= config.corner_tolerance)
    echoes = np.full(len(dist), np.inf)
    echoes[traced] = 0.5 * (dist + dist2 + _norm(back))[traced]
    # Image source: reflect the transducer in the first wall, then in the second.
    image = origin - (2.0 * _dot(origin - hit1, normal))[:, None] * normal
    image = image - (2.0 * _dot(image - hit2, normal2))[:, None] * normal2
    path = _norm(origin - image)
    imaged = heard & ~traced & (path > 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        arriving = (origin - image) / path[:, None]
    # Undo the two reflections (in reverse order) to find the direction it was emitted in.
    emitted = arriving - (2.0 * _dot(arriving, normal2))[:, None] * normal2
    emitted = emitted - (2.0 * _dot(emitted, normal))[:, None] * normal
    cos_beam = np.cos(np.deg2rad(config.beam_half_angle_deg))
    imaged &= ~(_dot(emitted, axis) < cos_beam - 1e-9)
    echoes[imaged] = 0.5 * path[imaged]
    return echoes
