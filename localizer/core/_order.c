/* The lexicographic order of the rows of a float64 array: np.lexsort(a.T[::-1]) in compiled form.
 *
 * A stable merge sort of the row indices, rows compared column by column as numpy's sorts compare
 * floats (NaN after every number, -0.0 equal to 0.0); equal rows keep their index order. With
 * threads each sorts a part and the parts are merged, which gives the same order: the order of a
 * stable sort is unique. Comparisons only: no arithmetic, nothing rounded.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_20_API_VERSION
#include <numpy/arrayobject.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

/* Below this many rows one thread sorts them all. */
#define PARALLEL_FROM 65536
/* Runs of this many rows are sorted by insertion before the merges. */
#define RUN 16

typedef struct {
    const double *a;
    npy_intp cols;
} rows_t;

/* numpy's order of two floats: -1, 0 or 1, NaN last (and equal to NaN). */
static inline int cmp_float(double x, double y) {
    if (x < y) return -1;
    if (x > y) return 1;
    int nx = x != x, ny = y != y;
    return nx - ny;
}

/* Whether row p comes after row q (rows equal: by index). */
static inline int after(const rows_t *R, npy_int64 p, npy_int64 q) {
    const double *rp = R->a + R->cols * p, *rq = R->a + R->cols * q;
    for (npy_intp c = 0; c < R->cols; c++) {
        int s = cmp_float(rp[c], rq[c]);
        if (s) return s > 0;
    }
    return p > q;
}

static void insertion(const rows_t *R, npy_int64 *v, npy_intp n) {
    for (npy_intp i = 1; i < n; i++) {
        npy_int64 x = v[i];
        npy_intp j = i;
        while (j > 0 && after(R, v[j - 1], x)) {
            v[j] = v[j - 1];
            j--;
        }
        v[j] = x;
    }
}

/* Merge the sorted runs a[0:na] and b[0:nb] into out. */
static void merge(const rows_t *R, const npy_int64 *a, npy_intp na, const npy_int64 *b, npy_intp nb,
                  npy_int64 *out) {
    npy_intp i = 0, j = 0, k = 0;
    while (i < na && j < nb) out[k++] = after(R, a[i], b[j]) ? b[j++] : a[i++];
    while (i < na) out[k++] = a[i++];
    while (j < nb) out[k++] = b[j++];
}

/* Sort v[0:n] (tmp: room for n); the result is in v. */
static void merge_sort(const rows_t *R, npy_int64 *v, npy_int64 *tmp, npy_intp n) {
    for (npy_intp s = 0; s < n; s += RUN) insertion(R, v + s, n - s < RUN ? n - s : RUN);
    npy_int64 *src = v, *dst = tmp;
    for (npy_intp w = RUN; w < n; w *= 2) {
        for (npy_intp s = 0; s < n; s += 2 * w) {
            npy_intp m = s + w < n ? s + w : n, e = s + 2 * w < n ? s + 2 * w : n;
            merge(R, src + s, m - s, src + m, e - m, dst + s);
        }
        npy_int64 *t = src;
        src = dst;
        dst = t;
    }
    if (src != v) memcpy(v, src, sizeof(npy_int64) * (size_t)n);
}

/* lex_order(a (k, c) float64, threads=1) -> (k,) int64: the stable lexicographic order of the rows. */
static PyObject *lex_order(PyObject *self, PyObject *args) {
    PyArrayObject *a_o;
    int threads = 1;
    if (!PyArg_ParseTuple(args, "O!|i", &PyArray_Type, &a_o, &threads)) return NULL;
    if (PyArray_TYPE(a_o) != NPY_FLOAT64 || PyArray_NDIM(a_o) != 2 || !PyArray_IS_C_CONTIGUOUS(a_o)) {
        PyErr_SetString(PyExc_ValueError, "rows must be a C-contiguous 2-D float64 array");
        return NULL;
    }
    const npy_intp n = PyArray_DIM(a_o, 0);
    npy_intp dims[1] = {n};
    PyArrayObject *out = (PyArrayObject *)PyArray_SimpleNew(1, dims, NPY_INT64);
    if (!out) return NULL;
    npy_int64 *v = (npy_int64 *)PyArray_DATA(out);
    npy_int64 *tmp = (npy_int64 *)malloc(sizeof(npy_int64) * (size_t)(n > 0 ? n : 1));
    if (!tmp) {
        Py_DECREF(out);
        return PyErr_NoMemory();
    }
    rows_t R = {(const double *)PyArray_DATA(a_o), PyArray_DIM(a_o, 1)};
    Py_BEGIN_ALLOW_THREADS
    for (npy_intp i = 0; i < n; i++) v[i] = i;
    int parts = 1;
#ifdef _OPENMP
    if (threads > 1 && n >= PARALLEL_FROM) parts = 2;
#endif
    if (parts == 1) {
        merge_sort(&R, v, tmp, n);
    } else {
        npy_intp h = n / 2;
#ifdef _OPENMP
#pragma omp parallel for num_threads(2) schedule(static, 1)
#endif
        for (int t = 0; t < 2; t++) {
            npy_intp s = t ? h : 0, e = t ? n : h;
            merge_sort(&R, v + s, tmp + s, e - s);
        }
        merge(&R, v, h, v + h, n - h, tmp);
        memcpy(v, tmp, sizeof(npy_int64) * (size_t)n);
    }
    Py_END_ALLOW_THREADS
    free(tmp);
    return (PyObject *)out;
}

static PyMethodDef methods[] = {
    {"lex_order", lex_order, METH_VARARGS, "The stable lexicographic order of the rows of a 2-D float64 array."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_order", NULL, -1, methods};

PyMODINIT_FUNC PyInit__order(void) {
    import_array();
    return PyModule_Create(&module);
}
