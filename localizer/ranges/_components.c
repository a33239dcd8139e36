/* Connected components of touching boxes: the sweep and union-find of
 * localizer.ranges.components in compiled form.
 *
 * The caller gives the cells of a coarse (y, theta) grid each box meets; here
 * every box is registered in its cells, the registrations are sorted by cell,
 * then x_lo, then box index (the numpy path's order), and within each cell a
 * sweep on x keeps the boxes whose x range may still meet the next one; every
 * pair that overlaps or touches in all three dimensions (the same test as
 * components._overlap, operation for operation) is merged. Roots are the
 * smallest box index of their set, so labels follow the numpy path exactly.
 *
 * No floating-point result here decides anything beyond what the numpy path
 * decides with the same operations in the same order (no FMA contraction:
 * built with -ffp-contract=off).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_20_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static const double TWO_PI = 6.283185307179586; /* 2.0 * np.pi */

/* np.mod for doubles: fmod, then shifted into the sign of the divisor. */
static double np_mod(double a, double b) {
    /* fmod(a, b) is a itself when |a| < |b| (fmod is exact): no call in the common case. */
    double mod = fabs(a) < fabs(b) ? a : fmod(a, b);
    if (!b) return mod;
    double div = (a - mod) / b;
    if (mod) {
        if ((b < 0) != (mod < 0)) {
            mod += b;
            div -= 1.0;
        }
    } else {
        mod = copysign(0.0, b);
    }
    (void)div;
    return mod;
}

static int overlap(const double *a, const double *b, int periodic, double tol) {
    if (!((a[0] <= b[1] + tol) && (b[0] <= a[1] + tol))) return 0;
    if (!((a[2] <= b[3] + tol) && (b[2] <= a[3] + tol))) return 0;
    if (!periodic) return (a[4] <= b[5] + tol) && (b[4] <= a[5] + tol);
    double wa = a[5] - a[4], wb = b[5] - b[4];
    double d = np_mod(b[4] - a[4], TWO_PI);
    return (d <= wa + tol) || (TWO_PI - d <= wb + tol) || (wa >= TWO_PI) || (wb >= TWO_PI);
}

static npy_int64 find_root(npy_int64 *parent, npy_int64 v) {
    npy_int64 r = v;
    while (parent[r] != r) r = parent[r];
    while (parent[v] != r) { /* path compression */
        npy_int64 up = parent[v];
        parent[v] = r;
        v = up;
    }
    return r;
}

static void unite(npy_int64 *parent, npy_int64 p, npy_int64 q) {
    npy_int64 rp = find_root(parent, p), rq = find_root(parent, q);
    if (rp == rq) return;
    if (rp < rq) parent[rq] = rp; else parent[rp] = rq;
}

typedef struct {
    npy_int64 key;
    double x_lo;
    npy_int64 box;
} Reg;

static int reg_cmp(const void *pa, const void *pb) {
    const Reg *a = (const Reg *)pa, *b = (const Reg *)pb;
    if (a->key != b->key) return a->key < b->key ? -1 : 1;
    if (a->x_lo != b->x_lo) return a->x_lo < b->x_lo ? -1 : 1;
    return (a->box > b->box) - (a->box < b->box);
}

typedef struct {
    double x_lo;
    npy_int64 box;
} Box;

static int box_cmp(const void *pa, const void *pb) {
    const Box *a = (const Box *)pa, *b = (const Box *)pb;
    if (a->x_lo != b->x_lo) return a->x_lo < b->x_lo ? -1 : 1;
    return (a->box > b->box) - (a->box < b->box);
}

/* Below this many registrations one thread sweeps them all (a second costs more than it saves). */
#define PARALLEL_FROM 200000
#define MAX_PARTS 8
/* At most this much more memory (bytes) for the threads' forests and sweep lists. */
#define THREAD_MEMORY ((npy_intp)256 << 20)

/* Sweep the registrations [r0, r1) (whole cells, sorted) on x, merging touching boxes into parent. */
static void sweep(const Reg *regs, npy_intp r0, npy_intp r1, const double *B, npy_int64 *parent,
                  npy_int64 *active, int periodic, double tol) {
    npy_intp start = r0;
    while (start < r1) {
        npy_intp stop = start + 1;
        while (stop < r1 && regs[stop].key == regs[start].key) stop++;
        npy_intp n_active = 0;
        for (npy_intp q = start; q < stop; q++) {
            const npy_int64 b = regs[q].box;
            const double *bb = B + 6 * b;
            npy_intp kept = 0;
            for (npy_intp a = 0; a < n_active; a++) {
                const npy_int64 o = active[a];
                const double *ob = B + 6 * o;
                if (ob[1] + tol < bb[0]) continue;
                active[kept++] = o;
                /* Boxes with the same parent are in one set already (most touching pairs of a
                 * paving, once their neighbours are merged): no test, no merge, the same sets. */
                if (o != b && parent[o] != parent[b] && overlap(ob, bb, periodic, tol)) unite(parent, o, b);
            }
            n_active = kept;
            active[n_active++] = b;
        }
        start = stop;
    }
}

/* label(boxes (k, 6) float64, small (s,) int64 boxes to register, iy0, iy1, it0, it1 (k,) int64
 *       cell ranges, nt (0: not periodic), parent (k,) int64, periodic, tol)
 * Registers each small box in its cells, sorts by (cell, x_lo, box), sweeps each cell on x and merges. */
static PyObject *label(PyObject *self, PyObject *args) {
    PyArrayObject *boxes_o, *small_o, *iy0_o, *iy1_o, *it0_o, *it1_o, *parent_o;
    long long nt;
    int periodic;
    double tol;
    int threads = 1;
    if (!PyArg_ParseTuple(args, "O!O!O!O!O!O!LO!pd|i", &PyArray_Type, &boxes_o, &PyArray_Type, &small_o,
                          &PyArray_Type, &iy0_o, &PyArray_Type, &iy1_o, &PyArray_Type, &it0_o, &PyArray_Type,
                          &it1_o, &nt, &PyArray_Type, &parent_o, &periodic, &tol, &threads))
        return NULL;
    if (PyArray_TYPE(boxes_o) != NPY_FLOAT64 || PyArray_NDIM(boxes_o) != 2 || PyArray_DIM(boxes_o, 1) != 6 ||
        !PyArray_IS_C_CONTIGUOUS(boxes_o)) {
        PyErr_SetString(PyExc_ValueError, "boxes must be a C-contiguous (k, 6) float64 array");
        return NULL;
    }
    const npy_intp k = PyArray_DIM(boxes_o, 0);
    PyArrayObject *ints[6] = {small_o, iy0_o, iy1_o, it0_o, it1_o, parent_o};
    for (int i = 0; i < 6; i++) {
        if (PyArray_TYPE(ints[i]) != NPY_INT64 || PyArray_NDIM(ints[i]) != 1 || !PyArray_IS_C_CONTIGUOUS(ints[i]) ||
            (i > 0 && PyArray_DIM(ints[i], 0) != k)) {
            PyErr_SetString(PyExc_ValueError, "index arrays must be C-contiguous 1-D int64 of the right length");
            return NULL;
        }
    }
    if (!PyArray_ISWRITEABLE(parent_o)) {
        PyErr_SetString(PyExc_ValueError, "parent must be writeable");
        return NULL;
    }
    const double *B = (const double *)PyArray_DATA(boxes_o);
    const npy_int64 *small = (const npy_int64 *)PyArray_DATA(small_o);
    const npy_int64 *iy0 = (const npy_int64 *)PyArray_DATA(iy0_o), *iy1 = (const npy_int64 *)PyArray_DATA(iy1_o);
    const npy_int64 *it0 = (const npy_int64 *)PyArray_DATA(it0_o), *it1 = (const npy_int64 *)PyArray_DATA(it1_o);
    npy_int64 *parent = (npy_int64 *)PyArray_DATA(parent_o);
    const npy_intp s = PyArray_DIM(small_o, 0);
    for (npy_intp v = 0; v < k; v++) {
        if (parent[v] < 0 || parent[v] >= k) {
            PyErr_SetString(PyExc_IndexError, "parent index out of range");
            return NULL;
        }
    }
    npy_int64 R = 0, cy_min = 0, cy_max = 0, ct_min = 0, ct_max = 0;
    int first = 1;
    for (npy_intp i = 0; i < s; i++) {
        const npy_int64 b = small[i];
        if (b < 0 || b >= k || iy1[b] < iy0[b] || it1[b] < it0[b]) {
            PyErr_SetString(PyExc_ValueError, "bad box index or cell range");
            return NULL;
        }
        R += (iy1[b] - iy0[b] + 1) * (it1[b] - it0[b] + 1);
        if (first || iy0[b] < cy_min) cy_min = iy0[b];
        if (first || iy1[b] > cy_max) cy_max = iy1[b];
        first = 0;
    }
    /* Heading cells, wrapped when periodic: their smallest value, for the keys. */
    first = 1;
    for (npy_intp i = 0; i < s; i++) {
        const npy_int64 b = small[i];
        for (npy_int64 ct = it0[b]; ct <= it1[b]; ct++) {
            npy_int64 c = ct;
            if (nt > 0) { c %= nt; if (c < 0) c += nt; }
            if (first || c < ct_min) ct_min = c;
            if (first || c > ct_max) ct_max = c;
            first = 0;
        }
    }
    /* With few enough cells the registrations are put in cell order by a counting sort of the
     * boxes taken in x_lo order, else by qsort. */
    const npy_int64 ty_span = cy_max - cy_min + 1;
    const npy_int64 limit = 8 * (npy_int64)R + 65536, ct_span = ct_max - ct_min + 1;
    const int counting = ty_span <= limit && ct_span <= limit / ty_span;
    const npy_int64 n_keys = counting ? ct_span * ty_span : 0;
    Reg *regs = (Reg *)malloc(sizeof(Reg) * (R > 0 ? R : 1));
    Reg *sorted = counting ? (Reg *)malloc(sizeof(Reg) * (R > 0 ? R : 1)) : NULL;
    npy_int64 *active = (npy_int64 *)malloc(sizeof(npy_int64) * (R > 0 ? R : 1));
    npy_int64 *count = counting ? (npy_int64 *)calloc((size_t)n_keys + 1, sizeof(npy_int64)) : NULL;
    Box *order = (Box *)malloc(sizeof(Box) * (s > 0 ? s : 1));
    if (!regs || !active || !order || (counting && (!sorted || !count))) {
        free(regs);
        free(sorted);
        free(active);
        free(count);
        free(order);
        return PyErr_NoMemory();
    }
    Py_BEGIN_ALLOW_THREADS
    /* The boxes in x_lo order (ties by index): as given when already sorted (a paving's boxes are). */
    int in_order = 1;
    for (npy_intp i = 0; i < s; i++) {
        order[i].x_lo = B[6 * small[i]];
        order[i].box = small[i];
        if (i && box_cmp(&order[i - 1], &order[i]) > 0) in_order = 0;
    }
    if (!in_order) qsort(order, (size_t)s, sizeof(Box), box_cmp);
    npy_intp r = 0;
    for (npy_intp i = 0; i < s; i++) {
        const npy_int64 b = order[i].box;
        for (npy_int64 cy = iy0[b]; cy <= iy1[b]; cy++) {
            for (npy_int64 ct = it0[b]; ct <= it1[b]; ct++) {
                npy_int64 c = ct;
                if (nt > 0) { c %= nt; if (c < 0) c += nt; }
                regs[r].key = (c - ct_min) * ty_span + (cy - cy_min);
                regs[r].x_lo = B[6 * b];
                regs[r].box = b;
                r++;
            }
        }
    }
    if (counting) {
        /* Stable: within a cell the registrations keep the boxes' x_lo order. */
        for (npy_intp q = 0; q < R; q++) count[regs[q].key + 1]++;
        for (npy_int64 c = 0; c < n_keys; c++) count[c + 1] += count[c];
        for (npy_intp q = 0; q < R; q++) sorted[count[regs[q].key]++] = regs[q];
        Reg *t = regs;
        regs = sorted;
        sorted = t;
    } else {
        qsort(regs, (size_t)R, sizeof(Reg), reg_cmp);
    }
    /* The cells are independent until the merges: with threads, each sweeps a run of cells (about
     * as many registrations each) into a forest of its own, and the forests are merged at the
     * end. A set is a set whatever the order of its merges, so the labels do not change. */
    int parts = 1;
#ifdef _OPENMP
    if (threads > 1 && R >= PARALLEL_FROM) parts = threads < MAX_PARTS ? threads : MAX_PARTS;
#endif
    npy_intp bound[MAX_PARTS + 1];
    npy_int64 *forest[MAX_PARTS] = {parent};
    npy_int64 *scratch[MAX_PARTS] = {active};
    /* A sweep's list holds at most one cell's registrations. */
    npy_intp widest = 0;
    for (npy_intp q = 0, run = 0; q < R; q++) {
        run = (q > 0 && regs[q].key == regs[q - 1].key) ? run + 1 : 1;
        if (run > widest) widest = run;
    }
    while (parts > 1 && (npy_intp)(parts - 1) * (npy_intp)sizeof(npy_int64) * (k + widest) > THREAD_MEMORY)
        parts--;
    bound[0] = 0;
    for (int t = 1; t < parts; t++) {
        /* the first cell start at or after t R / parts */
        npy_intp at = bound[t - 1] > (R * t) / parts ? bound[t - 1] : (R * t) / parts;
        while (at < R && at > 0 && regs[at].key == regs[at - 1].key) at++;
        bound[t] = at;
    }
    bound[parts] = R;
    int ok = 1;
    const int made = parts;
    for (int t = 1; t < made; t++) {
        forest[t] = (npy_int64 *)malloc(sizeof(npy_int64) * (size_t)k);
        scratch[t] = (npy_int64 *)malloc(sizeof(npy_int64) * (size_t)(widest > 0 ? widest : 1));
        if (!forest[t] || !scratch[t]) ok = 0;
        else memcpy(forest[t], parent, sizeof(npy_int64) * (size_t)k);
    }
    if (!ok) { /* no room for the forests: one sweep, as without threads */
        parts = 1;
        bound[1] = R;
    }
#ifdef _OPENMP
#pragma omp parallel for num_threads(parts) schedule(static, 1) if (parts > 1)
#endif
    for (int t = 0; t < parts; t++)
        sweep(regs, bound[t], bound[t + 1], B, forest[t], scratch[t], periodic, tol);
    for (int t = 1; t < made; t++) {
        if (t < parts)
            for (npy_intp v = 0; v < k; v++) {
                const npy_int64 r = find_root(forest[t], v);
                if (r != v) unite(parent, v, r);
            }
        free(forest[t]);
        free(scratch[t]);
    }
    Py_END_ALLOW_THREADS
    free(regs);
    free(sorted);
    free(active);
    free(count);
    free(order);
    return PyLong_FromLongLong((long long)R);
}

static PyMethodDef methods[] = {
    {"label", label, METH_VARARGS, "Register boxes in their cells, sort, sweep and merge into parent."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_components", NULL, -1, methods};

PyMODINIT_FUNC PyInit__components(void) {
    import_array();
    return PyModule_Create(&module);
}
