/* The lexicographic order of the rows of a float64 array: np.lexsort(a.T[::-1]) in compiled form.
 *
 * A stable merge sort of the row indices, each beside its row's first value (most comparisons read
 * no row), rows compared column by column as numpy's sorts compare floats (NaN after every number,
 * -0.0 equal to 0.0); equal rows keep their index order; runs already in order are copied. With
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

/* A row being sorted: its first value beside its index, so that most comparisons read no row. */
typedef struct {
    double first;
    npy_int64 row;
} item_t;

/* numpy's order of two floats: -1, 0 or 1, NaN last (and equal to NaN). */
static inline int cmp_float(double x, double y) {
    if (x < y) return -1;
    if (x > y) return 1;
    int nx = x != x, ny = y != y;
    return nx - ny;
}

/* Whether item p comes after item q (rows equal: by index). */
static inline int after(const rows_t *R, const item_t *p, const item_t *q) {
    int s = cmp_float(p->first, q->first);
    if (s) return s > 0;
    const double *rp = R->a + R->cols * p->row, *rq = R->a + R->cols * q->row;
    for (npy_intp c = 1; c < R->cols; c++) {
        s = cmp_float(rp[c], rq[c]);
        if (s) return s > 0;
    }
    return p->row > q->row;
}

static void insertion(const rows_t *R, item_t *v, npy_intp n) {
    for (npy_intp i = 1; i < n; i++) {
        item_t x = v[i];
        npy_intp j = i;
        while (j > 0 && after(R, &v[j - 1], &x)) {
            v[j] = v[j - 1];
            j--;
        }
        v[j] = x;
    }
}

/* Merge the sorted runs a[0:na] and b[0:nb] into out. */
static void merge(const rows_t *R, const item_t *a, npy_intp na, const item_t *b, npy_intp nb, item_t *out) {
    npy_intp i = 0, j = 0, k = 0;
    while (i < na && j < nb) out[k++] = after(R, &a[i], &b[j]) ? b[j++] : a[i++];
    while (i < na) out[k++] = a[i++];
    while (j < nb) out[k++] = b[j++];
}

/* Sort v[0:n] (tmp: room for n); the result is in v. */
static void merge_sort(const rows_t *R, item_t *v, item_t *tmp, npy_intp n) {
    for (npy_intp s = 0; s < n; s += RUN) insertion(R, v + s, n - s < RUN ? n - s : RUN);
    item_t *src = v, *dst = tmp;
    for (npy_intp w = RUN; w < n; w *= 2) {
        for (npy_intp s = 0; s < n; s += 2 * w) {
            npy_intp m = s + w < n ? s + w : n, e = s + 2 * w < n ? s + 2 * w : n;
            if (m < e && !after(R, &src[m - 1], &src[m])) { /* already in order: a copy */
                memcpy(dst + s, src + s, sizeof(item_t) * (size_t)(e - s));
                continue;
            }
            merge(R, src + s, m - s, src + m, e - m, dst + s);
        }
        item_t *t = src;
        src = dst;
        dst = t;
    }
    if (src != v) memcpy(v, src, sizeof(item_t) * (size_t)n);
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
    item_t *items = (item_t *)malloc(sizeof(item_t) * (size_t)(n > 0 ? n : 1));
    item_t *tmp = (item_t *)malloc(sizeof(item_t) * (size_t)(n > 0 ? n : 1));
    if (!items || !tmp) {
        free(items);
        free(tmp);
        Py_DECREF(out);
        return PyErr_NoMemory();
    }
    rows_t R = {(const double *)PyArray_DATA(a_o), PyArray_DIM(a_o, 1)};
    Py_BEGIN_ALLOW_THREADS
    for (npy_intp i = 0; i < n; i++) {
        items[i].first = R.cols ? R.a[R.cols * i] : 0.0;
        items[i].row = i;
    }
    int parts = 1;
#ifdef _OPENMP
    if (threads > 1 && n >= PARALLEL_FROM) parts = 2;
#endif
    const item_t *sorted = items;
    if (parts == 1) {
        merge_sort(&R, items, tmp, n);
    } else {
        npy_intp h = n / 2;
#ifdef _OPENMP
#pragma omp parallel for num_threads(2) schedule(static, 1)
#endif
        for (int t = 0; t < 2; t++) {
            npy_intp s0 = t ? h : 0, e = t ? n : h;
            merge_sort(&R, items + s0, tmp + s0, e - s0);
        }
        merge(&R, items, h, items + h, n - h, tmp);
        sorted = tmp;
    }
    for (npy_intp i = 0; i < n; i++) v[i] = sorted[i].row;
    Py_END_ALLOW_THREADS
    free(items);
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
