/* The extension fvvgraph._c_kernels: one function per kernel, and the SSE control register.
 *
 * Every argument is checked against its kernel's spec (the string beside each KERNEL below):
 * an array must be a numpy array of the spec's dtype and dimensions, C-contiguous, and
 * writable where the spec says so; a scalar an int, bool or float (Python's or numpy's; a
 * bool is no int); else TypeError names the kernel and the argument. The GIL is released
 * while a kernel computes: the engine scores tiles on every core at once.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "kernels.h"

#if defined(__x86_64__) || defined(_M_X64)
#include <xmmintrin.h>
#define FVV_HAVE_MXCSR 1
#endif

/* numpy's types, for the checks (numpy is imported by then: the engine's callers use it). */
static PyTypeObject *ndarray_type;
static PyObject *numpy_integer, *numpy_floating, *numpy_bool;

/* An argument, parsed: an array's buffer, or a scalar. */
typedef struct {
    Py_buffer view;
    int held;
    long long i;
    double d;
} Arg;

#define MAX_ARGS 32

/* A call's arguments, parsed against its kernel's spec: space-separated items, each an array
 * "<kind><ndim>[w]" (kind f float32, d float64, ? bool, q int64, B uint8; w: written, so it
 * must be writable), "i" an int, "p" a bool, "F" a float, or a tuple "(" items ")". */
typedef struct {
    const char *kernel;
    Arg args[MAX_ARGS];
    int n;
} Call;

static void release(Call *c) {
    for (int k = 0; k < c->n; k++)
        if (c->args[k].held) PyBuffer_Release(&c->args[k].view);
    c->n = 0;
}

static const char *dtype_name(char kind) {
    switch (kind) {
    case 'f': return "float32";
    case 'd': return "float64";
    case '?': return "bool";
    case 'q': return "int64";
    default: return "uint8";
    }
}

static int format_is(const Py_buffer *v, char kind) {
    const char *f = v->format ? v->format : "B";
    if (*f == '@' || *f == '=' || *f == '<') f++;
    if (f[0] == '\0' || f[1] != '\0') return 0;
    switch (kind) {
    case 'f': return f[0] == 'f' && v->itemsize == 4;
    case 'd': return f[0] == 'd' && v->itemsize == 8;
    case '?': return f[0] == '?' && v->itemsize == 1;
    case 'q': return (f[0] == 'q' || f[0] == 'l') && v->itemsize == 8;
    default: return f[0] == 'B' && v->itemsize == 1;
    }
}

/* What the value is, for an error message: an array's dtype,
 * dimensions, layout and, if so, that it is read-only; else its type's name. */
static PyObject *described(PyObject *value) {
    if (Py_IS_TYPE(value, ndarray_type)) {
        PyObject *dtype = PyObject_GetAttrString(value, "dtype");
        PyObject *dtype_text = dtype ? PyObject_Str(dtype) : NULL;
        PyObject *ndim = PyObject_GetAttrString(value, "ndim");
        PyObject *flags = PyObject_GetAttrString(value, "flags");
        PyObject *contiguous = flags ? PyObject_GetAttrString(flags, "c_contiguous") : NULL;
        PyObject *writeable = flags ? PyObject_GetAttrString(flags, "writeable") : NULL;
        PyObject *out = NULL;
        if (dtype_text && ndim && contiguous && writeable)
            out = PyUnicode_FromFormat("%U[%S-d, %s%s]", dtype_text, ndim,
                                       PyObject_IsTrue(contiguous) ? "C" : "strided",
                                       PyObject_IsTrue(writeable) ? "" : ", read-only");
        Py_XDECREF(dtype);
        Py_XDECREF(dtype_text);
        Py_XDECREF(ndim);
        Py_XDECREF(flags);
        Py_XDECREF(contiguous);
        Py_XDECREF(writeable);
        if (out) return out;
        PyErr_Clear();
    }
    return PyType_GetName(Py_TYPE(value));
}

static int refuse(const Call *c, int position, PyObject *value, const char *expected) {
    PyObject *got = described(value);
    if (got == NULL) return -1;
    PyErr_Format(PyExc_TypeError, "kernel %s: argument %d must be %s, got %U", c->kernel,
                 position, expected, got);
    Py_DECREF(got);
    return -1;
}

static int is_instance(PyObject *value, PyObject *type) {
    int yes = PyObject_IsInstance(value, type);
    if (yes < 0) PyErr_Clear();
    return yes > 0;
}

/* One item of the spec at *spec (moved past it) for argument ``position``'s ``value``. */
static int parse_item(Call *c, const char **spec, int position, PyObject *value) {
    const char *s = *spec;
    if (*s == '(') {
        int n = 0;
        for (const char *t = s + 1; *t != ')'; t++)
            if (*t != ' ' && (t[-1] == ' ' || t[-1] == '(')) n++;
        if (!PyTuple_Check(value) || PyTuple_GET_SIZE(value) != n) {
            char expected[32];
            snprintf(expected, sizeof expected, "a tuple of %d", n);
            return refuse(c, position, value, expected);
        }
        s++;
        for (int k = 0; k < n; k++) {
            while (*s == ' ') s++;
            if (parse_item(c, &s, position, PyTuple_GET_ITEM(value, k)) < 0) return -1;
        }
        while (*s == ' ') s++;
        *spec = s + 1; /* past ')' */
        return 0;
    }
    if (c->n == MAX_ARGS) {
        PyErr_Format(PyExc_SystemError, "kernel %s: too many arguments", c->kernel);
        return -1;
    }
    Arg *a = &c->args[c->n];
    a->held = 0;
    char kind = *s++;
    if (kind == 'i' || kind == 'p' || kind == 'F') {
        *spec = s;
        if (kind == 'i') {
            int ok = (PyLong_Check(value) && !PyBool_Check(value))
                     || is_instance(value, numpy_integer);
            if (ok) {
                a->i = PyLong_AsLongLong(value);
                if (a->i == -1 && PyErr_Occurred()) return -1;
            } else {
                return refuse(c, position, value, "an int");
            }
        } else if (kind == 'p') {
            if (!(PyBool_Check(value) || is_instance(value, numpy_bool)))
                return refuse(c, position, value, "a bool");
            int truth = PyObject_IsTrue(value);
            if (truth < 0) return -1;
            a->i = truth;
        } else {
            if (!(PyFloat_Check(value) || is_instance(value, numpy_floating)))
                return refuse(c, position, value, "a float");
            a->d = PyFloat_AsDouble(value);
            if (a->d == -1.0 && PyErr_Occurred()) return -1;
        }
        c->n++;
        return 0;
    }
    int ndim = *s++ - '0';
    int writable = *s == 'w';
    if (writable) s++;
    *spec = s;
    char expected[64];
    snprintf(expected, sizeof expected, "a C-contiguous %s%s[%d-d] array",
             writable ? "writable " : "", dtype_name(kind), ndim);
    if (!Py_IS_TYPE(value, ndarray_type)) return refuse(c, position, value, expected);
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(value, &a->view, flags) < 0) {
        PyErr_Clear();
        return refuse(c, position, value, expected);
    }
    if (a->view.ndim != ndim || !format_is(&a->view, kind)) {
        PyBuffer_Release(&a->view);
        return refuse(c, position, value, expected);
    }
    a->held = 1;
    c->n++;
    return 0;
}

/* The arguments of a call against ``spec``; -1 with TypeError set if they do not match. */
static int parse(Call *c, PyObject *args, const char *spec) {
    int n = 0;
    for (const char *t = spec; *t; t++) {
        if (*t == '(') {
            n++;
            while (*t != ')') t++;
        } else if (*t != ' ' && (t == spec || t[-1] == ' ')) {
            n++;
        }
    }
    if (PyTuple_GET_SIZE(args) != n) {
        PyErr_Format(PyExc_TypeError, "kernel %s: expected %d arguments, got %zd", c->kernel,
                     n, PyTuple_GET_SIZE(args));
        return -1;
    }
    const char *s = spec;
    for (int k = 0; k < n; k++) {
        while (*s == ' ') s++;
        if (parse_item(c, &s, k, PyTuple_GET_ITEM(args, k)) < 0) {
            release(c);
            return -1;
        }
    }
    return 0;
}

/* The parsed arguments, in order (a tuple's items one by one). */
#define A(k, type) ((type *)cp->args[k].view.buf)
#define SHAPE(k, d) ((i64)cp->args[k].view.shape[d])
#define I(k) ((i64)cp->args[k].i)
#define D(k) (cp->args[k].d)

#define KERNEL(name, spec)                                                                    \
    static const char name##_spec[] = spec;                                                   \
    static PyObject *name(PyObject *self, PyObject *args) {                                   \
        Call call = {.kernel = #name, .n = 0};                                                \
        if (parse(&call, args, name##_spec) < 0) return NULL;                                 \
        PyObject *result = name##_call(&call);                                                \
        release(&call);                                                                       \
        return result;                                                                        \
    }

static PyObject *block_complete_call(Call *cp) {
    Py_BEGIN_ALLOW_THREADS
    fvv_block_complete(A(0, const double), A(1, const double), SHAPE(0, 2), I(2), I(3),
                       A(4, const double), A(5, const double), SHAPE(4, 2), I(6), I(7),
                       SHAPE(0, 1), A(8, double), A(9, uint8_t), SHAPE(8, 1));
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}
KERNEL(block_complete, "d3 d2 i i d3 d2 i i d2w ?2w")

static PyObject *cells_complete_call(Call *cp) {
    Py_BEGIN_ALLOW_THREADS
    fvv_cells_complete(A(0, const double), A(1, const double), SHAPE(0, 2), A(2, const i64),
                       A(3, const double), A(4, const double), SHAPE(3, 2), A(5, const i64),
                       SHAPE(0, 1), SHAPE(2, 0), A(6, double), A(7, uint8_t));
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}
KERNEL(cells_complete, "d3 d2 q1w d3 d2 q1w d1w ?1w")

static PyObject *pivot_bound_call(Call *cp) {
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = fvv_pivot_bound(A(0, const float), SHAPE(0, 1), SHAPE(0, 2), A(1, const uint8_t),
                             A(2, const float), SHAPE(2, 2), A(3, const uint8_t),
                             A(4, const float), SHAPE(4, 1), I(5), I(6), I(7), I(8), D(9), I(10),
                             A(11, float), SHAPE(11, 0), SHAPE(11, 1), A(12, float),
                             SHAPE(12, 1));
    Py_END_ALLOW_THREADS
    if (status < 0) return PyErr_NoMemory();
    Py_RETURN_NONE;
}
KERNEL(pivot_bound, "f3 ?1 f3 ?1 f2 i i i i F i f2w f2w")

static PyObject *window_bound_call(Call *cp) {
    i64 kept;
    Py_BEGIN_ALLOW_THREADS
    kept = fvv_window_bound(A(0, float), SHAPE(0, 0), SHAPE(0, 1), (float)D(1), A(2, const float),
                            A(3, const float), A(4, const float), SHAPE(3, 1), SHAPE(4, 1), I(5),
                            I(6), A(7, const float), SHAPE(7, 2), A(8, const float),
                            SHAPE(8, 0), A(9, const float), A(10, const float),
                            A(11, const float), A(12, const float), SHAPE(12, 0),
                            A(13, const float), A(14, const float), I(15), I(16), I(17), I(18),
                            I(19), (int)I(20), (int)I(21), I(22), I(23), A(24, uint8_t),
                            SHAPE(24, 0), SHAPE(24, 1), A(25, uint8_t), SHAPE(25, 1));
    Py_END_ALLOW_THREADS
    if (kept < 0) return PyErr_NoMemory();
    return PyLong_FromLongLong(kept);
}
KERNEL(window_bound, "f2w F f2 f2w f2w i i f3 f1 f2 f2 f3 f1 f2 f2 i i i i i p p i i ?2w ?2w")

static PyObject *block32_call(Call *cp) {
    i64 n_degen;
    /* 0 ca, 1 ca32, 2 na, 3 r0, 4 r1, 5-10 the columns, 11 ch0, 12 nc, 13 need, 14 out,
     * 15 degen */
    Py_BEGIN_ALLOW_THREADS
    n_degen = fvv_block32(A(0, const double), A(1, const float), SHAPE(0, 1), SHAPE(0, 2),
                          A(2, const double), I(3), I(4), A(5, const double), A(6, const double),
                          A(7, const float), A(8, const float), A(9, const float),
                          A(10, const double), I(11), I(12), A(13, const uint8_t), SHAPE(13, 1),
                          A(14, float), A(15, uint8_t), SHAPE(14, 1));
    Py_END_ALLOW_THREADS
    return PyLong_FromLongLong(n_degen);
}
KERNEL(block32, "d3 f3 d1 i i (d3 d3 f3 f3 f3 d2) i i ?2w f2w ?2w")

static PyObject *window32_call(Call *cp) {
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = fvv_window32(A(0, const float), SHAPE(0, 0), SHAPE(0, 1), I(1), I(2), I(3), I(4),
                          I(5), I(6), I(7), A(8, float), SHAPE(8, 1), I(9), I(10),
                          A(11, const uint8_t), SHAPE(11, 1));
    Py_END_ALLOW_THREADS
    if (status < 0) return PyErr_NoMemory();
    Py_RETURN_NONE;
}
KERNEL(window32, "f2w i i i i i i i f2w i i ?2w")

static PyObject *screen_call(Call *cp) {
    i64 counts[3];
    Py_BEGIN_ALLOW_THREADS
    fvv_screen(A(0, const float), SHAPE(0, 1), I(1), I(2), I(3), I(4), (int)I(5), (int)I(6),
               I(7), I(8), (int)I(9), D(10), D(11), D(12), A(13, const uint8_t), SHAPE(13, 1),
               A(14, i64), A(15, i64), A(16, uint8_t), A(17, uint8_t), counts);
    Py_END_ALLOW_THREADS
    return Py_BuildValue("(LLL)", (long long)counts[0], (long long)counts[1],
                         (long long)counts[2]);
}
KERNEL(screen, "f2w i i i i p p i i p F F F ?2w q1w q1w B1w B1w")

static PyObject *taps64_call(Call *cp) {
    i64 n_degen;
    Py_BEGIN_ALLOW_THREADS
    n_degen = fvv_taps64(A(0, const double), A(1, const double), SHAPE(0, 2), A(2, const double),
                         A(3, const double), SHAPE(2, 2), SHAPE(0, 1), I(4), I(5), I(6), I(7),
                         I(8), A(9, const i64), A(10, const i64), SHAPE(9, 0), A(11, double),
                         A(12, uint8_t), A(13, uint8_t), SHAPE(11, 1));
    Py_END_ALLOW_THREADS
    return PyLong_FromLongLong(n_degen);
}
KERNEL(taps64, "d3 d2 d3 d2 i i i i i q1w q1w d2w ?2w ?2w")

static PyObject *means64_call(Call *cp) {
    Py_BEGIN_ALLOW_THREADS
    fvv_means64(A(0, const double), SHAPE(0, 1), I(1), I(2), I(3), I(4), I(5), A(6, const i64),
                A(7, const i64), SHAPE(6, 0), A(8, double));
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}
KERNEL(means64, "d2w i i i i i q1w q1w d1w")

static PyObject *block_masked_call(Call *cp) {
    Py_BEGIN_ALLOW_THREADS
    fvv_block_masked(A(0, const double), A(1, const uint8_t), A(2, const double), SHAPE(0, 2),
                     I(3), I(4), A(5, const double), A(6, const uint8_t), A(7, const double),
                     SHAPE(5, 2), I(8), I(9), SHAPE(0, 1), (int)I(10), (int)I(11), A(12, double),
                     A(13, uint8_t), SHAPE(12, 1));
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}
KERNEL(block_masked, "d3 ?2 d2 i i d3 ?2 d2 i i p p d2w ?2w")

static PyObject *cells_call(Call *cp) {
    Py_BEGIN_ALLOW_THREADS
    fvv_cells(A(0, const double), A(1, const uint8_t), A(2, const double), SHAPE(0, 2),
              A(3, const i64), A(4, const double), A(5, const uint8_t), A(6, const double),
              SHAPE(4, 2), A(7, const i64), SHAPE(0, 1), (int)I(8), (int)I(9), SHAPE(3, 0),
              A(10, double), A(11, uint8_t));
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}
KERNEL(cells, "d3 ?2 d2 q1w d3 ?2 d2 q1w p p d1w ?1w")

static PyObject *ring_filter_call(Call *cp) {
    Py_BEGIN_ALLOW_THREADS
    fvv_ring_filter(A(0, const double), SHAPE(0, 0), SHAPE(0, 1), I(1), I(2), I(3), I(4), I(5),
                    I(6), I(7), A(8, double), SHAPE(8, 1), I(9), I(10));
    Py_END_ALLOW_THREADS
    Py_RETURN_NONE;
}
KERNEL(ring_filter, "d2w i i i i i i i d2w i i")

static PyObject *scan_call(Call *cp) {
    i64 counts[5];
    Py_BEGIN_ALLOW_THREADS
    fvv_scan(A(0, const double), SHAPE(0, 1), I(1), I(2), I(3), I(4), I(5), (int)I(6), (int)I(7),
             I(8), I(9), (int)I(10), D(11), D(12), D(13), A(14, double), A(15, i64), A(16, i64),
             A(17, double), A(18, uint8_t), A(19, i64), A(20, double), counts);
    Py_END_ALLOW_THREADS
    return Py_BuildValue("(LLLLL)", (long long)counts[0], (long long)counts[1],
                         (long long)counts[2], (long long)counts[3], (long long)counts[4]);
}
KERNEL(scan, "d2w i i i i i p p i i p F F F d1w q1w q1w d1w B1w q1w d1w")

static PyObject *motion_values_call(Call *cp) {
    i64 status;
    Py_BEGIN_ALLOW_THREADS
    status = fvv_motion_values(A(0, const uint8_t), SHAPE(0, 0), I(1), I(2), A(3, double));
    Py_END_ALLOW_THREADS
    return PyLong_FromLongLong(status);
}
KERNEL(motion_values, "B1 i i d2w")

static PyObject *forward_kinematics_call(Call *cp) {
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = fvv_forward_kinematics(A(0, const i64), SHAPE(0, 0), A(1, const double),
                                    A(2, const i64), A(3, const uint8_t), A(4, const i64),
                                    SHAPE(4, 1), A(5, const i64), A(6, const double),
                                    SHAPE(6, 0), SHAPE(6, 1), A(7, double));
    Py_END_ALLOW_THREADS
    if (status < 0) return PyErr_NoMemory();
    Py_RETURN_NONE;
}
KERNEL(forward_kinematics, "q1 d2 q1 ?2 q2 q1 d2 d3w")

#ifdef FVV_HAVE_MXCSR
/* The pose models' denormal flush (fvvgraph/detector/pose2d/denormals.py): MXCSR is per thread. */
static PyObject *get_mxcsr(PyObject *self, PyObject *unused) {
    return PyLong_FromUnsignedLong(_mm_getcsr());
}

static PyObject *set_mxcsr(PyObject *self, PyObject *value) {
    unsigned long v = PyLong_AsUnsignedLong(value);
    if (v == (unsigned long)-1 && PyErr_Occurred()) return NULL;
    if (v > 0xFFFFu) {
        PyErr_Format(PyExc_ValueError, "set_mxcsr: expected a 16-bit value, got %lu", v);
        return NULL;
    }
    _mm_setcsr((unsigned int)v);
    Py_RETURN_NONE;
}
#endif

static PyMethodDef methods[] = {
    {"block_complete", block_complete, METH_VARARGS,
     "block_complete(ca, ra, r0, r1, cb, rb, c0, c1, out, degen): double scores of complete frames' block [r0, r1) x [c0, c1) (refine.c)."},
    {"cells_complete", cells_complete, METH_VARARGS,
     "cells_complete(ca, ra, ii, cb, rb, jj, out, degen): double scores of complete frames' cells (ii[m], jj[m]) (refine.c)."},
    {"pivot_bound", pivot_bound, METH_VARARGS,
     "pivot_bound(grid_a, usable_a, grid_b, usable_b, radii_b, gi0, gj0, gj1, pivot, slope, co, best, block_min): the column half of the pivot bound (bound.c)."},
    {"window_bound", window_bound, METH_VARARGS,
     "window_bound(ring, cutoff32, ...) -> kept: the bounds of a tile's ring cells that may matter (bound.c)."},
    {"block32", block32, METH_VARARGS,
     "block32(ca, ca32, na, r0, r1, chunks, ch0, nc, need, out, degen) -> degenerate: float32 static scores (screen.c)."},
    {"window32", window32, METH_VARARGS,
     "window32(static, r0, c0, gi0, gi1, gj0, gj1, window, ring, ro, co, blocks): float32 filtered scores (screen.c)."},
    {"screen", screen, METH_VARARGS,
     "screen(ring, i0, i1, j0, j1, ...) -> (candidates, below, recorded): a tile's tests on screened values (screen.c)."},
    {"taps64", taps64, METH_VARARGS,
     "taps64(ca, ra, cb, rb, r0, c0, n_a, n_b, window, ii, jj, static, done, degen) -> degenerate: double scores of cells' window taps (refine.c)."},
    {"means64", means64, METH_VARARGS,
     "means64(static, r0, c0, n_a, n_b, window, ii, jj, out): filtered scores of cells from taps64's block (refine.c)."},
    {"block_masked", block_masked, METH_VARARGS,
     "block_masked(ca, va, ra, r0, r1, cb, vb, rb, c0, c1, floor, rescale, out, degen): double scores with missing joints (masked.c)."},
    {"cells", cells, METH_VARARGS,
     "cells(ca, va, ra, ii, cb, vb, rb, jj, floor, rescale, out, degen): double scores of cells with missing joints (masked.c)."},
    {"ring_filter", ring_filter, METH_VARARGS,
     "ring_filter(static, r0, c0, gi0, gi1, gj0, gj1, window, ring, ro, co): double filtered scores (masked.c)."},
    {"scan", scan, METH_VARARGS,
     "scan(ring, i0, i1, j0, j1, fb, ...) -> counts: a tile's tests on double scores (masked.c)."},
    {"motion_values", motion_values, METH_VARARGS,
     "motion_values(data, n_frames, n_channels, out) -> 0 or 1: a BVH file's MOTION numbers (reader.c)."},
    {"forward_kinematics", forward_kinematics, METH_VARARGS,
     "forward_kinematics(parents, offsets, n_channels, rotation, axis, columns, values, out): BVH joint positions (reader.c)."},
#ifdef FVV_HAVE_MXCSR
    {"get_mxcsr", get_mxcsr, METH_NOARGS, "get_mxcsr() -> int: this thread's SSE control register."},
    {"set_mxcsr", set_mxcsr, METH_O, "set_mxcsr(value): set this thread's SSE control register."},
#endif
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "fvvgraph._c_kernels",
    "fvvgraph's compiled kernels: the match engine's, the BVH reader's, and the SSE control "
    "register (docs/kernels.md).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__c_kernels(void) {
    PyObject *numpy = PyImport_ImportModule("numpy");
    if (numpy == NULL) return NULL;
    ndarray_type = (PyTypeObject *)PyObject_GetAttrString(numpy, "ndarray");
    numpy_integer = PyObject_GetAttrString(numpy, "integer");
    numpy_floating = PyObject_GetAttrString(numpy, "floating");
    numpy_bool = PyObject_GetAttrString(numpy, "bool_");
    Py_DECREF(numpy);
    if (!ndarray_type || !numpy_integer || !numpy_floating || !numpy_bool) return NULL;
    return PyModule_Create(&module);
}
