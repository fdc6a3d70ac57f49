/* Ahead-of-time compiled hot loops (built by tools/setup.sh through setup.py).
 *
 * The five kernels of dcv_control.core.jit's callers, written operation by operation as
 * their Python sources (characteristic_kernel._characteristic_step, _add_combination,
 * _weighted_sums, observer_kernels._recursion_loop, disturbances._lower_source_row),
 * compiled without fast-math and without fused multiply-add (-ffp-contract=off): the
 * same IEEE operations in the same order as the numba versions, so the results are
 * bit-for-bit equal (test/test_native_kernels.py). Loading this module is a shared-library
 * load, where numba's import and first dispatch build its typing registries (and pull in
 * scipy.linalg) in every process: the reason for compiling ahead of time.
 *
 * Arrays are float64 and C-contiguous (checked: a TypeError / ValueError otherwise);
 * inputs may be read-only, outputs must be writable. Nothing here holds a reference to
 * an argument after a call returns.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

typedef struct {
    Py_buffer view;
    int held;
    double *copy; /* an aligned copy of a misaligned read-only buffer, or NULL */
} Buf;

/* 1-D (ndim 1) or 2-D C-contiguous float64 buffer of obj; writable if asked.
 *
 * Arrays decoded from CDR bytes are read-only and may be misaligned (8-byte values at an
 * odd multiple of 4): a misaligned read-only buffer is copied to aligned memory (or,
 * with keep_unaligned, left as it is for a caller that loads through memcpy); a
 * misaligned writable one is refused. */
static int
get_buf_ex(PyObject *obj, Buf *b, int ndim, int writable, const char *name, int keep_unaligned)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    b->held = 0;
    b->copy = NULL;
    if (PyObject_GetBuffer(obj, &b->view, flags) != 0) {
        PyErr_Format(PyExc_TypeError,
                     "%s must be a C-contiguous%s float64 array", name,
                     writable ? " writable" : "");
        return -1;
    }
    b->held = 1;
    /* "d", or with a native byte-order prefix ("=d", "<d": numpy's explicit "<f8") */
    const char *f = b->view.format;
    if (f != NULL && (*f == '@' || *f == '=' || (*f == '<' && PY_LITTLE_ENDIAN) ||
                      (*f == '>' && PY_BIG_ENDIAN)))
        f++;
    if (b->view.ndim != ndim || b->view.itemsize != 8 || f == NULL || strcmp(f, "d") != 0) {
        PyErr_Format(PyExc_TypeError, "%s must be a %d-D float64 array", name, ndim);
        return -1;
    }
    if (((uintptr_t)b->view.buf) % _Alignof(double) != 0 && !keep_unaligned) {
        if (writable) {
            PyErr_Format(PyExc_TypeError, "%s must be an aligned float64 array", name);
            return -1;
        }
        b->copy = PyMem_Malloc(b->view.len > 0 ? (size_t)b->view.len : 1);
        if (b->copy == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        memcpy(b->copy, b->view.buf, (size_t)b->view.len);
    }
    return 0;
}

static int
get_buf(PyObject *obj, Buf *b, int ndim, int writable, const char *name)
{
    return get_buf_ex(obj, b, ndim, writable, name, 0);
}

static void
release(Buf *bufs, int n)
{
    for (int i = 0; i < n; i++) {
        if (bufs[i].held) {
            PyBuffer_Release(&bufs[i].view);
            bufs[i].held = 0;
        }
        if (bufs[i].copy != NULL) {
            PyMem_Free(bufs[i].copy);
            bufs[i].copy = NULL;
        }
    }
}

#define DPTR(b) ((b).copy != NULL ? (b).copy : (double *)(b).view.buf)
#define LEN(b) ((b).view.shape[0])

static int
get_double(PyObject *obj, double *out)
{
    *out = PyFloat_AsDouble(obj);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int
check_nargs(Py_ssize_t nargs, Py_ssize_t want, const char *fn)
{
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "%s takes %zd arguments (%zd given)", fn, want, nargs);
        return -1;
    }
    return 0;
}

/* characteristic_step(z, w, zo, wo, s_now, s_next, acc, co, X, Y, U, yi0, yi1) -> (X', Y') */
static PyObject *
characteristic_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Buf b[8];
    static const char *names[8] = {"z", "w", "zo", "wo", "s_now", "s_next", "acc", "co"};
    static const int writable[8] = {0, 0, 1, 1, 0, 0, 1, 0};
    double X, Y, U, yi0, yi1;
    for (int i = 0; i < 8; i++) b[i].held = 0, b[i].copy = NULL;
    if (check_nargs(nargs, 13, "characteristic_step") < 0) return NULL;
    for (int i = 0; i < 8; i++) {
        if (get_buf(args[i], &b[i], 1, writable[i], names[i]) < 0) goto fail;
    }
    if (get_double(args[8], &X) < 0 || get_double(args[9], &Y) < 0 ||
        get_double(args[10], &U) < 0 || get_double(args[11], &yi0) < 0 ||
        get_double(args[12], &yi1) < 0)
        goto fail;
    {
        const Py_ssize_t n1 = LEN(b[0]);
        const Py_ssize_t N = n1 - 1;
        const int has_source = LEN(b[4]) > 0;
        const int has_acc = LEN(b[6]) > 0;
        if (n1 < 1 || LEN(b[1]) != n1 || LEN(b[2]) != n1 || LEN(b[3]) != n1 ||
            (has_source && (LEN(b[4]) != n1 || LEN(b[5]) != n1)) ||
            (has_acc && LEN(b[6]) != n1) || LEN(b[7]) < 22) {
            PyErr_SetString(PyExc_ValueError,
                            "characteristic_step: z, w, zo, wo (and non-empty s_now, s_next, "
                            "acc) must have one length N+1 >= 1, co at least 22 entries");
            goto fail;
        }
        const double *z = DPTR(b[0]), *w = DPTR(b[1]);
        double *zo = DPTR(b[2]), *wo = DPTR(b[3]);
        const double *s_now = DPTR(b[4]), *s_next = DPTR(b[5]);
        double *acc = DPTR(b[6]);
        const double *co = DPTR(b[7]);
        const double a1 = co[0], a2 = co[1], inv_det = co[2];
        const double na1 = -a1, na2 = -a2;
        const int uncoupled = a1 == 0.0 && a2 == 0.0;
        Py_ssize_t j;
        if (uncoupled) {
            for (j = 1; j < N + 1; j++) zo[j] = z[j - 1];
            for (j = 0; j < N; j++) wo[j] = w[j + 1];
            if (has_source) {
                for (j = 1; j < N + 1; j++) zo[j] = (zo[j] + s_now[j - 1]) + s_next[j];
                for (j = 0; j < N; j++) wo[j] = (wo[j] + s_now[j + 1]) + s_next[j];
            }
        }
        else if (has_source) {
            for (j = 1; j < N + 1; j++) {
                const double zl = z[j - 1];
                zo[j] = (((zl + w[j - 1]) * na1 + zl) + s_now[j - 1]) + s_next[j];
            }
            for (j = 0; j < N; j++) {
                const double wr = w[j + 1];
                wo[j] = (((z[j + 1] + wr) * na2 + wr) + s_now[j + 1]) + s_next[j];
            }
        }
        else {
            for (j = 1; j < N + 1; j++) {
                const double zl = z[j - 1];
                zo[j] = (zl + w[j - 1]) * na1 + zl;
            }
            for (j = 0; j < N; j++) {
                const double wr = w[j + 1];
                wo[j] = (z[j + 1] + wr) * na2 + wr;
            }
        }
        if (!uncoupled) {
            for (j = 1; j < N; j++) {
                const double rz = zo[j], rw = wo[j];
                const double si = (rz + rw) * inv_det;
                zo[j] = rz - a1 * si;
                wo[j] = rw - a2 * si;
            }
        }
        const double eA0 = co[3], W0_0 = co[4], E0 = co[5], B0 = co[6], W1_0 = co[7];
        const double a2C0 = co[8], det0 = co[9], W1E0 = co[10], p = co[11], C0 = co[12];
        const double eA1 = co[13], W0_1 = co[14], B1 = co[15], W1_1 = co[16];
        const double a1C1 = co[17], det1 = co[18], W1B1 = co[19], q = co[20], C1 = co[21];
        const double bu = B0 * U;
        const double rX = eA0 * X + W0_0 * (E0 * w[0] + bu + 0.0) + W1_0 * (bu + 0.0);
        const double w0_new = (wo[0] - a2C0 * rX) / det0;
        const double X_new = rX + W1E0 * w0_new;
        const double z0_new = p * w0_new + C0 * X_new;
        const double rY = eA1 * Y + W0_1 * (B1 * z[N] + yi0) + W1_1 * yi1;
        const double zN_new = (zo[N] - a1 * 0.0 - a1C1 * rY) / det1;
        const double Y_new = rY + W1B1 * zN_new;
        const double wN_new = q * zN_new + C1 * Y_new + 0.0;
        wo[0] = w0_new;
        zo[0] = z0_new;
        zo[N] = zN_new;
        wo[N] = wN_new;
        if (has_acc) {
            for (j = 0; j < N + 1; j++) acc[j] += zo[j] + wo[j];
        }
        release(b, 8);
        return Py_BuildValue("(dd)", X_new, Y_new);
    }
fail:
    release(b, 8);
    return NULL;
}

/* add_combination(buf, E, c): buf += c @ E for E (4, n), c (4,) */
static PyObject *
add_combination(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Buf b[3];
    for (int i = 0; i < 3; i++) b[i].held = 0, b[i].copy = NULL;
    if (check_nargs(nargs, 3, "add_combination") < 0) return NULL;
    if (get_buf(args[0], &b[0], 1, 1, "buf") < 0 || get_buf(args[1], &b[1], 2, 0, "E") < 0 ||
        get_buf(args[2], &b[2], 1, 0, "c") < 0)
        goto fail;
    {
        const Py_ssize_t n = LEN(b[0]);
        if (b[1].view.shape[0] != 4 || b[1].view.shape[1] != n || LEN(b[2]) != 4) {
            PyErr_SetString(PyExc_ValueError,
                            "add_combination: E must have shape (4, n), c (4,), buf (n,)");
            goto fail;
        }
        double *buf = DPTR(b[0]);
        const double *E = DPTR(b[1]), *c = DPTR(b[2]);
        const double c0 = c[0], c1 = c[1], c2 = c[2], c3 = c[3];
        const double *e0 = E, *e1 = E + n, *e2 = E + 2 * n, *e3 = E + 3 * n;
        for (Py_ssize_t i = 0; i < n; i++)
            buf[i] = buf[i] + (c0 * e0[i] + c1 * e1[i] + c2 * e2[i] + c3 * e3[i]);
    }
    release(b, 3);
    Py_RETURN_NONE;
fail:
    release(b, 3);
    return NULL;
}

/* weighted_sums(Wz, Ww, z, w) -> (Wz[0].z + Ww[0].w, Wz[1].z + Ww[1].w), one pass */
static PyObject *
weighted_sums(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Buf b[4];
    double a = 0.0, s = 0.0;
    for (int i = 0; i < 4; i++) b[i].held = 0, b[i].copy = NULL;
    if (check_nargs(nargs, 4, "weighted_sums") < 0) return NULL;
    if (get_buf(args[0], &b[0], 2, 0, "Wz") < 0 || get_buf(args[1], &b[1], 2, 0, "Ww") < 0 ||
        get_buf_ex(args[2], &b[2], 1, 0, "z", 1) < 0 ||
        get_buf_ex(args[3], &b[3], 1, 0, "w", 1) < 0)
        goto fail;
    {
        const Py_ssize_t n = LEN(b[2]);
        const Py_ssize_t nz = b[0].view.shape[1], nw = b[1].view.shape[1];
        if (b[0].view.shape[0] != 2 || b[1].view.shape[0] != 2 || nz < n || nw < n ||
            LEN(b[3]) < n) {
            PyErr_SetString(PyExc_ValueError,
                            "weighted_sums: Wz, Ww must have shape (2, n), z and w (n,)");
            goto fail;
        }
        const double *Wz = DPTR(b[0]), *Ww = DPTR(b[1]);
        /* z, w may be misaligned (estimates decoded from CDR bytes): loaded through memcpy,
           which compiles to plain loads */
        const char *z = (const char *)b[2].view.buf, *w = (const char *)b[3].view.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            double zi, wi;
            memcpy(&zi, z + 8 * i, 8);
            memcpy(&wi, w + 8 * i, 8);
            a += Wz[i] * zi + Ww[i] * wi;
            s += Wz[nz + i] * zi + Ww[nw + i] * wi;
        }
    }
    release(b, 4);
    return Py_BuildValue("(dd)", a, s);
fail:
    release(b, 4);
    return NULL;
}

/* recursion_loop(r, drive, out): out[i] = drive[i] + r out[i-1], out[-1] = 0 */
static PyObject *
recursion_loop(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Buf b[2];
    double r, acc = 0.0;
    b[0].held = b[1].held = 0;
    b[0].copy = b[1].copy = NULL;
    if (check_nargs(nargs, 3, "recursion_loop") < 0) return NULL;
    if (get_double(args[0], &r) < 0 || get_buf(args[1], &b[0], 1, 0, "drive") < 0 ||
        get_buf(args[2], &b[1], 1, 1, "out") < 0)
        goto fail;
    {
        const Py_ssize_t n = LEN(b[0]);
        if (LEN(b[1]) < n) {
            PyErr_SetString(PyExc_ValueError, "recursion_loop: out is shorter than drive");
            goto fail;
        }
        const double *drive = DPTR(b[0]);
        double *out = DPTR(b[1]);
        for (Py_ssize_t i = 0; i < n; i++) {
            acc = drive[i] + r * acc;
            out[i] = acc;
        }
    }
    release(b, 2);
    Py_RETURN_NONE;
fail:
    release(b, 2);
    return NULL;
}

/* lower_source_row(out, n_upper, upper, profile2, scale, alpha0, psi, cos_b, sin_b) */
static PyObject *
lower_source_row(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Buf b[4];
    Py_ssize_t n_upper;
    double upper, scale, alpha0, psi;
    for (int i = 0; i < 4; i++) b[i].held = 0, b[i].copy = NULL;
    if (check_nargs(nargs, 9, "lower_source_row") < 0) return NULL;
    n_upper = PyNumber_AsSsize_t(args[1], PyExc_OverflowError);
    if (n_upper == -1 && PyErr_Occurred()) return NULL;
    if (get_buf(args[0], &b[0], 1, 1, "out") < 0 || get_double(args[2], &upper) < 0 ||
        get_buf(args[3], &b[1], 1, 0, "profile2") < 0 || get_double(args[4], &scale) < 0 ||
        get_double(args[5], &alpha0) < 0 || get_double(args[6], &psi) < 0 ||
        get_buf(args[7], &b[2], 1, 1, "cos_b") < 0 || get_buf(args[8], &b[3], 1, 1, "sin_b") < 0)
        goto fail;
    {
        double *out = DPTR(b[0]);
        const double *profile2 = DPTR(b[1]);
        double *cos_b = DPTR(b[2]), *sin_b = DPTR(b[3]);
        const Py_ssize_t n_lower = LEN(b[1]);
        const Py_ssize_t B = LEN(b[2]);
        if (n_upper < 0 || n_upper + n_lower > LEN(b[0]) ||
            (n_lower > 0 && (B < 1 || LEN(b[3]) < B))) {
            PyErr_SetString(PyExc_ValueError,
                            "lower_source_row: need 0 <= n_upper, n_upper + len(profile2) <= "
                            "len(out), len(sin_b) >= len(cos_b) >= 1");
            goto fail;
        }
        for (Py_ssize_t j = 0; j < n_upper; j++) out[j] = upper;
        if (n_lower > 0) {
            const double c1 = cos(psi);
            const double s1 = sin(psi);
            cos_b[0] = 1.0;
            sin_b[0] = 0.0;
            for (Py_ssize_t k = 1; k < B; k++) {
                cos_b[k] = cos_b[k - 1] * c1 - sin_b[k - 1] * s1;
                sin_b[k] = sin_b[k - 1] * c1 + cos_b[k - 1] * s1;
            }
            const double cB = cos(psi * (double)B);
            const double sB = sin(psi * (double)B);
            double ca = cos(alpha0);
            double sa = sin(alpha0);
            Py_ssize_t m = 0;
            while (m < n_lower) {
                const Py_ssize_t stop = B < n_lower - m ? B : n_lower - m;
                for (Py_ssize_t k = 0; k < stop; k++)
                    out[n_upper + m + k] =
                        scale * (ca * cos_b[k] + sa * sin_b[k]) * profile2[m + k];
                m += B;
                const double ca_new = ca * cB + sa * sB;
                const double sa_new = sa * cB - ca * sB;
                ca = ca_new;
                sa = sa_new;
            }
        }
    }
    release(b, 4);
    Py_RETURN_NONE;
fail:
    release(b, 4);
    return NULL;
}

static PyMethodDef methods[] = {
    {"characteristic_step", (PyCFunction)(void (*)(void))characteristic_step, METH_FASTCALL,
     "characteristic_step(z, w, zo, wo, s_now, s_next, acc, co, X, Y, U, yi0, yi1)"},
    {"add_combination", (PyCFunction)(void (*)(void))add_combination, METH_FASTCALL,
     "add_combination(buf, E, c): buf += c @ E"},
    {"weighted_sums", (PyCFunction)(void (*)(void))weighted_sums, METH_FASTCALL,
     "weighted_sums(Wz, Ww, z, w) -> (a, b)"},
    {"recursion_loop", (PyCFunction)(void (*)(void))recursion_loop, METH_FASTCALL,
     "recursion_loop(r, drive, out)"},
    {"lower_source_row", (PyCFunction)(void (*)(void))lower_source_row, METH_FASTCALL,
     "lower_source_row(out, n_upper, upper, profile2, scale, alpha0, psi, cos_b, sin_b)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef moduledef = {
    PyModuleDef_HEAD_INIT, "_native", "Ahead-of-time compiled hot loops (see _native.c).", -1,
    methods,
};

PyMODINIT_FUNC
PyInit__native(void)
{
    return PyModule_Create(&moduledef);
}
