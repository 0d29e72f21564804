/* A control period's physics sub-steps, compiled: `priamos.sim.stepping.kernel`.
 *
 * What `stepping.period._substeps` does in Python, one call per period: per sub-step, set the
 * actuators' set-points (the period's minimum-jerk blend between two set-points, with the
 * arithmetic of `base.OffsetCommand.setpoint`), call MuJoCo's own mj_step, note whether the robot touched anything
 * (its contact sensor), and stop early where the robot is too fast or MuJoCo warned of a bad
 * acceleration. The physics is all MuJoCo's: this file only calls mj_step and sets
 * set-points, so the trajectory is the one `_substeps` and `mujoco.rollout` give, bit for
 * bit, without the rollout's per-sub-step state copies and set-up.
 *
 * mj_step is called through the address the caller resolved in the libmujoco that the
 * `mujoco` package loaded (so this file needs neither MuJoCo's headers nor its struct
 * layouts: every array it touches is passed as a buffer of the MjData).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

typedef void (*mj_step_fn)(const void *model, void *data);
typedef void (*mj_get_state_fn)(const void *model, const void *data, double *state, int spec);

/* `strided`: a one-dimensional view with a stride of its own (MjData's warning counters sit
 * in an array of structs); else C-contiguous. */
static int get_buffer(PyObject *obj, Py_buffer *view, const char *name, Py_ssize_t itemsize,
                      int writable, int strided)
{
    int flags = (strided ? PyBUF_STRIDES : PyBUF_C_CONTIGUOUS) | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a %s%s array", name,
                     strided ? "one-dimensional" : "C-contiguous", writable ? " writable" : "");
        return -1;
    }
    if (strided && view->ndim != 1) {
        PyErr_Format(PyExc_ValueError, "%s: expected one dimension, got %d", name, view->ndim);
        PyBuffer_Release(view);
        return -1;
    }
    if (view->itemsize != itemsize || view->len % itemsize) {
        PyErr_Format(PyExc_ValueError, "%s: expected items of %zd bytes, got %zd", name,
                     itemsize, view->itemsize);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* run(mj_step, model, data, blend, start, target, nstep, ctrl, actuators, qvel, dofs,
 *     sensordata, contact, warnings, bad_warning, speed_limit
 *     [, mj_forward, mj_getState, spec, saved])
 *     -> (steps, touched, too_fast, warned)
 *
 * Sub-step k's set-point is `start + blend[k] * (target - start)` per actuator, as
 * `base.OffsetCommand.setpoint` computes it; with blend None, ctrl keeps its set-points.
 * With `saved` (a buffer of mj_stateSize(spec) doubles), the state before the first sub-step
 * goes there first (mj_getState); with mj_forward's address, it is called after the last
 * sub-step where the period ran whole (neither too fast nor warned), as `Physics.step` does
 * for the sonar: one call for the period's whole physics. */
static PyObject *run(PyObject *module, PyObject *args)
{
    (void)module;
    unsigned long long step_addr, model_addr, data_addr;
    unsigned long long forward_addr = 0, get_state_addr = 0;
    PyObject *blend_obj, *objs[8], *saved_obj = Py_None;
    Py_ssize_t nstep, contact, bad, spec = 0;
    double speed_limit;
    if (!PyArg_ParseTuple(args, "KKKOOOnOOOOOnOnd|KKnO", &step_addr, &model_addr, &data_addr,
                          &blend_obj, &objs[0], &objs[1], &nstep, &objs[2], &objs[3],
                          &objs[4], &objs[5], &objs[6], &contact, &objs[7], &bad,
                          &speed_limit, &forward_addr, &get_state_addr, &spec, &saved_obj))
        return NULL;
    if (!step_addr || !model_addr || !data_addr) {
        PyErr_SetString(PyExc_ValueError, "run: mj_step, model and data must be addresses");
        return NULL;
    }
    if (nstep < 0) {
        PyErr_SetString(PyExc_ValueError, "nstep: expected a count >= 0");
        return NULL;
    }
    const char *names[8] = {"start", "target", "ctrl", "actuators", "qvel", "dofs",
                            "sensordata", "warnings"};
    const Py_ssize_t sizes[8] = {8, 8, 8, 4, 8, 4, 8, 4};
    Py_buffer v[8], blend_view, saved_view;
    int got = 0, has_blend = blend_obj != Py_None, got_blend = 0, got_saved = 0;
    PyObject *result = NULL;
    for (; got < 8; ++got)
        if (get_buffer(objs[got], &v[got], names[got], sizes[got], got == 2, got == 7) < 0)
            goto done;
    if (has_blend) {
        if (get_buffer(blend_obj, &blend_view, "blend", 8, 0, 0) < 0) goto done;
        got_blend = 1;
        if (blend_view.len / 8 != nstep) {
            PyErr_SetString(PyExc_ValueError, "blend: expected one value per sub-step");
            goto done;
        }
    }
    if (saved_obj != Py_None) {
        if (!get_state_addr) {
            PyErr_SetString(PyExc_ValueError, "saved: needs mj_getState's address");
            goto done;
        }
        if (get_buffer(saved_obj, &saved_view, "saved", 8, 1, 0) < 0) goto done;
        got_saved = 1;
    }
    const Py_ssize_t n_act = v[3].len / 4, nu = v[2].len / 8, nv = v[4].len / 8,
                     n_dofs = v[5].len / 4, nsensor = v[6].len / 8, nwarn = v[7].len / 4;
    const int32_t *act = v[3].buf, *dofs = v[5].buf;
    if (v[0].len / 8 != n_act || v[1].len / 8 != n_act) {
        PyErr_SetString(PyExc_ValueError, "start, target: expected one value per actuator");
        goto done;
    }
    for (Py_ssize_t j = 0; j < n_act; ++j)
        if (act[j] < 0 || act[j] >= nu) {
            PyErr_SetString(PyExc_ValueError, "actuators: an id is out of range of ctrl");
            goto done;
        }
    for (Py_ssize_t j = 0; j < n_dofs; ++j)
        if (dofs[j] < 0 || dofs[j] >= nv) {
            PyErr_SetString(PyExc_ValueError, "dofs: an id is out of range of qvel");
            goto done;
        }
    if (contact < 0 || contact >= nsensor || bad < 0 || bad >= nwarn) {
        PyErr_SetString(PyExc_ValueError, "contact or bad_warning: out of range");
        goto done;
    }
    const mj_step_fn step = (mj_step_fn)(uintptr_t)step_addr;
    const void *model = (const void *)(uintptr_t)model_addr;
    void *data = (void *)(uintptr_t)data_addr;
    const double *blend = has_blend ? blend_view.buf : NULL;
    const double *start = v[0].buf, *target = v[1].buf;
    const double *qvel = v[4].buf, *sensordata = v[6].buf;
    double *ctrl = v[2].buf;
    const volatile int32_t *bad_counter =
        (const int32_t *)((const char *)v[7].buf + bad * v[7].strides[0]);
    const int32_t bad_before = *bad_counter;
    double diff[64];
    if (n_act > 64) {
        PyErr_SetString(PyExc_ValueError, "actuators: at most 64");
        goto done;
    }
    for (Py_ssize_t j = 0; j < n_act; ++j) diff[j] = target[j] - start[j];
    if (got_saved)
        ((mj_get_state_fn)(uintptr_t)get_state_addr)(model, data, saved_view.buf, (int)spec);
    int touched = 0, too_fast = 0, warned = 0;
    Py_ssize_t k = 0;
    while (k < nstep) {
        if (blend)
            for (Py_ssize_t j = 0; j < n_act; ++j) ctrl[act[j]] = start[j] + blend[k] * diff[j];
        step(model, data);
        ++k;
        if (sensordata[contact] != 0.0) touched = 1; /* np.any: NaN counts as touching */
        /* np.abs(qvel[dofs]).max() > limit: a NaN makes the max NaN, and the test false. */
        double fastest = 0.0;
        int nan = 0;
        for (Py_ssize_t j = 0; j < n_dofs; ++j) {
            const double speed = fabs(qvel[dofs[j]]);
            if (isnan(speed)) nan = 1;
            else if (speed > fastest) fastest = speed;
        }
        if (!nan && fastest > speed_limit) {
            too_fast = 1;
            break;
        }
        if (*bad_counter > bad_before) {
            warned = 1;
            break;
        }
    }
    if (forward_addr && !too_fast && !warned)
        ((mj_step_fn)(uintptr_t)forward_addr)(model, data);
    result = Py_BuildValue("(nOOO)", k, touched ? Py_True : Py_False,
                           too_fast ? Py_True : Py_False, warned ? Py_True : Py_False);
done:
    for (int j = 0; j < got; ++j) PyBuffer_Release(&v[j]);
    if (got_blend) PyBuffer_Release(&blend_view);
    if (got_saved) PyBuffer_Release(&saved_view);
    return result;
}

static PyMethodDef module_methods[] = {
    {"run", run, METH_VARARGS,
     "run(mj_step, model, data, blend, start, target, nstep, ctrl, actuators, qvel, dofs, "
     "sensordata, contact, warnings, bad_warning, speed_limit[, mj_forward, mj_getState, spec, "
     "saved]) -> (steps, touched, too_fast, warned)"
     "\n\nStep the MjData at address `data` nstep times (see the module)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "priamos.sim.stepping._kernel",
    "A control period's sub-steps, compiled (see priamos.sim.stepping.kernel).", -1,
    module_methods};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&module_def); }
