/* The sonar scan against a scene's upright walls, compiled: `priamos.sim.sonar.kernel`.
 *
 * The same arithmetic as `priamos.sim.sonar.scan` on its wall path (`priamos.sim.sonar.wall_rays`
 * for the casts, `sonar._corner_echoes` for the twice-reflected echoes), operation for
 * operation and in the same order, so that the readings and echo geoms are the numpy path's
 * bit for bit. Two sums numpy computes with an order of its own (np.einsum's three-term sum,
 * OpenBLAS's three-term dot) are taken in the order `priamos.sim.sonar.kernel` measured numpy to use on
 * this machine at import (the `einsum_order` and `dot_order` arguments).
 *
 * Build flags matter: -ffp-contract=off (no fused multiply-adds where numpy has none) and no
 * -ffast-math; setup.py passes them.
 *
 * One type, Plan: what a WallSet and a SonarConfig fix, copied once. Plan.scan(site_xpos,
 * site_xmat, geom_xpos, geom_xmat, noise, readings, geoms) fills the two output arrays and
 * returns True, or returns False (outputs untouched) where the plan does not cover the
 * current state: sensor heights of no band it serves (Plan.accept adds one), a static geom
 * moved, a moving geom near the sensors' plane. The caller then takes the numpy path.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define NUM_SENSORS 24
#define MINVAL 1e-15 /* MuJoCo's mjMINVAL */
#define MAX_RAYS 64  /* rays per sensor a plan accepts */
#define SLACK 1e-9   /* m, and relative: see cast_ray's culling */
#define MAX_HEIGHTS 16
#define MAX_FAN_WALLS 512 /* walls culled per sensor; scenes with more cull per ray only */ /* sensor height bands a plan serves (they differ by roundings) */

enum { SUM_01_2 = 0, SUM_02_1 = 1, SUM_0_12 = 2, SUM_FMA = 3 };

/* On x86-64, the scan is also compiled for CPUs with fused multiply-add instructions and the
 * loader picks the build for this CPU: there fma() is one instruction instead of a call into
 * libm. Both builds compute the same (fma is exact either way; -ffp-contract=off keeps the
 * compiler from fusing anything else). */
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__APPLE__)
#define SCAN_CLONES __attribute__((target_clones("fma", "default")))
#else
#define SCAN_CLONES
#endif

typedef struct {
    PyObject_HEAD
    int n_rays, n_walls, n_sites, n_static, n_moving, n_geoms;
    int corner_echoes, einsum_order, dot_order;
    int n_heights, next_height;
    double lo[MAX_HEIGHTS], hi[MAX_HEIGHTS];
    double max_range, cos_crit, cos_beam_limit, corner_tolerance;
    double *fan;          /* cos[n], then sin[n] */
    double *walls;        /* per wall: px py pz m0 m1 m3 m4 s0 s1 reach */
    double *normals;      /* (4W + 1) x 3 */
    int32_t *face_geoms;  /* 4W + 1 */
    int32_t *sites;       /* 24 */
    int32_t *static_ids;
    double *static_xpos;  /* S x 3 */
    double *static_xmat;  /* S x 9 */
    int32_t *moving_ids;
    double *moving_reach;
} Plan;

/* Three-term sums in the orders numpy uses (see the module comment). */
static inline __attribute__((always_inline)) double sum3(const double a[3], const double b[3], int order)
{
    switch (order) {
    case SUM_02_1: return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1];
    case SUM_0_12: return a[0] * b[0] + (a[1] * b[1] + a[2] * b[2]);
    case SUM_FMA: return fma(a[2], b[2], fma(a[1], b[1], a[0] * b[0]));
    default: return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2];
    }
}

/* One face of a wall's box in MuJoCo's ray_box: `num` is the face's offset minus the ray
 * origin's local coordinate across it, `l` the ray's local direction across it, `l_o`, `p_o`
 * and `size_o` the other axis's direction, origin and half-size. Keeps the nearest hit. */
static inline __attribute__((always_inline)) void face_hit(
    double num, double l, double l_o, double p_o, double size_o, int cull, int face,
    double *best, int *which)
{
    /* num and l of opposite signs: sol < 0, and since |l| <= 1 for a unit ray it cannot
     * round to -0 (num is 0 or at least an ulp of the wall's size). */
    if (cull && num != 0.0 && (num > 0.0) != (l > 0.0)) return;
    const double sol = num / l;
    double cross = sol * l_o;
    cross += p_o;
    if (fabs(cross) <= size_o && sol >= 0.0 && sol < *best) {
        *best = sol;
        *which = face;
    }
}

/* wall_rays.WallSet.cast for one ray: the face index (4W where nothing is hit) and the
 * distance (-1 where nothing is hit). With `use_cutoff`, mj_multiRay's bounding-sphere skip. */
static inline __attribute__((always_inline)) void cast_ray(
    const Plan *p, const double pnt[3], const double vec[3], int use_cutoff,
    const int *walls, int n_walls, int *face_out, double *dist_out)
{
    double best_all = INFINITY;
    int best_wall = 0, best_which = 0;
    /* Walls the ray cannot reach, or cannot reach before the nearest hit so far, are passed
     * over before MuJoCo's arithmetic: a hit lies inside the wall, so within its bounding
     * radius of its centre, which puts the centre at most that radius behind the ray, beside
     * it or before the hit. The bounds keep a margin (SLACK) far above the roundings of both
     * computations, and skipping a wall that would only lose to a nearer one changes no
     * result (ties go to the lower index, and a skipped wall is strictly farther). For a
     * unit horizontal ray only (the sonar's; anything else is cast in full). */
    const double norm2 = vec[0] * vec[0] + vec[1] * vec[1];
    const int cull = fabs(norm2 - 1.0) < 1e-9 && fabs(vec[2]) < 1e-9;
    for (int i = 0; i < n_walls; ++i) {
        const int w = walls ? walls[i] : i;
        const double *t = p->walls + 10 * w;
        const double px = t[0], py = t[1], pz = t[2], m0 = t[3], m1 = t[4], m3 = t[5],
                     m4 = t[6], s0 = t[7], s1 = t[8], reach = t[9];
        if (cull) {
            const double cx = px - pnt[0], cy = py - pnt[1];
            const double along = cx * vec[0] + cy * vec[1];
            const double slack = reach * (1.0 + SLACK) + SLACK;
            if (along < -slack || along - slack > best_all ||
                fabs(cx * vec[1] - cy * vec[0]) > slack)
                continue;
        }
        const double d0 = pnt[0] - px, d1 = pnt[1] - py;
        double lp0 = m0 * d0;
        lp0 += m3 * d1;
        double lp1 = m1 * d0;
        lp1 += m4 * d1;
        if (cull && best_all < INFINITY) {
            /* A hit lies in the box, so no nearer than the origin's distance to it (in the
             * box's frame, from the local coordinates MuJoCo computes anyway). */
            const double ex = fabs(lp0) - s0, ey = fabs(lp1) - s1;
            const double gx = ex > 0.0 ? ex : 0.0, gy = ey > 0.0 ? ey : 0.0;
            const double reach_best = best_all * (1.0 + SLACK) + SLACK;
            if (gx * gx + gy * gy > reach_best * reach_best) continue;
        }
        if (use_cutoff) {
            const double d2 = pnt[2] - pz;
            double dist2 = d0 * d0;
            dist2 += d1 * d1;
            dist2 += d2 * d2;
            /* sqrt(dist2) > limit, with the square root taken only near the limit. */
            const double limit = reach + p->max_range;
            const double below = limit * (1.0 - SLACK), above = limit * (1.0 + SLACK);
            if (dist2 > above * above) continue; /* beyond the cutoff: no face */
            if (!(dist2 < below * below) && sqrt(dist2) > limit) continue;
        }
        double lv0 = m0 * vec[0];
        lv0 += m3 * vec[1];
        double lv1 = m1 * vec[0];
        lv1 += m4 * vec[1];
        double best = INFINITY;
        int which = 0;
        /* The faces in MuJoCo's order: x = -s0, x = +s0 (where the ray is not parallel to
         * them: |lv0| > MINVAL, else sol is NaN), then y = -s1, y = +s1; written out, not
         * looped over tables of pointers, for the compiler. */
        if (fabs(lv0) > MINVAL) {
            face_hit(-s0 - lp0, lv0, lv1, lp1, s1, cull, 0, &best, &which);
            face_hit(s0 - lp0, lv0, lv1, lp1, s1, cull, 1, &best, &which);
        }
        if (fabs(lv1) > MINVAL) {
            face_hit(-s1 - lp1, lv1, lv0, lp0, s0, cull, 2, &best, &which);
            face_hit(s1 - lp1, lv1, lv0, lp0, s0, cull, 3, &best, &which);
        }
        /* argmin: the first of equals by wall index (the walls may come nearest first) */
        if (best < best_all || (best == best_all && best < INFINITY && w < best_wall)) {
            best_all = best;
            best_wall = w;
            best_which = which;
        }
    }
    const int hit = best_all < INFINITY;
    *face_out = hit ? 4 * best_wall + best_which : 4 * p->n_walls;
    *dist_out = hit ? best_all : -1.0;
}

static inline __attribute__((always_inline)) double dot3(const double a[3], const double b[3], int order)
{
    return sum3(a, b, order);
}

/* sonar._corner_echoes for one candidate ray. numpy computes every term for every candidate
 * and selects at the end; here a candidate returns as soon as its outcome is known (no echo
 * unless heard; a traced echo wins over the image source), which selects the same values. */
static inline __attribute__((always_inline)) double corner_echo(
    const Plan *p, const double origin[3], const double axis[3], const double ray[3],
    double dist, const double normal[3])
{
    const int dot = p->dot_order;
    double hit1[3], out1[3], starts[3];
    for (int j = 0; j < 3; ++j) hit1[j] = origin[j] + dist * ray[j];
    const double r_n = 2.0 * dot3(ray, normal, dot);
    for (int j = 0; j < 3; ++j) out1[j] = ray[j] - r_n * normal[j];
    for (int j = 0; j < 3; ++j) starts[j] = hit1[j] + 1e-6 * out1[j];
    int face2;
    double dist2;
    cast_ray(p, starts, out1, 0, NULL, p->n_walls, &face2, &dist2);
    const double *normal2 = p->normals + 3 * face2;
    const double facing = dot3(out1, normal2, dot);
    /* No second wall, or the ray left through the inside of one (it hit the vertex itself). */
    if (!((dist2 >= 0) && (facing < 0) && (dist + dist2 < 2.0 * p->max_range))) return INFINITY;
    double hit2[3], out2[3], back[3], off[3];
    for (int j = 0; j < 3; ++j) hit2[j] = hit1[j] + dist2 * out1[j];
    const double f2 = 2.0 * facing;
    for (int j = 0; j < 3; ++j) out2[j] = out1[j] - f2 * normal2[j];
    for (int j = 0; j < 3; ++j) back[j] = origin[j] - hit2[j];
    const double along = dot3(back, out2, dot);
    if (!(along > 0)) return INFINITY;
    for (int j = 0; j < 3; ++j) off[j] = back[j] - along * out2[j];
    const double miss = sqrt(dot3(off, off, dot));
    if (miss <= p->corner_tolerance) /* traced: it returns beside the transducer */
        return 0.5 * ((dist + dist2) + sqrt(dot3(back, back, dot)));
    /* Image source: the transducer reflected in the first wall, then in the second. */
    double rel[3], image[3], to_origin[3];
    for (int j = 0; j < 3; ++j) rel[j] = origin[j] - hit1[j];
    const double k1 = 2.0 * dot3(rel, normal, dot);
    for (int j = 0; j < 3; ++j) image[j] = origin[j] - k1 * normal[j];
    for (int j = 0; j < 3; ++j) rel[j] = image[j] - hit2[j];
    const double k2 = 2.0 * dot3(rel, normal2, dot);
    for (int j = 0; j < 3; ++j) image[j] = image[j] - k2 * normal2[j];
    for (int j = 0; j < 3; ++j) to_origin[j] = origin[j] - image[j];
    const double path = sqrt(dot3(to_origin, to_origin, dot));
    if (!(path > 0.0)) return INFINITY;
    double arriving[3], emitted[3];
    for (int j = 0; j < 3; ++j) arriving[j] = to_origin[j] / path;
    const double k3 = 2.0 * dot3(arriving, normal2, dot);
    for (int j = 0; j < 3; ++j) emitted[j] = arriving[j] - k3 * normal2[j];
    const double k4 = 2.0 * dot3(emitted, normal, dot);
    for (int j = 0; j < 3; ++j) emitted[j] = emitted[j] - k4 * normal[j];
    /* Heard where the ray it was emitted along lies in the beam (NaN counts as in it). */
    return (dot3(emitted, axis, dot) < p->cos_beam_limit) ? INFINITY : 0.5 * path;
}

/* WallSet.covers, from the state's arrays. */
static int covers(const Plan *p, const double *site_xpos, const double *geom_xpos,
                  const double *geom_xmat)
{
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < NUM_SENSORS; ++k) {
        const double z = site_xpos[3 * p->sites[k] + 2];
        if (isnan(z)) return 0;
        if (z < lo) lo = z;
        if (z > hi) hi = z;
    }
    int band = 0;
    while (band < p->n_heights && !(lo == p->lo[band] && hi == p->hi[band])) ++band;
    if (band == p->n_heights) return 0;
    for (int s = 0; s < p->n_static; ++s) {
        const int g = p->static_ids[s];
        for (int j = 0; j < 3; ++j)
            if (!(geom_xpos[3 * g + j] == p->static_xpos[3 * s + j])) return 0;
        for (int j = 0; j < 9; ++j)
            if (!(geom_xmat[9 * g + j] == p->static_xmat[9 * s + j])) return 0;
    }
    for (int s = 0; s < p->n_moving; ++s) {
        const double z = geom_xpos[3 * p->moving_ids[s] + 2], r = p->moving_reach[s];
        if (!((z + r < lo) || (z - r > hi))) return 0;
    }
    return 1;
}

SCAN_CLONES static void scan_sensor(const Plan *p, const double origin[3], const double *xmat,
                        double *reading, int64_t *geom_out)
{
    const int n = p->n_rays;
    const double axis[3] = {xmat[2], xmat[5], xmat[8]}; /* the site's z axis */
    /* sonar._side_directions: z x axis, normalised (np.maximum keeps a NaN). */
    double side[3];
    side[0] = 0.0 * axis[2] - 1.0 * axis[1];
    side[1] = 1.0 * axis[0] - 0.0 * axis[2];
    side[2] = 0.0 * axis[1] - 0.0 * axis[0];
    double norm = side[0] * side[0] + side[1] * side[1];
    norm += side[2] * side[2];
    norm = sqrt(norm);
    const double den = (isnan(norm) || norm >= 1e-12) ? norm : 1e-12;
    for (int j = 0; j < 3; ++j) side[j] /= den;

    double rays[MAX_RAYS][3], dist[MAX_RAYS], echo[MAX_RAYS];
    int face[MAX_RAYS], hit[MAX_RAYS], direct[MAX_RAYS];
    /* The walls some ray of the fan may reach: a wall's bounding circle must reach into the
     * wedge between the fan's outermost rays (each edge's inward normal, and ahead of the
     * transducer), with the same margin as cast_ray's culling. The wedge is the fan's own
     * (its extreme angles' cosine and sine), so every ray lies in it up to roundings. */
    int in_fan[MAX_FAN_WALLS];
    double fan_nearest[MAX_FAN_WALLS];
    const int *walls = NULL;
    int n_walls = p->n_walls;
    if (p->n_walls <= MAX_FAN_WALLS && fabs(axis[2]) < 1e-9 && fabs(side[2]) < 1e-9) {
        const double c = p->fan[n - 1], s = fabs(p->fan[2 * n - 1]);
        const double inner_plus[2] = {s * axis[0] - c * side[0], s * axis[1] - c * side[1]};
        const double inner_minus[2] = {s * axis[0] + c * side[0], s * axis[1] + c * side[1]};
        n_walls = 0;
        for (int w = 0; w < p->n_walls; ++w) {
            const double *t = p->walls + 10 * w;
            const double cx = t[0] - origin[0], cy = t[1] - origin[1];
            const double slack = t[9] * (1.0 + SLACK) + SLACK;
            if (cx * inner_plus[0] + cy * inner_plus[1] < -slack ||
                cx * inner_minus[0] + cy * inner_minus[1] < -slack ||
                cx * axis[0] + cy * axis[1] < -slack)
                continue;
            /* Nearest first (by the nearest its circle comes), so that later walls are
             * culled against a near hit; ties are still decided by wall index. */
            const double nearest = sqrt(cx * cx + cy * cy) - slack;
            int k = n_walls++;
            while (k > 0 && fan_nearest[k - 1] > nearest) {
                in_fan[k] = in_fan[k - 1];
                fan_nearest[k] = fan_nearest[k - 1];
                --k;
            }
            in_fan[k] = w;
            fan_nearest[k] = nearest;
        }
        walls = in_fan;
    }
    double best_direct = INFINITY;
    for (int i = 0; i < n; ++i) {
        const double c = p->fan[i], s = p->fan[n + i];
        for (int j = 0; j < 3; ++j) rays[i][j] = c * axis[j] + s * side[j];
        cast_ray(p, origin, rays[i], 1, walls, n_walls, &face[i], &dist[i]);
        const double *normal = p->normals + 3 * face[i];
        hit[i] = dist[i] >= 0;
        const double cos_inc = fabs(sum3(rays[i], normal, p->einsum_order));
        direct[i] = hit[i] && cos_inc >= p->cos_crit;
        echo[i] = direct[i] ? dist[i] : INFINITY;
        if (echo[i] < best_direct) best_direct = echo[i];
    }
    if (p->corner_echoes) {
        /* Only rays whose first hit is nearer than the best direct echo can change it. */
        for (int i = 0; i < n; ++i)
            if (hit[i] && !direct[i] && dist[i] < best_direct)
                echo[i] = corner_echo(p, origin, axis, rays[i], dist[i],
                                      p->normals + 3 * face[i]);
    }
    int first = 0; /* np.argmin: the first minimum, or the first NaN */
    for (int i = 0; i < n; ++i) {
        if (isnan(echo[i])) { first = i; break; }
        if (echo[i] < echo[first]) first = i;
    }
    const double best = echo[first];
    const int heard = best < p->max_range;
    *reading = heard ? best : p->max_range;
    *geom_out = heard ? (int64_t)p->face_geoms[face[first]] : -1;
}

/* ---- Python glue --------------------------------------------------------------------- */

static int get_buffer(PyObject *obj, Py_buffer *view, const char *name, const char *format,
                      Py_ssize_t itemsize, Py_ssize_t count, int writable)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a C-contiguous %s array", name,
                     writable ? "writable" : "");
        return -1;
    }
    const char *f = view->format ? view->format : "B";
    if (f[0] == '<' || f[0] == '=' || f[0] == '@') ++f;
    int format_ok = view->itemsize == itemsize &&
                    (strcmp(f, format) == 0 ||
                     (itemsize == 8 && format[0] == 'q' && strcmp(f, "l") == 0) ||
                     (itemsize == 4 && format[0] == 'i' && strcmp(f, "l") == 0));
    if (!format_ok || (count >= 0 && view->len != count * itemsize) ||
        (count < 0 && view->len % itemsize)) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd items of format '%s', got %zd bytes "
                     "of format '%s'", name, count, format, view->len, f);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static void *copy_of(const Py_buffer *view)
{
    void *out = malloc(view->len ? (size_t)view->len : 1);
    if (out && view->len) memcpy(out, view->buf, (size_t)view->len);
    return out;
}

static void Plan_dealloc(Plan *self)
{
    free(self->fan);
    free(self->walls);
    free(self->normals);
    free(self->face_geoms);
    free(self->sites);
    free(self->static_ids);
    free(self->static_xpos);
    free(self->static_xmat);
    free(self->moving_ids);
    free(self->moving_reach);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Plan_init(Plan *self, PyObject *args, PyObject *kwargs)
{
    static char *names[] = {"fan", "walls", "normals", "face_geoms", "sites", "static_ids",
                            "static_xpos", "static_xmat", "moving_ids", "moving_reach",
                            "n_sites", "n_geoms", "heights", "max_range", "cos_crit",
                            "cos_beam_limit", "corner_tolerance", "corner_echoes",
                            "einsum_order", "dot_order", NULL};
    PyObject *objs[10];
    int corner = 0;
    if (!PyArg_ParseTupleAndKeywords(
            args, kwargs, "OOOOOOOOOOii(dd)ddddpii", names, &objs[0], &objs[1], &objs[2],
            &objs[3], &objs[4], &objs[5], &objs[6], &objs[7], &objs[8], &objs[9],
            &self->n_sites, &self->n_geoms, &self->lo[0], &self->hi[0], &self->max_range,
            &self->cos_crit, &self->cos_beam_limit, &self->corner_tolerance, &corner,
            &self->einsum_order, &self->dot_order))
        return -1;
    self->corner_echoes = corner;
    self->n_heights = 1;
    self->next_height = 1;
    if (self->einsum_order < 0 || self->einsum_order > SUM_FMA || self->dot_order < 0 ||
        self->dot_order > SUM_FMA) {
        PyErr_SetString(PyExc_ValueError, "einsum_order and dot_order: expected 0..3");
        return -1;
    }
    Py_buffer v[10];
    const char *fmt[10] = {"d", "d", "d", "i", "i", "i", "d", "d", "i", "d"};
    const Py_ssize_t size[10] = {8, 8, 8, 4, 4, 4, 8, 8, 4, 8};
    const char *label[10] = {"fan", "walls", "normals", "face_geoms", "sites", "static_ids",
                             "static_xpos", "static_xmat", "moving_ids", "moving_reach"};
    int got = 0, ok = 1;
    for (; got < 10; ++got)
        if (get_buffer(objs[got], &v[got], label[got], fmt[got], size[got], -1, 0) < 0) {
            ok = 0;
            break;
        }
    if (ok) {
        const Py_ssize_t n2 = v[0].len / 8, w10 = v[1].len / 8;
        self->n_rays = (int)(n2 / 2);
        self->n_walls = (int)(w10 / 10);
        self->n_static = (int)(v[5].len / 4);
        self->n_moving = (int)(v[8].len / 4);
        if (n2 % 2 || self->n_rays < 1 || self->n_rays > MAX_RAYS || w10 % 10 ||
            self->n_walls < 1 || v[2].len / 8 != 3 * (4 * (Py_ssize_t)self->n_walls + 1) ||
            v[3].len / 4 != 4 * (Py_ssize_t)self->n_walls + 1 || v[4].len / 4 != NUM_SENSORS ||
            v[6].len / 8 != 3 * (Py_ssize_t)self->n_static ||
            v[7].len / 8 != 9 * (Py_ssize_t)self->n_static ||
            v[9].len / 8 != self->n_moving) {
            PyErr_SetString(PyExc_ValueError, "Plan: array sizes do not fit together "
                                              "(2n fan values, 10 per wall, 4W+1 faces, 24 sites)");
            ok = 0;
        }
    }
    if (ok) {
        for (Py_ssize_t k = 0; k < NUM_SENSORS && ok; ++k) {
            const int32_t s = ((int32_t *)v[4].buf)[k];
            if (s < 0 || s >= self->n_sites) ok = 0;
        }
        for (Py_ssize_t k = 0; k < self->n_static && ok; ++k) {
            const int32_t g = ((int32_t *)v[5].buf)[k];
            if (g < 0 || g >= self->n_geoms) ok = 0;
        }
        for (Py_ssize_t k = 0; k < self->n_moving && ok; ++k) {
            const int32_t g = ((int32_t *)v[8].buf)[k];
            if (g < 0 || g >= self->n_geoms) ok = 0;
        }
        for (Py_ssize_t k = 0; k < 4 * (Py_ssize_t)self->n_walls + 1 && ok; ++k) {
            const int32_t g = ((int32_t *)v[3].buf)[k];
            if (g < -1 || g >= self->n_geoms) ok = 0;
        }
        if (!ok) PyErr_SetString(PyExc_ValueError, "Plan: a site or geom id is out of range");
    }
    if (ok) {
        self->fan = copy_of(&v[0]);
        self->walls = copy_of(&v[1]);
        self->normals = copy_of(&v[2]);
        self->face_geoms = copy_of(&v[3]);
        self->sites = copy_of(&v[4]);
        self->static_ids = copy_of(&v[5]);
        self->static_xpos = copy_of(&v[6]);
        self->static_xmat = copy_of(&v[7]);
        self->moving_ids = copy_of(&v[8]);
        self->moving_reach = copy_of(&v[9]);
        if (!self->fan || !self->walls || !self->normals || !self->face_geoms ||
            !self->sites || !self->static_ids || !self->static_xpos || !self->static_xmat ||
            !self->moving_ids || !self->moving_reach) {
            PyErr_NoMemory();
            ok = 0;
        }
    }
    for (int k = 0; k < got; ++k) PyBuffer_Release(&v[k]);
    return ok ? 0 : -1;
}

static PyObject *Plan_scan(Plan *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "scan(site_xpos, site_xmat, geom_xpos, geom_xmat, "
                                         "noise, readings, geoms): 7 arguments");
        return NULL;
    }
    Py_buffer v[7];
    const char *label[7] = {"site_xpos", "site_xmat", "geom_xpos", "geom_xmat", "noise",
                            "readings", "geoms"};
    const Py_ssize_t count[7] = {3 * (Py_ssize_t)self->n_sites, 9 * (Py_ssize_t)self->n_sites,
                                 3 * (Py_ssize_t)self->n_geoms, 9 * (Py_ssize_t)self->n_geoms,
                                 NUM_SENSORS, NUM_SENSORS, NUM_SENSORS};
    const int has_noise = args[4] != Py_None;
    int got = 0;
    PyObject *result = NULL;
    for (; got < 7; ++got) {
        if (got == 4 && !has_noise) {
            memset(&v[4], 0, sizeof(Py_buffer));
            continue;
        }
        if (get_buffer(args[got], &v[got], label[got], got == 6 ? "q" : "d", 8, count[got],
                       got >= 5) < 0)
            goto done;
    }
    const double *site_xpos = v[0].buf, *site_xmat = v[1].buf;
    if (!covers(self, site_xpos, v[2].buf, v[3].buf)) {
        result = Py_False;
        Py_INCREF(result);
        goto done;
    }
    double *readings = v[5].buf;
    int64_t *geoms = v[6].buf;
    for (int k = 0; k < NUM_SENSORS; ++k) {
        const int s = self->sites[k];
        scan_sensor(self, site_xpos + 3 * s, site_xmat + 9 * s, &readings[k], &geoms[k]);
    }
    if (has_noise) {
        /* Noise on every sensor that heard an echo: clipped to [0, max_range] (np.clip), and
         * an echo pushed to max_range counts as lost. */
        const double *noise = v[4].buf;
        for (int k = 0; k < NUM_SENSORS; ++k) {
            if (geoms[k] == -1) continue;
            double r = readings[k] + noise[k];
            r = r < 0.0 ? 0.0 : r;
            r = r > self->max_range ? self->max_range : r;
            readings[k] = r;
            if (r >= self->max_range) geoms[k] = -1;
        }
    }
    result = Py_True;
    Py_INCREF(result);
done:
    for (int k = 0; k < got; ++k)
        if (k != 4 || has_noise) PyBuffer_Release(&v[k]);
    return result;
}

/* Serve one more sensor height band (the same walls, proved for those heights too). */
static PyObject *Plan_accept(Plan *self, PyObject *args)
{
    double lo, hi;
    if (!PyArg_ParseTuple(args, "(dd)", &lo, &hi)) return NULL;
    for (int band = 0; band < self->n_heights; ++band)
        if (lo == self->lo[band] && hi == self->hi[band]) Py_RETURN_NONE;
    const int slot = self->next_height;
    self->lo[slot] = lo;
    self->hi[slot] = hi;
    self->next_height = (slot + 1) % MAX_HEIGHTS;
    if (self->n_heights < MAX_HEIGHTS) ++self->n_heights;
    Py_RETURN_NONE;
}

static PyMethodDef Plan_methods[] = {
    {"accept", (PyCFunction)Plan_accept, METH_VARARGS,
     "accept((lo, hi)): also scan from sensors at these heights (the oldest band beyond "
     "16 is forgotten)."},
    {"scan", (PyCFunction)(void (*)(void))Plan_scan, METH_FASTCALL,
     "scan(site_xpos, site_xmat, geom_xpos, geom_xmat, noise, readings, geoms) -> bool\n\n"
     "Fill readings (24 float64) and geoms (24 int64) for this state and return True; "
     "return False, leaving them as they were, where the plan does not cover the state."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject PlanType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "priamos.sim.sonar._kernel.Plan",
    .tp_basicsize = sizeof(Plan),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A WallSet and a SonarConfig, fixed for compiled scans (see the module).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Plan_init,
    .tp_dealloc = (destructor)Plan_dealloc,
    .tp_methods = Plan_methods,
};

/* The three-term sums, for the import-time check of numpy's order. */
static PyObject *sums(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    int order;
    if (nargs != 4 || (order = (int)PyLong_AsLong(args[2])) < 0 || order > SUM_FMA) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_TypeError, "sums(a, b, order 0..3, out): 4 arguments");
        return NULL;
    }
    Py_buffer a, b, out;
    if (get_buffer(args[0], &a, "a", "d", 8, -1, 0) < 0) return NULL;
    if (get_buffer(args[1], &b, "b", "d", 8, a.len / 8, 0) < 0) {
        PyBuffer_Release(&a);
        return NULL;
    }
    if (a.len % 24 || get_buffer(args[3], &out, "out", "d", 8, a.len / 24, 1) < 0) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "a: expected rows of 3");
        PyBuffer_Release(&a);
        PyBuffer_Release(&b);
        return NULL;
    }
    const double *pa = a.buf, *pb = b.buf;
    double *po = out.buf;
    for (Py_ssize_t r = 0; r < a.len / 24; ++r) po[r] = sum3(pa + 3 * r, pb + 3 * r, order);
    PyBuffer_Release(&a);
    PyBuffer_Release(&b);
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"sums", (PyCFunction)(void (*)(void))sums, METH_FASTCALL,
     "sums(a, b, order, out): out[r] = the three-term sum of a[r] * b[r] in `order` "
     "(0: (01)2, 1: (02)1, 2: 0(12), 3: fused multiply-adds in order)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "priamos.sim.sonar._kernel",
    "The sonar scan against upright walls, compiled (see priamos.sim.sonar.kernel).", -1,
    module_methods};

PyMODINIT_FUNC PyInit__kernel(void)
{
    if (PyType_Ready(&PlanType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module_def);
    if (!m) return NULL;
    Py_INCREF(&PlanType);
    if (PyModule_AddObject(m, "Plan", (PyObject *)&PlanType) < 0) {
        Py_DECREF(&PlanType);
        Py_DECREF(m);
        return NULL;
    }
    PyModule_AddIntConstant(m, "NUM_SENSORS", NUM_SENSORS);
    PyModule_AddIntConstant(m, "MAX_RAYS", MAX_RAYS);
    return m;
}
