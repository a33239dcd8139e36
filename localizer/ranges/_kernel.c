/*
 * Compiled core of the range engine (localizer.ranges._kernel): the per-triple tests of ranges.evaluate.
 *
 * Each function here is a port, operation for operation, of the numpy
 * reference in interval.py, sector.py and cellgrid.py: the same float
 * operations in the same order, rounded to nearest, each interval bound then
 * widened outwards by the same relative step (interval._down / _up), and the
 * same absolute slacks after libm's sin, cos, atan, acos and asin (1e-14 on
 * values of magnitude at most pi, 1e-12 on angles: glibc documents errors of
 * a few ulps at most, about 1e-16 here). Built with -ffp-contract=off so that
 * no multiply-add is fused, and without fast-math: the results are the
 * numpy engine's up to libm's last bits.
 *
 * A triple (box, beam, facet, kind) is evaluated independently of every
 * other one, so the loops run over threads (OpenMP) with the GIL released,
 * and their output does not depend on the number of threads.
 */
#define _GNU_SOURCE /* sincos */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <numpy/ufuncobject.h>

#include <fenv.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

/* ---- constants (interval.py, sector.py, cellgrid.py) ---- */
#define REL 4.440892098500626e-16 /* 2^-51 */
#define TINY 1e-300
#define TRIG_SLACK 1e-14
#define EXTREMUM_SLACK 1e-9
#define TURN_REL 8.881784197001252e-16 /* 2^-50 */
#define ETA 1e-9
#define ANGLE_SLACK 1e-12
#define GRID 4
#define INDEX_SLACK 1e-6

static const double PI = 3.141592653589793;
static const double TWO_PI = 6.283185307179586;
static double TWO_PI_LO, TWO_PI_HI; /* interval.two_pi(), set at import */
static uint64_t RANGE_MASKS[3][GRID][GRID];

/* Layout of the per-beam and per-facet tables passed from Python. */
enum { B_MOUNT_R, B_MOUNT_PHI, B_ALPHA, B_GAMMA, B_RHO_LO, B_RHO_HI, B_FREE_HI, B_COLS };
enum { F_AX, F_AY, F_BX, F_BY, F_LEN, F_ANGLE, F_COS_LO, F_COS_HI, F_SIN_LO, F_SIN_HI, F_COS, F_SIN, F_COLS };
/* Per triple frame, as sector.TripleFrame: lo, hi of each field. */
enum { T_U, T_V, T_PSI, T_SIN, T_COS, T_THETA, T_TX, T_TY, T_FIELDS };

typedef struct {
    double lo, hi;
} iv_t;

/* numpy's own float64 loops of arccos, arcsin, arctan and arctan2 (looked up at import): they
 * can differ from libm's in the last bit, and calling them keeps the kernel's bounds the numpy
 * engine's, bit for bit. libm's functions stand in when a loop cannot be found. */
typedef void (*loop_t)(char **, npy_intp const *, npy_intp const *, void *);
static loop_t L_ACOS, L_ASIN, L_ATAN, L_ATAN2, L_COS, L_SIN, L_HYPOT;
static void *D_ACOS, *D_ASIN, *D_ATAN, *D_ATAN2, *D_COS, *D_SIN, *D_HYPOT;

/* The sines and cosines of an interval's ends, kept where cos_sin computed them. */
typedef struct {
    double lo, hi;     /* the ends they are of */
    double s1, c1, s2, c2;
    int have;
} ends_t;

typedef struct {
    iv_t f[T_FIELDS];
} frame_t;

/* sector.witness_points for one triple: the shared part (mid pose in the facet's frame), with the
 * sine and cosine of the central beam's direction there (witness 0's). */
typedef struct {
    double u0, v0, tm;
    double sp0, cp0;
} wit_t;

typedef struct {
    /* inputs */
    const double *boxes;
    const int64_t *b, *i, *j;
    const int8_t *k;
    const double *beams, *facets;
    int inside_test, contract;
    /* outputs */
    uint8_t *out, *proven;
    double *enc;    /* (K, 6): x, y, theta enclosures */
    double *detail; /* optional (K, 2 T_FIELDS + 4): frame, rho_c, rays */
} job_t;

/* What one triple carries from the first pass of a chunk to the second. */
typedef struct {
    frame_t fr;
    iv_t rho_c;
    int contract; /* an echo triple left by never: contract it */
    int prove;    /* the always test is still to decide */
    iv_t prho;    /* its radii */
    wit_t W;      /* its witnesses' common part */
    ends_t ends;  /* sin and cos of the directions' ends */
    double t0, t1; /* the part of the facet (0 to 1 from its start) that witnesses may pass on */
} pending_t;

/* The beam directions of the last triple of a chunk that needed them (eval_first), by beam, facet
 * and heading bounds: they are a function of these alone, so the next triple with the same three
 * (the other half of a box split across x or y, beside it in a batch) takes them as they are. */
typedef struct {
    const pending_t *from; /* the triple holding them, or NULL */
    int64_t beam, facet;
    uint64_t theta_lo, theta_hi; /* the bounds' bits */
} directions_t;

#define CHUNK 256

/* One witness of one triple between the bearing's arctan2 and the offset's arctan. */
typedef struct {
    npy_intp t;
    iv_t dx, dy;
    double dist_lo, phi0;
} witness_t;

/* sincos of the arguments met lately in this thread's chunk (sincos_kept), direct-mapped on the
 * argument's bits. A box split across x or y leaves its halves the parent's headings, and a
 * child's triples sit beside its sibling's (bisect): the same beam directions, hence the same
 * arguments, come twice in a row. A hit returns the numbers sincos gave for those bits: the
 * results do not change. Only finite arguments are kept, so sincos raises FE_INVALID (the fast
 * pass's check) on each non-finite one as before. */
#define KEPT_BITS 9
typedef struct {
    uint64_t key; /* the argument's bits + 1; 0: empty */
    double s, c;
} kept_t;
static __thread __attribute__((tls_model("initial-exec"))) kept_t *KEPT;
static int KEEP_TRIG = 1; /* set_trig_cache */

static inline void sincos_kept(double a, double *s, double *c) {
    kept_t *table = KEPT;
    if (!table || !isfinite(a)) {
        sincos(a, s, c);
        return;
    }
    uint64_t u;
    memcpy(&u, &a, sizeof u);
    kept_t *e = table + ((u * 0x9E3779B97F4A7C15ull) >> (64 - KEPT_BITS));
    if (e->key == u + 1) {
        *s = e->s;
        *c = e->c;
        return;
    }
    sincos(a, s, c);
    e->key = u + 1;
    e->s = *s;
    e->c = *c;
}

/* The per-triple evaluation, exact (numpy's NaN-propagating minimum and maximum) ... */
#include "_kernel_eval.h"

/* ... and fast (plain minimum and maximum), every function renamed. */
#define KERNEL_EVAL_FAST
#define npmin npmin_fast
#define npmax npmax_fast
#define clip clip_fast
#define dn dn_fast
#define up up_fast
#define next_down next_down_fast
#define next_up next_up_fast
#define mk mk_fast
#define pt pt_fast
#define add add_fast
#define sub sub_fast
#define neg neg_fast
#define mid mid_fast
#define mul mul_fast
#define scale scale_fast
#define inter inter_fast
#define sqr sqr_fast
#define isqrt isqrt_fast
#define np_unary np_unary_fast
#define np_atan np_atan_fast
#define np_atan2 np_atan2_fast
#define iatan iatan_fast
#define divide_positive divide_positive_fast
#define npmod npmod_fast
#define mod4 mod4_fast
#define mod4_int mod4_int_fast
#define contains_shifted contains_shifted_fast
#define is_full is_full_fast
#define trig trig_fast
#define trig_point trig_point_fast
#define cos_sin_ends cos_sin_ends_fast
#define cos_sin cos_sin_fast
#define reduce_angle reduce_angle_fast
#define mount_offset mount_offset_fast
#define triple_frame triple_frame_fast
#define frame_directions frame_directions_fast
#define never_radius never_radius_fast
#define witness_base witness_base_fast
#define witness_point witness_point_fast
#define ray_args ray_args_fast
#define ray_finish ray_finish_fast
#define contract_theta contract_theta_fast
#define contract_xy contract_xy_fast
#define witnesses_possible witnesses_possible_fast
#define witness_in_reach witness_in_reach_fast
#define eval_first eval_first_fast
#define eval_second eval_second_fast
#define apply_loop apply_loop_fast
#define apply_binary apply_binary_fast
#define in_cone_possible in_cone_possible_fast
#define prove_rounds prove_rounds_fast
#define eval_range eval_range_fast
#include "_kernel_eval.h"
#undef npmin
#undef npmax
#undef clip
#undef dn
#undef up
#undef next_down
#undef next_up
#undef mk
#undef pt
#undef add
#undef sub
#undef neg
#undef mid
#undef mul
#undef scale
#undef inter
#undef sqr
#undef isqrt
#undef np_unary
#undef np_atan
#undef np_atan2
#undef iatan
#undef divide_positive
#undef npmod
#undef mod4
#undef mod4_int
#undef contains_shifted
#undef is_full
#undef trig
#undef trig_point
#undef cos_sin_ends
#undef cos_sin
#undef reduce_angle
#undef mount_offset
#undef triple_frame
#undef frame_directions
#undef never_radius
#undef witness_base
#undef witness_point
#undef ray_args
#undef ray_finish
#undef contract_theta
#undef contract_xy
#undef witnesses_possible
#undef witness_in_reach
#undef eval_first
#undef eval_second
#undef apply_loop
#undef apply_binary
#undef in_cone_possible
#undef prove_rounds
#undef eval_range
#undef KERNEL_EVAL_FAST

/* Whether any of the n numbers is a NaN. */
static int any_nan(const double *a, npy_intp n) {
    int found = 0;
    for (npy_intp q = 0; q < n; q++) found |= a[q] != a[q];
    return found;
}

/* Whether a NaN is among the evaluation's inputs (the boxes, the beam and facet tables): then
 * only the exact functions run, since a NaN given is not made and raises nothing. */
static int nan_given(const double *boxes, npy_intp n_boxes, PyArrayObject *beams, PyArrayObject *facets) {
    return any_nan(boxes, 6 * n_boxes) || any_nan((const double *)PyArray_DATA(beams), PyArray_SIZE(beams)) ||
           any_nan((const double *)PyArray_DATA(facets), PyArray_SIZE(facets));
}

/* Triples [t0, t1) in chunks: each chunk by the fast functions, and again by the exact ones
 * where that made a NaN (raised FE_INVALID, cleared before each chunk). Both write every
 * output of every triple of the chunk, so the second pass replaces the first: the results
 * are always the exact functions'. The flag is per thread, and the compiler cannot move the
 * chunk's stores past fetestexcept, an external call. `exact`: the exact functions alone
 * (a NaN among the inputs). */
static void eval_checked(const job_t *J, npy_intp t0, npy_intp t1, int exact) {
    kept_t table[1 << KEPT_BITS], *outer = KEPT;
    if (KEEP_TRIG) memset(table, 0, sizeof table);
    KEPT = KEEP_TRIG ? table : NULL;
    if (exact) {
        eval_range(J, t0, t1);
    } else {
        for (npy_intp c0 = t0; c0 < t1; c0 += CHUNK) {
            npy_intp c1 = c0 + CHUNK < t1 ? c0 + CHUNK : t1;
            feclearexcept(FE_INVALID);
            eval_range_fast(J, c0, c1);
            if (fetestexcept(FE_INVALID)) eval_range(J, c0, c1);
        }
    }
    KEPT = outer;
}

/* Index along dimension d (x, y, θ) of cell c of a box's G x G x G grid (cellgrid.CELL_INDEX). */
static inline int cell_index(int c, int d) {
    return d == 0 ? c % GRID : d == 1 ? (c / GRID) % GRID : c / (GRID * GRID);
}

/* cellgrid.triple_cells for one triple. An index is clip(floor(q), 0, GRID - 1) of a finite q (else
 * 0 or GRID - 1): on [0, GRID - 1] floor is the truncation, and below 0 or past GRID - 1 both give
 * the clipped end, so q is clipped, then truncated. The same numbers, and with SSE2 (every x86-64)
 * both ends of a dimension in one division: one instruction computes both quotients, each
 * correctly rounded as alone, and no branch depends on the data (a branch per dimension and end
 * cost four times as much). */
#ifdef __SSE2__
static inline uint64_t triple_cells(const double *box, const double *enc) {
    const __m128d grid = _mm_set1_pd((double)GRID), slack = _mm_set_pd(INDEX_SLACK, -INDEX_SLACK);
    const __m128d zero = _mm_setzero_pd(), top = _mm_set1_pd((double)(GRID - 1));
    const __m128d largest = _mm_set1_pd(DBL_MAX), magnitude = _mm_castsi128_pd(_mm_set1_epi64x(INT64_MAX));
    uint64_t mask = ~(uint64_t)0;
    int empty = 0;
    for (int d = 0; d < 3; d++) {
        double lo = box[2 * d], w = box[2 * d + 1] - lo;
        int ok = w > 0;
        __m128d e = _mm_loadu_pd(enc + 2 * d); /* the enclosure's ends, lo in the low lane */
        __m128d q = _mm_div_pd(_mm_sub_pd(e, _mm_set1_pd(lo)), _mm_set1_pd(ok ? w : 1.0));
        q = _mm_add_pd(_mm_mul_pd(q, grid), slack); /* adding -INDEX_SLACK subtracts it exactly */
        int finite = _mm_movemask_pd(_mm_cmple_pd(_mm_and_pd(q, magnitude), largest)); /* NaN: not */
        __m128i idx = _mm_cvttpd_epi32(_mm_min_pd(_mm_max_pd(q, zero), top));
        int i0 = _mm_cvtsi128_si32(idx), i1 = _mm_cvtsi128_si32(_mm_shuffle_epi32(idx, 1));
        i0 = ok && (finite & 1) ? i0 : 0;
        i1 = ok && (finite & 2) ? i1 : GRID - 1;
        empty |= !(enc[2 * d] <= enc[2 * d + 1]);
        mask &= RANGE_MASKS[d][i0][i1 > i0 ? i1 : i0];
    }
    return empty ? 0 : mask;
}
#else
static inline uint64_t triple_cells(const double *box, const double *enc) {
    uint64_t mask = ~(uint64_t)0;
    for (int d = 0; d < 3; d++) {
        double lo = box[2 * d], w = box[2 * d + 1] - lo;
        int ok = w > 0;
        double safe = ok ? w : 1.0;
        double clo = enc[2 * d], chi = enc[2 * d + 1];
        double a0 = (clo - lo) / safe * GRID - INDEX_SLACK;
        double a1 = (chi - lo) / safe * GRID + INDEX_SLACK;
        int i0 = (ok && isfinite(a0)) ? (int)clip(a0, 0, GRID - 1) : 0;
        int i1 = (ok && isfinite(a1)) ? (int)clip(a1, 0, GRID - 1) : GRID - 1;
        if (!(clo <= chi)) return 0;
        mask &= RANGE_MASKS[d][i0][i1 > i0 ? i1 : i0];
    }
    return mask;
}
#endif

/* distfield.point_segment_distance for one point and facet (ax, ay, bx, by). */
static inline void seg_offset(double px, double py, const double *f, double *ex, double *ey) {
    double ax = f[0], ay = f[1], dx = f[2] - ax, dy = f[3] - ay;
    double ll = dx * dx + dy * dy;
    double t = clip(((px - ax) * dx + (py - ay) * dy) / (ll > 0 ? ll : 1.0), 0.0, 1.0);
    *ex = px - (ax + t * dx);
    *ey = py - (ay + t * dy);
}

/* hypot(x, y) <= limit, as libm's hypot decides it (numpy's np.hypot calls it), mostly without it:
 * sqrt(x x + y y) rounded is within 3 u of the exact value and libm's hypot within 1 u (u = 2^-53),
 * so outside a relative margin of 1e-15 about the limit the cheap value decides the same way. */
static inline int hypot_le(double x, double y, double limit) {
    double h2 = x * x + y * y;
    if (h2 > 1e-280 && h2 < 1e280 && limit > 0 && limit < 1e140) {
        double h = sqrt(h2);
        if (h <= limit * (1 - 1e-15)) return 1;
        if (h >= limit * (1 + 1e-15)) return 0;
    }
    return hypot(x, y) <= limit;
}

/* distfield's outward slack on a distance: x (1 + _REL) + _ABS. */
static inline double field_slack(double x) { return x * (1 + 1e-12) + 1e-9; }

/* Whether facet f may meet the disc (px, py, r): distfield's float test with its slack. */
static inline int in_disc(double px, double py, double r, const double *f) {
    double ex, ey;
    seg_offset(px, py, f, &ex, &ey);
    return hypot_le(ex, ey, field_slack(r));
}

/* 1 when facet f's bounding box lies farther from (px, py) than in_disc's limit for r, by a margin of
 * 1e-12 of the coordinates' magnitudes (in_disc's roundings are below 1e-15 of them): in_disc then
 * fails, and a search over a grid's cells, where most facets are far, skips its division and
 * square root. Where most facets are near (the triples' own facets), the test would only add work. */
static inline int beyond_disc(double px, double py, double r, const double *f) {
    double limit = field_slack(r);
    double gx = npmax(npmax(npmin(f[0], f[2]) - px, px - npmax(f[0], f[2])), 0.0);
    double gy = npmax(npmax(npmin(f[1], f[3]) - py, py - npmax(f[1], f[3])), 0.0);
    double size = fabs(px) + fabs(py) + fabs(f[0]) + fabs(f[1]) + fabs(f[2]) + fabs(f[3]) + limit;
    double far = limit + 1e-12 * size;
    return gx * gx + gy * gy > far * far;
}

static int cmp_i64(const void *a, const void *b) {
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* ---- Python bindings ---- */

static PyArrayObject *as_array(PyObject *o, int type, int ndim, npy_intp cols, const char *name) {
    PyArrayObject *a = (PyArrayObject *)PyArray_FROMANY(o, type, ndim, ndim, NPY_ARRAY_IN_ARRAY);
    if (a == NULL) return NULL;
    if (ndim == 2 && PyArray_DIM(a, 1) != cols) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd columns", name, (Py_ssize_t)cols);
        Py_DECREF(a);
        return NULL;
    }
    return a;
}

static int check_index(PyArrayObject *idx, npy_intp bound, npy_intp n, const char *name) {
    if (PyArray_DIM(idx, 0) != n) {
        PyErr_Format(PyExc_ValueError, "%s must have one entry per triple", name);
        return 0;
    }
    const int64_t *p = (const int64_t *)PyArray_DATA(idx);
    for (npy_intp t = 0; t < n; t++) {
        if (p[t] < 0 || p[t] >= bound) {
            PyErr_Format(PyExc_IndexError, "%s[%zd] = %lld is out of range", name, (Py_ssize_t)t,
                         (long long)p[t]);
            return 0;
        }
    }
    return 1;
}

static void set_threads(int jobs) {
#ifdef _OPENMP
    if (jobs > 0) omp_set_num_threads(jobs);
#else
    (void)jobs;
#endif
}

static PyObject *py_evaluate(PyObject *self, PyObject *args, PyObject *kw) {
    static char *names[] = {"boxes", "b",       "i",    "j",      "k", "beams", "facets", "inside_test",
                            "contract", "jobs", "detail", NULL};
    PyObject *o_boxes, *o_b, *o_i, *o_j, *o_k, *o_beams, *o_facets;
    int inside_test = 1, contract = 1, jobs = 0, want_detail = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOOOOO|ppip", names, &o_boxes, &o_b, &o_i, &o_j, &o_k,
                                     &o_beams, &o_facets, &inside_test, &contract, &jobs, &want_detail))
        return NULL;
    PyArrayObject *boxes = NULL, *b = NULL, *i = NULL, *j = NULL, *k = NULL, *beams = NULL, *facets = NULL;
    PyArrayObject *out = NULL, *proven = NULL, *enc = NULL, *detail = NULL;
    PyObject *result = NULL;
    if (!(boxes = as_array(o_boxes, NPY_DOUBLE, 2, 6, "boxes"))) goto done;
    if (!(b = as_array(o_b, NPY_INT64, 1, 0, "b"))) goto done;
    if (!(i = as_array(o_i, NPY_INT64, 1, 0, "i"))) goto done;
    if (!(j = as_array(o_j, NPY_INT64, 1, 0, "j"))) goto done;
    if (!(k = as_array(o_k, NPY_INT8, 1, 0, "k"))) goto done;
    if (!(beams = as_array(o_beams, NPY_DOUBLE, 2, B_COLS, "beams"))) goto done;
    if (!(facets = as_array(o_facets, NPY_DOUBLE, 2, F_COLS, "facets"))) goto done;
    npy_intp n = PyArray_DIM(b, 0);
    if (!check_index(b, PyArray_DIM(boxes, 0), n, "b") || !check_index(i, PyArray_DIM(beams, 0), n, "i") ||
        !check_index(j, PyArray_DIM(facets, 0), n, "j"))
        goto done;
    if (PyArray_DIM(k, 0) != n) {
        PyErr_SetString(PyExc_ValueError, "k must have one entry per triple");
        goto done;
    }
    npy_intp dims2[2] = {n, 6};
    out = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_BOOL);
    proven = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_BOOL);
    enc = (PyArrayObject *)PyArray_SimpleNew(2, dims2, NPY_DOUBLE);
    if (!out || !proven || !enc) goto done;
    if (want_detail) {
        npy_intp dd[2] = {n, 2 * T_FIELDS + 4};
        if (!(detail = (PyArrayObject *)PyArray_SimpleNew(2, dd, NPY_DOUBLE))) goto done;
    }
    job_t J = {(const double *)PyArray_DATA(boxes),
               (const int64_t *)PyArray_DATA(b),
               (const int64_t *)PyArray_DATA(i),
               (const int64_t *)PyArray_DATA(j),
               (const int8_t *)PyArray_DATA(k),
               (const double *)PyArray_DATA(beams),
               (const double *)PyArray_DATA(facets),
               inside_test,
               contract,
               (uint8_t *)PyArray_DATA(out),
               (uint8_t *)PyArray_DATA(proven),
               (double *)PyArray_DATA(enc),
               detail ? (double *)PyArray_DATA(detail) : NULL};
    int exact = nan_given(J.boxes, PyArray_DIM(boxes, 0), beams, facets);
    Py_BEGIN_ALLOW_THREADS;
    set_threads(jobs);
    {
        npy_intp blocks = (n + CHUNK - 1) / CHUNK;
#pragma omp parallel for schedule(dynamic, 4) if (n > 2048)
        for (npy_intp q = 0; q < blocks; q++)
            eval_checked(&J, q * CHUNK, (q + 1) * CHUNK < n ? (q + 1) * CHUNK : n, exact);
    }
    Py_END_ALLOW_THREADS;
    if (detail)
        result = Py_BuildValue("OOOO", out, proven, enc, detail);
    else
        result = Py_BuildValue("OOO", out, proven, enc);
done:
    Py_XDECREF(boxes);
    Py_XDECREF(b);
    Py_XDECREF(i);
    Py_XDECREF(j);
    Py_XDECREF(k);
    Py_XDECREF(beams);
    Py_XDECREF(facets);
    Py_XDECREF(out);
    Py_XDECREF(proven);
    Py_XDECREF(enc);
    Py_XDECREF(detail);
    return result;
}

static PyObject *py_triple_cells(PyObject *self, PyObject *args, PyObject *kw) {
    static char *names[] = {"boxes", "b", "enc", "jobs", NULL};
    PyObject *o_boxes, *o_b, *o_enc;
    int jobs = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOO|i", names, &o_boxes, &o_b, &o_enc, &jobs)) return NULL;
    PyArrayObject *boxes = NULL, *b = NULL, *enc = NULL, *mask = NULL;
    PyObject *result = NULL;
    if (!(boxes = as_array(o_boxes, NPY_DOUBLE, 2, 6, "boxes"))) goto done;
    if (!(b = as_array(o_b, NPY_INT64, 1, 0, "b"))) goto done;
    if (!(enc = as_array(o_enc, NPY_DOUBLE, 2, 6, "enc"))) goto done;
    npy_intp n = PyArray_DIM(b, 0);
    if (!check_index(b, PyArray_DIM(boxes, 0), n, "b")) goto done;
    if (PyArray_DIM(enc, 0) != n) {
        PyErr_SetString(PyExc_ValueError, "enc must have one row per triple");
        goto done;
    }
    if (!(mask = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_UINT64))) goto done;
    const double *pb = (const double *)PyArray_DATA(boxes), *pe = (const double *)PyArray_DATA(enc);
    const int64_t *ib = (const int64_t *)PyArray_DATA(b);
    uint64_t *pm = (uint64_t *)PyArray_DATA(mask);
    Py_BEGIN_ALLOW_THREADS;
    set_threads(jobs);
#pragma omp parallel for schedule(static, 1024) if (n > 8192)
    for (npy_intp t = 0; t < n; t++) pm[t] = triple_cells(pb + 6 * ib[t], pe + 6 * t);
    Py_END_ALLOW_THREADS;
    result = (PyObject *)mask;
    Py_INCREF(result);
done:
    Py_XDECREF(boxes);
    Py_XDECREF(b);
    Py_XDECREF(enc);
    Py_XDECREF(mask);
    return result;
}

static PyObject *py_cos_sin(PyObject *self, PyObject *args) {
    PyObject *o_lo, *o_hi;
    if (!PyArg_ParseTuple(args, "OO", &o_lo, &o_hi)) return NULL;
    PyArrayObject *lo = as_array(o_lo, NPY_DOUBLE, 1, 0, "lo"), *hi = NULL, *res = NULL;
    PyObject *result = NULL;
    if (!lo || !(hi = as_array(o_hi, NPY_DOUBLE, 1, 0, "hi"))) goto done;
    npy_intp n = PyArray_DIM(lo, 0);
    if (PyArray_DIM(hi, 0) != n) {
        PyErr_SetString(PyExc_ValueError, "lo and hi must have the same length");
        goto done;
    }
    npy_intp dims[2] = {n, 4};
    if (!(res = (PyArrayObject *)PyArray_SimpleNew(2, dims, NPY_DOUBLE))) goto done;
    const double *pl = (const double *)PyArray_DATA(lo), *ph = (const double *)PyArray_DATA(hi);
    double *pr = (double *)PyArray_DATA(res);
    for (npy_intp t = 0; t < n; t++) {
        iv_t c, s;
        cos_sin(mk(pl[t], ph[t]), &c, &s);
        pr[4 * t] = c.lo;
        pr[4 * t + 1] = c.hi;
        pr[4 * t + 2] = s.lo;
        pr[4 * t + 3] = s.hi;
    }
    result = (PyObject *)res;
    Py_INCREF(result);
done:
    Py_XDECREF(lo);
    Py_XDECREF(hi);
    Py_XDECREF(res);
    return result;
}

static PyObject *py_disc_keep(PyObject *self, PyObject *args, PyObject *kw) {
    static char *names[] = {"pos", "cx", "cy", "r", "segments", "j", "jobs", NULL};
    PyObject *o_pos, *o_cx, *o_cy, *o_r, *o_f, *o_j;
    int jobs = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOOOO|i", names, &o_pos, &o_cx, &o_cy, &o_r, &o_f, &o_j, &jobs))
        return NULL;
    PyArrayObject *pos = NULL, *cx = NULL, *cy = NULL, *r = NULL, *f = NULL, *j = NULL, *keep = NULL;
    PyObject *result = NULL;
    if (!(pos = as_array(o_pos, NPY_INT64, 1, 0, "pos")) || !(cx = as_array(o_cx, NPY_DOUBLE, 1, 0, "cx")) ||
        !(cy = as_array(o_cy, NPY_DOUBLE, 1, 0, "cy")) || !(r = as_array(o_r, NPY_DOUBLE, 1, 0, "r")) ||
        !(f = as_array(o_f, NPY_DOUBLE, 2, 4, "segments")) || !(j = as_array(o_j, NPY_INT64, 1, 0, "j")))
        goto done;
    npy_intp n = PyArray_DIM(pos, 0), np_ = PyArray_DIM(cx, 0);
    if (PyArray_DIM(cy, 0) != np_ || PyArray_DIM(r, 0) != np_) {
        PyErr_SetString(PyExc_ValueError, "cx, cy and r must have the same length");
        goto done;
    }
    if (!check_index(j, PyArray_DIM(f, 0), n, "j")) goto done;
    const int64_t *pp = (const int64_t *)PyArray_DATA(pos), *pj = (const int64_t *)PyArray_DATA(j);
    for (npy_intp t = 0; t < n; t++)
        if (pp[t] >= np_) {
            PyErr_SetString(PyExc_IndexError, "pos out of range");
            goto done;
        }
    if (!(keep = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_BOOL))) goto done;
    const double *px = (const double *)PyArray_DATA(cx), *py = (const double *)PyArray_DATA(cy);
    const double *pr = (const double *)PyArray_DATA(r), *pf = (const double *)PyArray_DATA(f);
    uint8_t *pk = (uint8_t *)PyArray_DATA(keep);
    Py_BEGIN_ALLOW_THREADS;
    set_threads(jobs);
#pragma omp parallel for schedule(static, 1024) if (n > 16384)
    for (npy_intp t = 0; t < n; t++) {
        int64_t q = pp[t];
        pk[t] = q >= 0 && in_disc(px[q], py[q], pr[q], pf + 4 * pj[t]);
    }
    Py_END_ALLOW_THREADS;
    result = (PyObject *)keep;
    Py_INCREF(result);
done:
    Py_XDECREF(pos);
    Py_XDECREF(cx);
    Py_XDECREF(cy);
    Py_XDECREF(r);
    Py_XDECREF(f);
    Py_XDECREF(j);
    Py_XDECREF(keep);
    return result;
}

typedef struct {
    double x0, y0, cell;
    int64_t nx, ny;
    const int64_t *start, *items;
    const double *facets;
} facet_grid_t;

/* The grid's cells among the 3 x 3 around (px, py) (FacetGrid.neighbourhood's order): -> how many. */
static int cells_around(const facet_grid_t *G, double px, double py, int64_t cells[9]) {
    double fx = floor((px - G->x0) / G->cell), fy = floor((py - G->y0) / G->cell);
    if (!(isfinite(fx) && isfinite(fy))) return 0;
    int64_t ix = (int64_t)fx, iy = (int64_t)fy;
    int n = 0;
    for (int dx = -1; dx <= 1; dx++)
        for (int dy = -1; dy <= 1; dy++) {
            int64_t jx = ix + dx, jy = iy + dy;
            if (jx >= 0 && jx < G->nx && jy >= 0 && jy < G->ny) cells[n++] = jy * G->nx + jx;
        }
    return n;
}

/* FacetGrid.near for one query: its facets within radius r, sorted, once each, appended to *out. */
static int near_one(const facet_grid_t *G, double px, double py, double r, int64_t **cand, npy_intp *ccap,
                    npy_intp *nc_out) {
    npy_intp nc = 0;
    int64_t cells[9];
    int n_cells = cells_around(G, px, py, cells);
    for (int c = 0; c < n_cells; c++)
        for (int64_t e = G->start[cells[c]]; e < G->start[cells[c] + 1]; e++) {
            int64_t fid = G->items[e];
            const double *f = G->facets + 4 * fid;
            if (beyond_disc(px, py, r, f) || !in_disc(px, py, r, f)) continue;
            if (nc == *ccap) {
                int64_t *grown = (int64_t *)realloc(*cand, 2 * (size_t)*ccap * sizeof(int64_t));
                if (!grown) return 0;
                *cand = grown;
                *ccap *= 2;
            }
            (*cand)[nc++] = fid;
        }
    int64_t *v = *cand;
    if (nc <= 32) { /* a few facets (the common case): insertion sort, no comparator calls */
        for (npy_intp c = 1; c < nc; c++) {
            int64_t x = v[c];
            npy_intp d = c;
            for (; d > 0 && v[d - 1] > x; d--) v[d] = v[d - 1];
            v[d] = x;
        }
    } else {
        qsort(v, (size_t)nc, sizeof(int64_t), cmp_i64);
    }
    npy_intp u = 0;
    for (npy_intp c = 0; c < nc; c++)
        if (!c || (*cand)[c] != (*cand)[c - 1]) (*cand)[u++] = (*cand)[c];
    *nc_out = u;
    return 1;
}

/* A facet grid's CSR arrays: start (cells + 1) nondecreasing within the items, items within the m
 * facets. -> 0 with an IndexError set otherwise. */
static int check_grid(const int64_t *start, npy_intp cells, const int64_t *items, npy_intp n_items, npy_intp m) {
    for (npy_intp c = 0; c <= cells; c++)
        if (start[c] < 0 || start[c] > n_items || (c && start[c] < start[c - 1])) {
            PyErr_SetString(PyExc_IndexError, "grid start out of range");
            return 0;
        }
    for (npy_intp e = 0; e < n_items; e++)
        if (items[e] < 0 || items[e] >= m) {
            PyErr_SetString(PyExc_IndexError, "grid item out of range");
            return 0;
        }
    return 1;
}

/* The least distance from (px, py) to the facets of the 3 x 3 cells around it, at most `cap`
 * (distfield.nearest_facet_distance for one point). A facet whose sqrt(x x + y y) exceeds the best so
 * far by more than the 1e-15 margin of hypot_le cannot lower it and is passed over; every other one
 * takes libm's hypot, as the numpy path does, so the minimum is the same number. */
static double nearest_one(const facet_grid_t *G, double px, double py, double cap) {
    double best = cap;
    int64_t cells[9];
    int n_cells = cells_around(G, px, py, cells);
    for (int c = 0; c < n_cells; c++)
        for (int64_t e = G->start[cells[c]]; e < G->start[cells[c] + 1]; e++) {
            double ex, ey;
            seg_offset(px, py, G->facets + 4 * G->items[e], &ex, &ey);
            double h2 = ex * ex + ey * ey;
            if (h2 > 1e-280 && h2 < 1e280 && best < 1e140 && sqrt(h2) * (1 - 1e-15) > best) continue;
            best = npmin(best, hypot(ex, ey));
        }
    return best;
}

/* distfield.nearest_facet_distance: per point, nearest_one over threads. */
static PyObject *py_nearest_facet(PyObject *self, PyObject *args) {
    PyObject *o_cx, *o_cy, *o_start, *o_items, *o_f;
    double x0, y0, cell, cap;
    long long nx, ny;
    int jobs = 0;
    if (!PyArg_ParseTuple(args, "OOdddLLOOOd|i", &o_cx, &o_cy, &x0, &y0, &cell, &nx, &ny, &o_start, &o_items, &o_f,
                          &cap, &jobs))
        return NULL;
    PyArrayObject *cx = NULL, *cy = NULL, *st = NULL, *it = NULL, *f = NULL, *out = NULL;
    PyObject *result = NULL;
    if (!(cx = as_array(o_cx, NPY_DOUBLE, 1, 0, "cx")) || !(cy = as_array(o_cy, NPY_DOUBLE, 1, 0, "cy")) ||
        !(st = as_array(o_start, NPY_INT64, 1, 0, "start")) || !(it = as_array(o_items, NPY_INT64, 1, 0, "items")) ||
        !(f = as_array(o_f, NPY_DOUBLE, 2, 4, "facets")))
        goto done;
    npy_intp k = PyArray_DIM(cx, 0), m = PyArray_DIM(f, 0), n_items = PyArray_DIM(it, 0);
    if (PyArray_DIM(cy, 0) != k || nx < 1 || ny < 1 || PyArray_DIM(st, 0) != nx * ny + 1) {
        PyErr_SetString(PyExc_ValueError, "inconsistent grid arrays");
        goto done;
    }
    const int64_t *ps = (const int64_t *)PyArray_DATA(st), *pi = (const int64_t *)PyArray_DATA(it);
    if (!check_grid(ps, nx * ny, pi, n_items, m)) goto done;
    if (!(out = (PyArrayObject *)PyArray_SimpleNew(1, &k, NPY_DOUBLE))) goto done;
    {
        const double *px = (const double *)PyArray_DATA(cx), *py = (const double *)PyArray_DATA(cy);
        double *po = (double *)PyArray_DATA(out);
        facet_grid_t G = {x0, y0, cell, nx, ny, ps, pi, (const double *)PyArray_DATA(f)};
        Py_BEGIN_ALLOW_THREADS;
        set_threads(jobs);
#pragma omp parallel for schedule(dynamic, 1024) if (k > 8192)
        for (npy_intp q = 0; q < k; q++) po[q] = nearest_one(&G, px[q], py[q], cap);
        Py_END_ALLOW_THREADS;
    }
    result = (PyObject *)out;
    Py_INCREF(result);
done:
    Py_XDECREF(cx);
    Py_XDECREF(cy);
    Py_XDECREF(st);
    Py_XDECREF(it);
    Py_XDECREF(f);
    Py_XDECREF(out);
    return result;
}

/* distfield.FacetGrid.near: (query, facet) pairs within radius, sorted by query then facet. */
static PyObject *py_grid_near(PyObject *self, PyObject *args) {
    PyObject *o_cx, *o_cy, *o_r, *o_start, *o_items, *o_f;
    double x0, y0, cell;
    long long nx, ny;
    if (!PyArg_ParseTuple(args, "OOOdddLLOOO", &o_cx, &o_cy, &o_r, &x0, &y0, &cell, &nx, &ny, &o_start, &o_items,
                          &o_f))
        return NULL;
    PyArrayObject *cx = NULL, *cy = NULL, *r = NULL, *st = NULL, *it = NULL, *f = NULL, *oq = NULL, *of = NULL;
    PyObject *result = NULL;
    int64_t *buf = NULL, *cand = NULL;
    if (!(cx = as_array(o_cx, NPY_DOUBLE, 1, 0, "cx")) || !(cy = as_array(o_cy, NPY_DOUBLE, 1, 0, "cy")) ||
        !(r = as_array(o_r, NPY_DOUBLE, 1, 0, "radius")) || !(st = as_array(o_start, NPY_INT64, 1, 0, "start")) ||
        !(it = as_array(o_items, NPY_INT64, 1, 0, "items")) || !(f = as_array(o_f, NPY_DOUBLE, 2, 4, "facets")))
        goto done;
    npy_intp k = PyArray_DIM(cx, 0), m = PyArray_DIM(f, 0), n_items = PyArray_DIM(it, 0);
    if (PyArray_DIM(cy, 0) != k || PyArray_DIM(r, 0) != k || PyArray_DIM(st, 0) != nx * ny + 1) {
        PyErr_SetString(PyExc_ValueError, "inconsistent grid arrays");
        goto done;
    }
    const double *px = (const double *)PyArray_DATA(cx), *py = (const double *)PyArray_DATA(cy);
    const double *pr = (const double *)PyArray_DATA(r), *pf = (const double *)PyArray_DATA(f);
    const int64_t *ps = (const int64_t *)PyArray_DATA(st), *pi = (const int64_t *)PyArray_DATA(it);
    if (!check_grid(ps, nx * ny, pi, n_items, m)) goto done;
    npy_intp cap = 1024, used = 0, ccap = 256;
    buf = (int64_t *)malloc(2 * cap * sizeof(int64_t));
    cand = (int64_t *)malloc(ccap * sizeof(int64_t));
    if (!buf || !cand) {
        PyErr_NoMemory();
        goto done;
    }
    facet_grid_t G = {x0, y0, cell, nx, ny, ps, pi, pf};
    for (npy_intp q = 0; q < k; q++) {
        npy_intp nc = 0;
        if (!near_one(&G, px[q], py[q], pr[q], &cand, &ccap, &nc)) {
            PyErr_NoMemory();
            goto done;
        }
        for (npy_intp c = 0; c < nc; c++) {
            if (used == cap) {
                int64_t *grown = (int64_t *)realloc(buf, 4 * cap * sizeof(int64_t));
                if (!grown) {
                    PyErr_NoMemory();
                    goto done;
                }
                buf = grown;
                cap *= 2;
            }
            buf[2 * used] = q;
            buf[2 * used + 1] = cand[c];
            used++;
        }
    }
    if (!(oq = (PyArrayObject *)PyArray_SimpleNew(1, &used, NPY_INT64)) ||
        !(of = (PyArrayObject *)PyArray_SimpleNew(1, &used, NPY_INT64)))
        goto done;
    for (npy_intp t = 0; t < used; t++) {
        ((int64_t *)PyArray_DATA(oq))[t] = buf[2 * t];
        ((int64_t *)PyArray_DATA(of))[t] = buf[2 * t + 1];
    }
    result = Py_BuildValue("OO", oq, of);
done:
    free(buf);
    free(cand);
    Py_XDECREF(cx);
    Py_XDECREF(cy);
    Py_XDECREF(r);
    Py_XDECREF(st);
    Py_XDECREF(it);
    Py_XDECREF(f);
    Py_XDECREF(oq);
    Py_XDECREF(of);
    return result;
}

/* ---- pointcheck.explain at many poses (pointbatch.explain_poses) ---- */

/* pointcheck's constants: the reaching prefilter's slack and the sector disc's (GAP_TIE comes as
 * an argument). */
#define REACH_REL 1e-9
#define REACH_ABS 1e-12
#define DISC_REL 1e-9
#define DISC_ABS 1e-9

/* What every pose of one call shares: the facets, the readings (lo_r, hi_r as sector_pairs makes
 * them), the facet grid (NULL: every facet, behind the reaching prefilter) and the tie of gaps. */
typedef struct {
    npy_intp n, m;
    const double *facets; /* (m, 4) */
    const double *mounts, *angles, *gam, *d, *lo_r, *hi_r, *disc_sin; /* per reading */
    const facet_grid_t *G;
    double tie;
} explain_t;

/* pointcheck._quadratic_le: the s with a s^2 + b s + c <= 0 for a > 0 (empty: lo > hi). */
static inline void quadratic_le(double a, double b, double c, double *lo, double *hi) {
    double disc = b * b - 4 * a * c;
    double r = sqrt(npmax(disc, 0.0));
    *lo = disc < 0 ? 1.0 : (-b - r) / (2 * a);
    *hi = disc < 0 ? 0.0 : (-b + r) / (2 * a);
}

/* pointcheck._linear_ge: [lo, hi] restricted to c0 + c1 s >= 0. */
static inline void linear_ge(double c0, double c1, double *lo, double *hi) {
    double root = -c0 / c1;
    if (c1 > 0) *lo = npmax(*lo, root);
    if (c1 < 0) *hi = npmin(*hi, root);
    if (c1 == 0 && c0 < 0) {
        *lo = 1.0;
        *hi = 0.0;
    }
}

/* A facet A + s D seen from the sensor T: A - T, D, and |A + s D - T|^2 = qa s^2 + qb s + qc
 * (ad = (A - T) . D), as sector_pairs and _reaching_pairs compute them. */
typedef struct {
    double a0, a1, d0, d1, qa, ad, qb, qc;
} pair_t;

static inline pair_t facet_from(const double *f, double t0, double t1) {
    pair_t g;
    g.a0 = f[0] - t0;
    g.a1 = f[1] - t1;
    g.d0 = f[2] - f[0];
    g.d1 = f[3] - f[1];
    g.qa = g.d0 * g.d0 + g.d1 * g.d1;
    g.ad = g.a0 * g.d0 + g.a1 * g.d1;
    g.qb = 2 * g.ad;
    g.qc = g.a0 * g.a0 + g.a1 * g.a1;
    return g;
}

/* The sector test of sector_pairs for reading i and the facet of g: 1 on a hit, its gap in *gap.
 * e: the cosines and sines of the cone's two edges. The numpy code's operations, in its order. */
static inline int sector_pair(const explain_t *E, npy_intp i, const pair_t *g, const double *e, double *gap) {
    double a0 = g->a0, a1 = g->a1, d0 = g->d0, d1 = g->d1, qa = g->qa, ad = g->ad, qb = g->qb, qc = g->qc;
    if (!(a0 * d1 - a1 * d0 >= 0)) return 0; /* seen from behind */
    double s_lo = 0.0, s_hi = 1.0;
    linear_ge(e[0] * a1 - e[1] * a0, e[0] * d1 - e[1] * d0, &s_lo, &s_hi);
    linear_ge(-(e[2] * a1 - e[3] * a0), -(e[2] * d1 - e[3] * d0), &s_lo, &s_hi);
    double lo_r = E->lo_r[i], hi_r = E->hi_r[i], out_lo, out_hi, in_lo, in_hi;
    quadratic_le(qa, qb, qc - hi_r * hi_r, &out_lo, &out_hi);
    s_lo = npmax(s_lo, out_lo);
    s_hi = npmin(s_hi, out_hi);
    quadratic_le(qa, qb, qc - lo_r * lo_r, &in_lo, &in_hi);
    double p1_lo = s_lo, p1_hi = npmin(s_hi, in_lo), p2_lo = npmax(s_lo, in_hi), p2_hi = s_hi;
    int no_inner = in_lo > in_hi;
    int ok = (no_inner && s_lo <= s_hi) || p1_lo <= p1_hi || (!no_inner && p2_lo <= p2_hi);
    if (!ok) return 0;
    /* The sector point nearest the beam's axis, then its range error. */
    double s_mid = clip(-ad / npmax(qa, 1e-300), 0.0, 1.0);
    double lo_all = no_inner ? s_lo : (p1_lo <= p1_hi ? p1_lo : p2_lo);
    double hi_all = no_inner ? s_hi : (p2_lo <= p2_hi ? p2_hi : p1_hi);
    double s_star = clip(s_mid, lo_all, hi_all);
    double p0 = a0 + s_star * d0, p1 = a1 + s_star * d1;
    *gap = fabs(sqrt(p0 * p0 + p1 * p1) - E->d[i]);
    return 1;
}

/* pointcheck._reaching_pairs for one pair: the facet of g comes within [lo_r, hi_r] of the sensor. */
static inline int reaches(const explain_t *E, npy_intp i, const pair_t *g) {
    double qa = g->qa, qb = g->qb, qc = g->qc;
    double s = clip(-0.5 * qb / npmax(qa, 1e-300), 0.0, 1.0);
    double near2 = qa * (s * s) + qb * s + qc, far2 = npmax(qc, qa + qb + qc);
    double lo_r = E->lo_r[i], hi_r = E->hi_r[i];
    return near2 <= hi_r * hi_r * (1 + REACH_REL) + REACH_ABS && far2 >= lo_r * lo_r * (1 - REACH_REL) - REACH_ABS;
}

/* Per thread: the trigonometry of one pose's readings (8 n), the grid's candidates, the hits. */
typedef struct {
    double *trig;
    int64_t *cand;
    npy_intp ccap;
    double *gap;
    int64_t *hit;
} explain_scratch_t;

/* pointcheck.explain at one pose: facet[i] (-1: none) and ok[i] per reading. -> 0 out of memory. */
static int explain_one(const explain_t *E, const double *pose, explain_scratch_t *S, int64_t *facet, uint8_t *ok) {
    npy_intp n = E->n, m = E->m;
    double *phi = S->trig, *edge1 = phi + n, *edge2 = phi + 2 * n, *c1 = phi + 3 * n, *s1 = phi + 4 * n,
           *c2 = phi + 5 * n, *s2 = phi + 6 * n, *cp = phi + 7 * n, *sp = cp + n, th = pose[2], ct, st;
    apply_loop(L_COS, D_COS, cos, &th, &ct, 1);
    apply_loop(L_SIN, D_SIN, sin, &th, &st, 1);
    for (npy_intp i = 0; i < n; i++) {
        phi[i] = th + E->angles[i];
        edge1[i] = phi[i] - E->gam[i];
        edge2[i] = phi[i] + E->gam[i];
    }
    apply_loop(L_COS, D_COS, cos, edge1, c1, n);
    apply_loop(L_SIN, D_SIN, sin, edge1, s1, n);
    apply_loop(L_COS, D_COS, cos, edge2, c2, n);
    apply_loop(L_SIN, D_SIN, sin, edge2, s2, n);
    if (E->G) {
        apply_loop(L_COS, D_COS, cos, phi, cp, n);
        apply_loop(L_SIN, D_SIN, sin, phi, sp, n);
    }
    for (npy_intp i = 0; i < n; i++) {
        facet[i] = -1;
        ok[i] = 0;
        if (!isfinite(E->d[i])) continue;
        double mx = E->mounts[2 * i], my = E->mounts[2 * i + 1];
        double t0 = pose[0] + ct * mx - st * my, t1 = pose[1] + st * mx + ct * my;
        double e[4] = {c1[i], s1[i], c2[i], s2[i]};
        const int64_t *cand = NULL; /* NULL: every facet */
        npy_intp nc = m;
        if (E->G) {
            double lo = E->lo_r[i], hi = E->hi_r[i];
            if (!(isfinite(lo) && isfinite(hi))) continue; /* no pair (pointcheck._pairs_near) */
            double mid = 0.5 * (lo + hi);
            double radius = (0.5 * (hi - lo) + 2 * mid * E->disc_sin[i]) * (1 + DISC_REL) + DISC_ABS;
            if (radius <= E->G->cell) {
                if (!near_one(E->G, t0 + mid * cp[i], t1 + mid * sp[i], radius, &S->cand, &S->ccap, &nc)) return 0;
                cand = S->cand;
            } else if (!(radius > E->G->cell)) {
                continue; /* NaN */
            }
        }
        npy_intp hits = 0;
        double least = INFINITY;
        for (npy_intp c = 0; c < nc; c++) {
            npy_intp j = cand ? cand[c] : c;
            pair_t g = facet_from(E->facets + 4 * j, t0, t1);
            double gap;
            if ((!E->G && !reaches(E, i, &g)) || !sector_pair(E, i, &g, e, &gap)) continue;
            S->gap[hits] = gap;
            S->hit[hits++] = j;
            least = npmin(least, gap); /* np.minimum.at: a NaN stays */
        }
        /* The lowest facet index among the gaps within the tie of the least. */
        int64_t best = -1;
        for (npy_intp h = 0; h < hits; h++)
            if (S->gap[h] <= least + E->tie && (best < 0 || S->hit[h] < best)) best = S->hit[h];
        facet[i] = best;
        ok[i] = best >= 0;
    }
    return 1;
}

/* explain_poses(facets (m, 4), mounts (n, 2), angles, half_widths, ranges, range_errors (n,),
 *               poses (p, 3), tie, grid (x0, y0, cell, nx, ny, start, items, facets) or None, jobs=0)
 * -> (facet (p, n) int64, consistent (p, n) bool): pointbatch.explain_poses, each pose on its own
 * (threads share the poses; the answers do not depend on how many). */
static PyObject *py_explain_poses(PyObject *self, PyObject *args) {
    PyObject *o_f, *o_mounts, *o_ang, *o_gam, *o_d, *o_err, *o_poses, *o_grid;
    double tie;
    int jobs = 0;
    if (!PyArg_ParseTuple(args, "OOOOOOOdO|i", &o_f, &o_mounts, &o_ang, &o_gam, &o_d, &o_err, &o_poses, &tie, &o_grid,
                          &jobs))
        return NULL;
    PyArrayObject *f = NULL, *mounts = NULL, *ang = NULL, *gam = NULL, *d = NULL, *err = NULL, *poses = NULL;
    PyArrayObject *st = NULL, *it = NULL, *gf = NULL, *of = NULL, *ook = NULL;
    PyObject *result = NULL;
    double *per = NULL;
    facet_grid_t G;
    int use_grid = o_grid != Py_None;
    if (!(f = as_array(o_f, NPY_DOUBLE, 2, 4, "facets")) || !(mounts = as_array(o_mounts, NPY_DOUBLE, 2, 2, "mounts")) ||
        !(ang = as_array(o_ang, NPY_DOUBLE, 1, 0, "angles")) || !(gam = as_array(o_gam, NPY_DOUBLE, 1, 0, "half_widths")) ||
        !(d = as_array(o_d, NPY_DOUBLE, 1, 0, "ranges")) || !(err = as_array(o_err, NPY_DOUBLE, 1, 0, "range_errors")) ||
        !(poses = as_array(o_poses, NPY_DOUBLE, 2, 3, "poses")))
        goto done;
    npy_intp n = PyArray_DIM(d, 0), m = PyArray_DIM(f, 0), p = PyArray_DIM(poses, 0);
    if (PyArray_DIM(mounts, 0) != n || PyArray_DIM(ang, 0) != n || PyArray_DIM(gam, 0) != n ||
        PyArray_DIM(err, 0) != n) {
        PyErr_SetString(PyExc_ValueError, "one mount, angle, half width and range error per reading");
        goto done;
    }
    if (use_grid) {
        long long nx, ny;
        PyObject *o_st, *o_it, *o_gf;
        if (!PyArg_ParseTuple(o_grid, "dddLLOOO", &G.x0, &G.y0, &G.cell, &nx, &ny, &o_st, &o_it, &o_gf)) goto done;
        G.nx = nx;
        G.ny = ny;
        if (!(st = as_array(o_st, NPY_INT64, 1, 0, "start")) || !(it = as_array(o_it, NPY_INT64, 1, 0, "items")) ||
            !(gf = as_array(o_gf, NPY_DOUBLE, 2, 4, "grid facets")))
            goto done;
        if (nx < 1 || ny < 1 || PyArray_DIM(st, 0) != nx * ny + 1 || PyArray_DIM(gf, 0) != m) {
            PyErr_SetString(PyExc_ValueError, "inconsistent grid arrays");
            goto done;
        }
        G.start = (const int64_t *)PyArray_DATA(st);
        G.items = (const int64_t *)PyArray_DATA(it);
        G.facets = (const double *)PyArray_DATA(gf);
        if (!check_grid(G.start, nx * ny, G.items, PyArray_DIM(it, 0), m)) goto done;
    }
    npy_intp dims[2] = {p, n};
    if (!(of = (PyArrayObject *)PyArray_SimpleNew(2, dims, NPY_INT64)) ||
        !(ook = (PyArrayObject *)PyArray_SimpleNew(2, dims, NPY_BOOL)))
        goto done;
    /* Per reading, as sector_pairs makes them: the radii and the sector disc's sine. */
    if (!(per = (double *)malloc(sizeof(double) * (size_t)(4 * n + 1)))) {
        PyErr_NoMemory();
        goto done;
    }
    double *lo_r = per, *hi_r = per + n, *disc_sin = per + 2 * n, *half = per + 3 * n;
    const double *pd = (const double *)PyArray_DATA(d), *pe = (const double *)PyArray_DATA(err),
                 *pg = (const double *)PyArray_DATA(gam);
    for (npy_intp i = 0; i < n; i++) {
        double delta = isnan(pe[i]) ? 0.0 : pe[i]; /* np.nan_to_num: NaN 0, an infinity the largest float */
        if (isinf(delta)) delta = delta > 0 ? DBL_MAX : -DBL_MAX;
        lo_r[i] = npmax(pd[i] - delta, 0.0);
        hi_r[i] = pd[i] + delta;
        half[i] = 0.5 * npmin(pg[i], PI);
    }
    apply_loop(L_SIN, D_SIN, sin, half, disc_sin, n);
    explain_t E = {n, m, (const double *)PyArray_DATA(f), (const double *)PyArray_DATA(mounts),
                   (const double *)PyArray_DATA(ang), pg, pd, lo_r, hi_r, disc_sin, use_grid ? &G : NULL, tie};
    const double *pp = (const double *)PyArray_DATA(poses);
    int64_t *out_f = (int64_t *)PyArray_DATA(of);
    uint8_t *out_ok = (uint8_t *)PyArray_DATA(ook);
    int failed = 0;
    Py_BEGIN_ALLOW_THREADS;
    set_threads(jobs);
#pragma omp parallel if (p > 1)
    {
        explain_scratch_t S = {NULL, NULL, 256, NULL, NULL};
        S.trig = (double *)malloc(sizeof(double) * (size_t)(9 * n + 1));
        S.cand = (int64_t *)malloc(sizeof(int64_t) * (size_t)S.ccap);
        S.gap = (double *)malloc(sizeof(double) * (size_t)(m + 1));
        S.hit = (int64_t *)malloc(sizeof(int64_t) * (size_t)(m + 1));
        int ok = S.trig && S.cand && S.gap && S.hit;
#pragma omp for schedule(dynamic, 16)
        for (npy_intp q = 0; q < p; q++)
            if (ok && !explain_one(&E, pp + 3 * q, &S, out_f + q * n, out_ok + q * n)) ok = 0;
        if (!ok) {
#pragma omp atomic write
            failed = 1;
        }
        free(S.trig);
        free(S.cand);
        free(S.gap);
        free(S.hit);
    }
    Py_END_ALLOW_THREADS;
    if (failed) {
        PyErr_NoMemory();
        goto done;
    }
    result = Py_BuildValue("OO", of, ook);
done:
    free(per);
    Py_XDECREF(f);
    Py_XDECREF(mounts);
    Py_XDECREF(ang);
    Py_XDECREF(gam);
    Py_XDECREF(d);
    Py_XDECREF(err);
    Py_XDECREF(poses);
    Py_XDECREF(st);
    Py_XDECREF(it);
    Py_XDECREF(gf);
    Py_XDECREF(of);
    Py_XDECREF(ook);
    return result;
}

/* Per (box, beam) pair: the hull of its triples' enclosures (sivia._q_relaxed_contract), (3, N, n) lo and hi. */
static PyObject *py_pair_hulls(PyObject *self, PyObject *args) {
    PyObject *o_b, *o_i, *o_enc;
    long long nb, nn;
    if (!PyArg_ParseTuple(args, "LLOOO", &nb, &nn, &o_b, &o_i, &o_enc)) return NULL;
    PyArrayObject *b = NULL, *i = NULL, *enc = NULL, *lo = NULL, *hi = NULL;
    PyObject *result = NULL;
    if (!(b = as_array(o_b, NPY_INT64, 1, 0, "b")) || !(i = as_array(o_i, NPY_INT64, 1, 0, "i")) ||
        !(enc = as_array(o_enc, NPY_DOUBLE, 2, 6, "enc")))
        goto done;
    npy_intp n = PyArray_DIM(b, 0);
    if (!check_index(b, nb, n, "b") || !check_index(i, nn, n, "i") || PyArray_DIM(enc, 0) != n) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "enc must have one row per triple");
        goto done;
    }
    npy_intp dims[3] = {3, nb, nn};
    if (!(lo = (PyArrayObject *)PyArray_SimpleNew(3, dims, NPY_DOUBLE)) ||
        !(hi = (PyArrayObject *)PyArray_SimpleNew(3, dims, NPY_DOUBLE)))
        goto done;
    double *pl = (double *)PyArray_DATA(lo), *ph = (double *)PyArray_DATA(hi);
    const double *pe = (const double *)PyArray_DATA(enc);
    const int64_t *ib = (const int64_t *)PyArray_DATA(b), *ii = (const int64_t *)PyArray_DATA(i);
    npy_intp plane = (npy_intp)nb * nn;
    Py_BEGIN_ALLOW_THREADS;
    for (npy_intp t = 0; t < 3 * plane; t++) {
        pl[t] = INFINITY;
        ph[t] = -INFINITY;
    }
    for (npy_intp t = 0; t < n; t++) {
        npy_intp at = ib[t] * nn + ii[t];
        for (int d = 0; d < 3; d++) {
            pl[d * plane + at] = npmin(pl[d * plane + at], pe[6 * t + 2 * d]);
            ph[d * plane + at] = npmax(ph[d * plane + at], pe[6 * t + 2 * d + 1]);
        }
    }
    Py_END_ALLOW_THREADS;
    result = Py_BuildValue("OO", lo, hi);
done:
    Py_XDECREF(b);
    Py_XDECREF(i);
    Py_XDECREF(enc);
    Py_XDECREF(lo);
    Py_XDECREF(hi);
    return result;
}

/* Triples grouped by box, in their order (a stable counting sort): box x's triples are
 * order[start[x] .. start[x + 1]). Per box work then touches that box's triples and beams only,
 * never an (nbox, nn) table. -> 0 when out of memory. */
typedef struct {
    npy_intp *start, *order;
} by_box_t;

static int by_box(const int64_t *ib, npy_intp n, npy_intp nbox, by_box_t *G) {
    G->start = (npy_intp *)calloc((size_t)nbox + 2, sizeof(npy_intp));
    G->order = (npy_intp *)malloc(sizeof(npy_intp) * (size_t)(n + 1));
    if (!G->start || !G->order) {
        free(G->start);
        free(G->order);
        G->start = G->order = NULL;
        return 0;
    }
    for (npy_intp t = 0; t < n; t++) G->start[ib[t] + 2]++;
    for (npy_intp x = 2; x < nbox + 2; x++) G->start[x] += G->start[x - 1];
    for (npy_intp t = 0; t < n; t++) G->order[G->start[ib[t] + 1]++] = t;
    return 1;
}

static void free_by_box(by_box_t *G) {
    free(G->start);
    free(G->order);
    G->start = G->order = NULL;
}

/* How many of box x's beams hold anywhere in it. */
static inline npy_intp count_full(const uint8_t *fx, npy_intp nn) {
    npy_intp f = 0;
    for (npy_intp y = 0; y < nn; y++) f += fx[y] != 0;
    return f;
}

static int surviving_core(npy_intp nbox, npy_intp nn, const by_box_t *G, const int64_t *ii, const uint64_t *pm,
                          const uint8_t *pfull, long long q, uint64_t *po);

/* cellgrid.surviving_cells: per box, the cells that at least q beams reach. */
static PyObject *py_surviving_cells(PyObject *self, PyObject *args) {
    PyObject *o_b, *o_i, *o_m, *o_full;
    long long nb, nn, q;
    if (!PyArg_ParseTuple(args, "LLOOOOL", &nb, &nn, &o_b, &o_i, &o_m, &o_full, &q)) return NULL;
    PyArrayObject *b = NULL, *i = NULL, *mk_ = NULL, *full = NULL, *out = NULL;
    PyObject *result = NULL;
    by_box_t G = {NULL, NULL};
    if (!(b = as_array(o_b, NPY_INT64, 1, 0, "b")) || !(i = as_array(o_i, NPY_INT64, 1, 0, "i")) ||
        !(mk_ = as_array(o_m, NPY_UINT64, 1, 0, "masks")) || !(full = as_array(o_full, NPY_BOOL, 2, nn, "full")))
        goto done;
    npy_intp n = PyArray_DIM(b, 0);
    if (!check_index(b, nb, n, "b") || !check_index(i, nn, n, "i") || PyArray_DIM(mk_, 0) != n ||
        PyArray_DIM(full, 0) != nb) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "inconsistent shapes");
        goto done;
    }
    npy_intp nbox = (npy_intp)nb;
    if (!(out = (PyArrayObject *)PyArray_SimpleNew(1, &nbox, NPY_UINT64))) goto done;
    const int64_t *ib = (const int64_t *)PyArray_DATA(b), *ii = (const int64_t *)PyArray_DATA(i);
    const uint64_t *pm = (const uint64_t *)PyArray_DATA(mk_);
    const uint8_t *pfull = (const uint8_t *)PyArray_DATA(full);
    uint64_t *po = (uint64_t *)PyArray_DATA(out);
    int ok = 0;
    Py_BEGIN_ALLOW_THREADS;
    if (by_box(ib, n, nbox, &G)) ok = surviving_core(nbox, nn, &G, ii, pm, pfull, q, po);
    Py_END_ALLOW_THREADS;
    if (!ok) {
        PyErr_NoMemory();
        goto done;
    }
    result = (PyObject *)out;
    Py_INCREF(result);
done:
    free_by_box(&G);
    Py_XDECREF(b);
    Py_XDECREF(i);
    Py_XDECREF(mk_);
    Py_XDECREF(full);
    Py_XDECREF(out);
    return result;
}

/* The k-th smallest (0-based) of a[0..n-1], reordering a: quickselect. */
static double select_kth(double *a, npy_intp n, npy_intp k) {
    npy_intp lo = 0, hi = n - 1;
    while (lo < hi) {
        double pivot = a[lo + (hi - lo) / 2];
        npy_intp l = lo, h = hi;
        while (l <= h) {
            while (a[l] < pivot) l++;
            while (a[h] > pivot) h--;
            if (l <= h) {
                double t = a[l];
                a[l] = a[h];
                a[h] = t;
                l++;
                h--;
            }
        }
        if (k <= h)
            hi = h;
        else if (k >= l)
            lo = l;
        else
            return a[k];
    }
    return a[k];
}

/* Per thread, for the box at hand: which of its beams its triples touch (slot[y] >= 0), in order,
 * and `work` bytes of scratch for what the caller keeps per slot. */
typedef struct {
    npy_intp *slot; /* (nn) -1 where untouched; reset after each box */
    npy_intp *beam; /* (nn) the touched beams, in slot order */
    npy_intp used;
    void *work;
} touched_t;

/* -> 0 when out of memory (touched_free still to be called). */
static int touched_init(touched_t *S, npy_intp nn, size_t work) {
    S->slot = (npy_intp *)malloc(sizeof(npy_intp) * (size_t)(nn + 1));
    S->beam = (npy_intp *)malloc(sizeof(npy_intp) * (size_t)(nn + 1));
    S->work = malloc(work + 1);
    S->used = 0;
    if (!S->slot || !S->beam || !S->work) return 0;
    for (npy_intp y = 0; y < nn; y++) S->slot[y] = -1;
    return 1;
}

static void touched_free(touched_t *S) {
    free(S->slot);
    free(S->beam);
    free(S->work);
}

/* The slot of beam y, taken if new (*fresh = 1 then). */
static inline npy_intp touch(touched_t *S, npy_intp y, int *fresh) {
    *fresh = S->slot[y] < 0;
    if (*fresh) {
        S->slot[y] = S->used;
        S->beam[S->used++] = y;
    }
    return S->slot[y];
}

static inline void touched_reset(touched_t *S) {
    for (npy_intp s = 0; s < S->used; s++) S->slot[S->beam[s]] = -1;
    S->used = 0;
}

/* One box of evaluate.q_relaxed_contract: shrunk in place to where q beams' hulls reach; -> 1 if emptied.
 * fx: the box's beams that hold anywhere (f of them); its triples are order[r0 .. r1); scratch: the
 * touched beams S, hull (6 nn) and work (nn).
 *
 * The reference takes the q-th smallest lower bound over all nn beams, a beam that holds anywhere
 * counting as the box's own bound lo, one without triples as +inf, then max(lo, it). Order
 * statistics commute with the monotone x -> max(x, lo), and lo is the least of the clamped values,
 * so that number is lo when f >= q; else, with k = q - f, the k-th smallest of the clamped bounds of
 * the e beams with triples when k <= e, and +inf (the box emptied) when k > e. Upper bounds alike.
 * The same numbers, from a box's own few triples, and no work at all when f >= q (the common case
 * deep in a paving). */
static int q_relaxed_box(double *box, const uint8_t *fx, npy_intp f, const int64_t *ii, const double *pe,
                         const npy_intp *order, npy_intp r0, npy_intp r1, long long q, touched_t *S,
                         double *hull, double *work) {
    if (f >= q) return 0;
    npy_intp k = (npy_intp)q - f; /* 1-based rank among the beams with triples */
    for (npy_intp r = r0; r < r1; r++) {
        npy_intp t = order[r], y = ii[t];
        if (fx[y]) continue;
        int fresh;
        double *h = hull + 6 * touch(S, y, &fresh);
        if (fresh)
            for (int d = 0; d < 3; d++) {
                h[2 * d] = INFINITY;
                h[2 * d + 1] = -INFINITY;
            }
        for (int d = 0; d < 3; d++) {
            h[2 * d] = npmin(h[2 * d], pe[6 * t + 2 * d]);
            h[2 * d + 1] = npmax(h[2 * d + 1], pe[6 * t + 2 * d + 1]);
        }
    }
    npy_intp e = S->used;
    touched_reset(S);
    if (k > e) return 1;
    for (int d = 0; d < 3; d++) {
        double lo = box[2 * d], hi = box[2 * d + 1];
        for (npy_intp sl = 0; sl < e; sl++) work[sl] = npmax(hull[6 * sl + 2 * d], lo);
        double new_lo = select_kth(work, e, k - 1);
        for (npy_intp sl = 0; sl < e; sl++) work[sl] = npmin(hull[6 * sl + 2 * d + 1], hi);
        double new_hi = select_kth(work, e, e - k);
        if (new_lo > new_hi) return 1;
        box[2 * d] = new_lo;
        box[2 * d + 1] = new_hi;
    }
    return 0;
}

/* evaluate.q_relaxed_contract on raw arrays: boxes shrunk in place, po[x] = 1 where emptied.
 * G: the triples by box. Boxes are independent, so they run over threads. -> 0 when out of memory. */
static int q_relaxed_core(double *pbox, npy_intp nb, npy_intp nn, const uint8_t *pfull, const by_box_t *G,
                          const int64_t *ii, const double *pe, long long q, uint8_t *po) {
    int failed = 0;
#pragma omp parallel if (nb * nn > 4096)
    {
        touched_t S;
        int ok = touched_init(&S, nn, sizeof(double) * (size_t)(7 * nn)); /* hulls (6 nn), ranks (nn) */
        double *hull = (double *)S.work;
        if (!ok) {
#pragma omp atomic write
            failed = 1;
        }
#pragma omp for schedule(dynamic, 64)
        for (npy_intp x = 0; x < nb; x++) {
            if (!ok) continue;
            const uint8_t *fx = pfull + x * nn;
            po[x] = (uint8_t)q_relaxed_box(pbox + 6 * x, fx, count_full(fx, nn), ii, pe, G->order, G->start[x],
                                           G->start[x + 1], q, &S, hull, hull + 6 * nn);
        }
        touched_free(&S);
    }
    return !failed;
}

/* The cells (bits) that at least `need` (>= 1) of the masks m[0 .. n) hold. The 64 cells' counts
 * are kept bit-sliced (plane k holds bit k of every count) and added a mask at a time, then
 * compared with `need` from the top bit down: a few word operations per mask, where a count per
 * set bit cost one step per bit. Counts stay below 2^PLANES: n is at most the beams of a scan. */
#define PLANES 40
static inline uint64_t cells_reached(const uint64_t *m, npy_intp n, npy_intp need) {
    if (need > n) return 0;
    int planes = 1;
    while (planes < PLANES && ((npy_intp)1 << planes) <= n) planes++;
    uint64_t count[PLANES] = {0};
    for (npy_intp s = 0; s < n; s++) {
        uint64_t carry = m[s];
        for (int k = 0; carry && k < planes; k++) {
            uint64_t both = count[k] & carry;
            count[k] ^= carry;
            carry = both;
        }
    }
    uint64_t above = 0, equal = ~(uint64_t)0; /* counts above need / equal to it in the bits so far */
    for (int k = planes - 1; k >= 0; k--) {
        if ((need >> k) & 1) {
            equal &= count[k];
        } else {
            above |= equal & count[k];
            equal &= ~count[k];
        }
    }
    return above | equal;
}

/* cellgrid.surviving_cells on raw arrays, box by box (G: the triples by box). A beam that holds
 * anywhere reaches every cell, one without triples none: a box with q beams of the first kind keeps
 * all 64 cells without a count, and only the beams its triples touch are counted. */
static int surviving_core(npy_intp nbox, npy_intp nn, const by_box_t *G, const int64_t *ii, const uint64_t *pm,
                          const uint8_t *pfull, long long q, uint64_t *po) {
    int failed = 0;
#pragma omp parallel if (nbox * nn > 4096)
    {
        touched_t S;
        int ok = touched_init(&S, nn, sizeof(uint64_t) * (size_t)nn); /* cell masks per slot */
        uint64_t *pair = (uint64_t *)S.work;
        if (!ok) {
#pragma omp atomic write
            failed = 1;
        }
#pragma omp for schedule(dynamic, 64)
        for (npy_intp x = 0; x < nbox; x++) {
            if (!ok) continue;
            const uint8_t *fx = pfull + x * nn;
            npy_intp f = count_full(fx, nn);
            if (f >= q) {
                po[x] = ~(uint64_t)0;
                continue;
            }
            for (npy_intp r = G->start[x]; r < G->start[x + 1]; r++) {
                npy_intp t = G->order[r], y = ii[t];
                if (fx[y]) continue;
                int fresh;
                npy_intp sl = touch(&S, y, &fresh);
                if (fresh) pair[sl] = 0;
                pair[sl] |= pm[t];
            }
            po[x] = cells_reached(pair, S.used, (npy_intp)(q - f));
            touched_reset(&S);
        }
        touched_free(&S);
    }
    return !failed;
}

/* evaluate.q_relaxed_contract: shrink each box (in place) to where q beams' hulls reach; -> emptied (N,). */
static PyObject *py_q_relaxed(PyObject *self, PyObject *args) {
    PyObject *o_boxes, *o_full, *o_b, *o_i, *o_enc;
    long long q;
    if (!PyArg_ParseTuple(args, "OOOOOL", &o_boxes, &o_full, &o_b, &o_i, &o_enc, &q)) return NULL;
    PyArrayObject *boxes = NULL, *full = NULL, *b = NULL, *i = NULL, *enc = NULL, *out = NULL;
    PyObject *result = NULL;
    by_box_t G = {NULL, NULL};
    int ok = 1;
    boxes = (PyArrayObject *)PyArray_FROMANY(o_boxes, NPY_DOUBLE, 2, 2, NPY_ARRAY_INOUT_ARRAY2);
    if (!boxes) goto done;
    if (PyArray_DIM(boxes, 1) != 6) {
        PyErr_SetString(PyExc_ValueError, "boxes must have 6 columns");
        goto done;
    }
    npy_intp nb = PyArray_DIM(boxes, 0);
    if (!(full = (PyArrayObject *)PyArray_FROMANY(o_full, NPY_BOOL, 2, 2, NPY_ARRAY_IN_ARRAY))) goto done;
    npy_intp nn = PyArray_DIM(full, 1);
    if (PyArray_DIM(full, 0) != nb || q < 1 || q > nn) {
        PyErr_SetString(PyExc_ValueError, "full must be (N, n) and 1 <= q <= n");
        goto done;
    }
    if (!(b = as_array(o_b, NPY_INT64, 1, 0, "b")) || !(i = as_array(o_i, NPY_INT64, 1, 0, "i")) ||
        !(enc = as_array(o_enc, NPY_DOUBLE, 2, 6, "enc")))
        goto done;
    npy_intp n = PyArray_DIM(b, 0);
    if (!check_index(b, nb, n, "b") || !check_index(i, nn, n, "i") || PyArray_DIM(enc, 0) != n) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "enc must have one row per triple");
        goto done;
    }
    if (!(out = (PyArrayObject *)PyArray_ZEROS(1, &nb, NPY_BOOL, 0))) goto done;
    double *pbox = (double *)PyArray_DATA(boxes);
    const uint8_t *pfull = (const uint8_t *)PyArray_DATA(full);
    const int64_t *ib = (const int64_t *)PyArray_DATA(b), *ii = (const int64_t *)PyArray_DATA(i);
    const double *pe = (const double *)PyArray_DATA(enc);
    uint8_t *po = (uint8_t *)PyArray_DATA(out);
    Py_BEGIN_ALLOW_THREADS;
    ok = by_box(ib, n, nb, &G) && q_relaxed_core(pbox, nb, nn, pfull, &G, ii, pe, q, po);
    Py_END_ALLOW_THREADS;
    if (!ok) {
        PyErr_NoMemory();
        goto done;
    }
    result = (PyObject *)out;
    Py_INCREF(result);
done:
    free_by_box(&G);
    if (boxes) PyArray_ResolveWritebackIfCopy(boxes);
    Py_XDECREF(boxes);
    Py_XDECREF(full);
    Py_XDECREF(b);
    Py_XDECREF(i);
    Py_XDECREF(enc);
    Py_XDECREF(out);
    return result;
}

/* ---- one batch, end to end (compiled.evaluate) ---- */

#define D_OPEN 0
#define D_YES 1
#define D_NO (-1)

/* Per box: 1 where more than n_o beams are proven inconsistent (evaluate.inconsistent_count > n_o). */
static void mark_outside(const int8_t *echo, const int8_t *block, npy_intp N, npy_intp nn, long long n_o,
                         uint8_t *outside) {
    for (npy_intp x = 0; x < N; x++) {
        long long c = 0;
        for (npy_intp y = 0; y < nn; y++) c += (echo[x * nn + y] == D_NO) | (block[x * nn + y] == D_YES);
        outside[x] |= c > n_o;
    }
}

/* evaluate.refute_without_candidates: open, listed pairs with no triple of `kind` among tb/ti/tk[0..K)
 * where `use` (or every one when NULL) become NO. has: (N nn) scratch. */
static void refute(int8_t *decision, const uint8_t *listed, npy_intp pairs, const int64_t *tb, const int64_t *ti,
                   const int8_t *tk, const uint8_t *use, npy_intp K, int kind, npy_intp nn, uint8_t *has) {
    if (pairs > 0) memset(has, 0, (size_t)pairs);
    for (npy_intp t = 0; t < K; t++)
        if (tk[t] == kind && (!use || use[t])) has[tb[t] * nn + ti[t]] = 1;
    /* without branches, so that it vectorises: most pairs are decided, the rest unpredictable */
    for (npy_intp p = 0; p < pairs; p++) {
        int8_t d = decision[p];
        int refuted = (d == D_OPEN) & (listed[p] != 0) & (has[p] == 0);
        decision[p] = refuted ? (int8_t)D_NO : d;
    }
}

/* evaluate.holds_anywhere. */
static void holds_anywhere(const int8_t *echo, const int8_t *block, const uint8_t *echo_listed, npy_intp pairs,
                           uint8_t *full) {
    for (npy_intp p = 0; p < pairs; p++)
        full[p] = ((echo[p] == D_YES) | ((echo[p] == D_OPEN) & !echo_listed[p])) & (block[p] != D_YES);
}

/* The triples' working columns: box, beam, facet, kind, and what the tests left on each. */
typedef struct {
    int64_t *b, *i, *j;
    int8_t *k;
    uint8_t *out, *proven, *flag;
    double *enc;
    uint64_t *tm;
} cols_t;

/* Keep the triples t < K with keep[t] (in order); -> how many. */
static npy_intp compact(cols_t *C, const uint8_t *keep, npy_intp K) {
    npy_intp w = 0;
    for (npy_intp t = 0; t < K; t++) {
        if (!keep[t]) continue;
        if (w != t) {
            C->b[w] = C->b[t];
            C->i[w] = C->i[t];
            C->j[w] = C->j[t];
            C->k[w] = C->k[t];
            C->proven[w] = C->proven[t];
            if (C->tm) C->tm[w] = C->tm[t];
            memcpy(C->enc + 6 * w, C->enc + 6 * t, 6 * sizeof(double));
        }
        w++;
    }
    return w;
}

static int as_inout(PyObject *o, int type, npy_intp rows, npy_intp cols, const char *name, PyArrayObject **a) {
    *a = (PyArrayObject *)PyArray_FROMANY(o, type, 2, 2, NPY_ARRAY_INOUT_ARRAY2);
    if (!*a) return 0;
    if ((rows >= 0 && PyArray_DIM(*a, 0) != rows) || PyArray_DIM(*a, 1) != cols) {
        PyErr_Format(PyExc_ValueError, "%s has the wrong shape", name);
        return 0;
    }
    return 1;
}

/* What evaluate_batch and disc_prune both take: per (box, beam) the echo and block decisions,
 * updated in place, and the open triples (b, i, j, k). */
typedef struct {
    PyArrayObject *echo, *block, *b, *i, *j, *k;
    npy_intp nn, T; /* beams, triples */
} decisions_t;

/* Read them for N boxes, the triples' boxes and beams checked (their facets are the caller's to check):
 * -> 0 with an exception set, the arrays taken so far left for close_decisions. */
static int open_decisions(PyObject *o_echo, PyObject *o_block, PyObject *o_b, PyObject *o_i, PyObject *o_j,
                          PyObject *o_k, npy_intp N, decisions_t *D) {
    if (!(D->echo = (PyArrayObject *)PyArray_FROMANY(o_echo, NPY_INT8, 2, 2, NPY_ARRAY_INOUT_ARRAY2))) return 0;
    D->nn = PyArray_DIM(D->echo, 1);
    if (PyArray_DIM(D->echo, 0) != N) {
        PyErr_SetString(PyExc_ValueError, "echo must have one row per box");
        return 0;
    }
    if (!as_inout(o_block, NPY_INT8, N, D->nn, "block", &D->block)) return 0;
    if (!(D->b = as_array(o_b, NPY_INT64, 1, 0, "b")) || !(D->i = as_array(o_i, NPY_INT64, 1, 0, "i")) ||
        !(D->j = as_array(o_j, NPY_INT64, 1, 0, "j")) || !(D->k = as_array(o_k, NPY_INT8, 1, 0, "k")))
        return 0;
    D->T = PyArray_DIM(D->b, 0);
    if (!check_index(D->b, N, D->T, "b") || !check_index(D->i, D->nn, D->T, "i")) return 0;
    if (PyArray_DIM(D->k, 0) != D->T) {
        PyErr_SetString(PyExc_ValueError, "k must have one entry per triple");
        return 0;
    }
    return 1;
}

static void close_decisions(decisions_t *D) {
    if (D->echo) PyArray_ResolveWritebackIfCopy(D->echo);
    if (D->block) PyArray_ResolveWritebackIfCopy(D->block);
    Py_XDECREF(D->echo);
    Py_XDECREF(D->block);
    Py_XDECREF(D->b);
    Py_XDECREF(D->i);
    Py_XDECREF(D->j);
    Py_XDECREF(D->k);
}

/* ---- disc pruning (evaluate.disc_prune, sector.pair_discs, distfield.lower_bound) ---- */

/* A growable list of triples. */
typedef struct {
    int64_t *b, *i, *j;
    int8_t *k;
    npy_intp n, cap;
} tlist_t;

static int tlist_push(tlist_t *L, int64_t b, int64_t i, int64_t j, int8_t k) {
    if (L->n == L->cap) {
        npy_intp cap = L->cap ? 2 * L->cap : 1024;
        int64_t *nb = (int64_t *)realloc(L->b, (size_t)cap * sizeof(int64_t));
        if (nb) L->b = nb;
        int64_t *ni = (int64_t *)realloc(L->i, (size_t)cap * sizeof(int64_t));
        if (ni) L->i = ni;
        int64_t *nj = (int64_t *)realloc(L->j, (size_t)cap * sizeof(int64_t));
        if (nj) L->j = nj;
        int8_t *nk = (int8_t *)realloc(L->k, (size_t)cap);
        if (nk) L->k = nk;
        if (!nb || !ni || !nj || !nk) return 0;
        L->cap = cap;
    }
    L->b[L->n] = b;
    L->i[L->n] = i;
    L->j[L->n] = j;
    L->k[L->n] = k;
    L->n++;
    return 1;
}

/* Whether argument q repeats argument q - 1 bit for bit (y: a second argument, or NULL): a numpy
 * loop's value depends on its arguments' bits alone. */
static inline int repeats(const double *x, const double *y, npy_intp q) {
    return q > 0 && !memcmp(&x[q], &x[q - 1], sizeof(double)) && (!y || !memcmp(&y[q], &y[q - 1], sizeof(double)));
}

/* The first argument of each run of repeats of x[0 .. n) (and y) into ux (uy): -> how many. */
static npy_intp run_heads(const double *x, const double *y, npy_intp n, double *ux, double *uy) {
    npy_intp k = 0;
    for (npy_intp q = 0; q < n; q++) {
        if (repeats(x, y, q)) continue;
        ux[k] = x[q];
        if (y) uy[k] = y[q];
        k++;
    }
    return k;
}

/* out[q] = v[k] for the k-th run of run_heads (x and y as given to it). */
static void spread_runs(const double *x, const double *y, npy_intp n, const double *v, double *out) {
    npy_intp k = -1;
    for (npy_intp q = 0; q < n; q++) {
        if (!repeats(x, y, q)) k++;
        out[q] = v[k];
    }
}

/* One kind's discs: sector.pair_discs then DistanceField.lower_bound, over the open pairs pb, pi
 * [0, P) of one block; through numpy's cos, sin and hypot loops, as the numpy engine computes them. */
static int kind_discs_block(int any_mount, const double *boxes, const double *beams, const int64_t *pb, const int64_t *pi, npy_intp P,
                      int block_kind, double fx0, double fy0, double fstep, npy_intp fnx, npy_intp fny,
                      const double *dist, double *cx, double *cy, double *R, uint8_t *clear) {
    double *buf = (double *)malloc(sizeof(double) * (size_t)(13 * P + 1));
    if (!buf) return 0;
    double *phim = buf, *sarg = buf + P, *cs = buf + 2 * P, *sn = buf + 3 * P, *sh = buf + 4 * P;
    double *wx = buf + 5 * P, *wy = buf + 6 * P, *hyp = buf + 7 * P, *mx = buf + 8 * P, *my = buf + 9 * P;
    double *runs = buf + 10 * P; /* 3 P: the runs' first arguments and their values */
    for (npy_intp p = 0; p < P; p++) {
        const double *bx = boxes + 6 * pb[p], *beam = beams + B_COLS * pi[p];
        iv_t theta = mk(bx[4], bx[5]), tx = mk(bx[0], bx[1]), ty = mk(bx[2], bx[3]);
        if (any_mount) {
            /* sector.mount_offset: every pair offset once any beam is off the robot's origin */
            iv_t cw, sw;
            cos_sin(add(theta, pt(beam[B_MOUNT_PHI])), &cw, &sw);
            tx = add(tx, scale(cw, beam[B_MOUNT_R]));
            ty = add(ty, scale(sw, beam[B_MOUNT_R]));
        }
        double half = 0.5 * (theta.hi - theta.lo) + beam[B_GAMMA];
        phim[p] = 0.5 * (theta.lo + theta.hi) + beam[B_ALPHA];
        sarg[p] = 0.5 * npmin(half, PI);
        wx[p] = tx.hi - tx.lo;
        wy[p] = ty.hi - ty.lo;
        mx[p] = mid(tx);
        my[p] = mid(ty);
    }
    apply_loop(L_COS, D_COS, cos, phim, cs, P);
    apply_loop(L_SIN, D_SIN, sin, phim, sn, P);
    /* The sector's half angle and the box's diagonal are the box's own (and the beams'
     * apertures, mostly all equal): one value for each run of pairs with the same arguments. */
    double *ux = runs, *uy = runs + P, *uv = runs + 2 * P;
    npy_intp k = run_heads(sarg, NULL, P, ux, NULL);
    apply_loop(L_SIN, D_SIN, sin, ux, uv, k);
    spread_runs(sarg, NULL, P, uv, sh);
    k = run_heads(wx, wy, P, ux, uy);
    apply_binary(L_HYPOT, D_HYPOT, hypot, ux, uy, uv, k);
    spread_runs(wx, wy, P, uv, hyp);
    for (npy_intp p = 0; p < P; p++) {
        const double *beam = beams + B_COLS * pi[p];
        double lo = block_kind ? 0.0 : beam[B_RHO_LO], hi = block_kind ? beam[B_FREE_HI] : beam[B_RHO_HI];
        double rho_m = 0.5 * (lo + hi);
        cx[p] = mx[p] + rho_m * cs[p];
        cy[p] = my[p] + rho_m * sn[p];
        double r_t = 0.5 * hyp[p];
        double radius = r_t + 0.5 * (hi - lo) + 2 * rho_m * sh[p];
        R[p] = radius * (1 + 1e-12) + ETA;
    }
    /* DistanceField.lower_bound at (cx, cy): the nearest grid point's distance less the offset. */
    int64_t *ix = (int64_t *)malloc(sizeof(int64_t) * (size_t)(2 * P + 1));
    if (!ix) {
        free(buf);
        return 0;
    }
    int64_t *iy = ix + P;
    for (npy_intp p = 0; p < P; p++) {
        ix[p] = (int64_t)clip(nearbyint((cx[p] - fx0) / fstep), 0, (double)(fnx - 1));
        iy[p] = (int64_t)clip(nearbyint((cy[p] - fy0) / fstep), 0, (double)(fny - 1));
        wx[p] = cx[p] - (fx0 + (double)ix[p] * fstep);
        wy[p] = cy[p] - (fy0 + (double)iy[p] * fstep);
    }
    /* clear: (d - off) > R, off = field_slack(hypot(wx, wy)). sqrt(wx^2 + wy^2) is within 3 ulps
     * of the exact distance and numpy's hypot within 1 (libm's), so where the difference d - off - R
     * is farther from 0 than 1e-13 of the magnitudes (far above those ulps and its own roundings)
     * the square root decides as hypot would; the others, numpy's hypot decides, in one call. */
    npy_intp undecided = 0;
    double *uh = uv;
    int64_t *at = (int64_t *)sarg; /* free again, the discs made: P doubles as indices */
    for (npy_intp p = 0; p < P; p++) {
        double d = dist[iy[p] * fnx + ix[p]], h2 = wx[p] * wx[p] + wy[p] * wy[p];
        if (h2 > 1e-280 && h2 < 1e280 && isfinite(d) && isfinite(R[p])) {
            double h = sqrt(h2), margin = (d - field_slack(h)) - R[p];
            double size = 1e-13 * (fabs(d) + h + fabs(R[p]) + 1e-9);
            if (margin > size || margin < -size) {
                clear[p] = margin > 0;
                continue;
            }
        }
        ux[undecided] = wx[p];
        uy[undecided] = wy[p];
        at[undecided++] = p;
    }
    apply_binary(L_HYPOT, D_HYPOT, hypot, ux, uy, uh, undecided);
    for (npy_intp u = 0; u < undecided; u++) {
        npy_intp p = at[u];
        clear[p] = (dist[iy[p] * fnx + ix[p]] - field_slack(uh[u])) > R[p];
    }
    free(ix);
    free(buf);
    return 1;
}

#define DISC_BLOCK 512

/* kind_discs_block over every open pair, in blocks over threads: each pair's disc is its own. */
static int kind_discs(const double *boxes, const double *beams, const int64_t *pb, const int64_t *pi, npy_intp P,
                      int block_kind, double fx0, double fy0, double fstep, npy_intp fnx, npy_intp fny,
                      const double *dist, double *cx, double *cy, double *R, uint8_t *clear) {
    int any_mount = 0, ok = 1;
    for (npy_intp p = 0; p < P; p++) any_mount |= beams[B_COLS * pi[p] + B_MOUNT_R] != 0.0;
    npy_intp blocks = (P + DISC_BLOCK - 1) / DISC_BLOCK;
#pragma omp parallel for schedule(dynamic, 1) if (blocks > 1)
    for (npy_intp c = 0; c < blocks; c++) {
        npy_intp p0 = c * DISC_BLOCK, n = P - p0 < DISC_BLOCK ? P - p0 : DISC_BLOCK;
        if (!kind_discs_block(any_mount, boxes, beams, pb + p0, pi + p0, n, block_kind, fx0, fy0, fstep, fnx, fny,
                              dist, cx + p0, cy + p0, R + p0, clear + p0)) {
#pragma omp atomic write
            ok = 0;
        }
    }
    return ok;
}

/* What keep_in_disc reads: the triples, their pairs' discs, the open decisions and the facets. */
typedef struct {
    const int64_t *b, *i, *j;
    const int8_t *k;
    npy_intp nn, pairs;
    const int64_t *where; /* per kind and pair: its row in the discs, or -1 */
    const int8_t *const *dec;
    const double *cx, *cy, *R, *facets;
} disc_t;

/* keep[t] for triples [t0, t1): in the disc of their pair, and the pair still open. */
static void keep_in_disc(const disc_t *D, npy_intp t0, npy_intp t1, uint8_t *keep) {
    for (npy_intp t = t0; t < t1; t++) {
        int kind = D->k[t] == 1;
        npy_intp p = D->b[t] * D->nn + D->i[t];
        int64_t q = D->where[kind * D->pairs + p];
        if (q < 0 || D->dec[kind][p] != D_OPEN) {
            keep[t] = 0;
            continue;
        }
        q += kind * D->pairs;
        keep[t] = (uint8_t)in_disc(D->cx[q], D->cy[q], D->R[q], D->facets + 4 * D->j[t]);
    }
}

/* evaluate.disc_prune in one call: decisions and listed flags updated in place; the triples kept,
 * then the new candidates (echo pairs, then block pairs), returned. */
static PyObject *py_disc_prune(PyObject *self, PyObject *args, PyObject *kw) {
    static char *names[] = {"boxes", "echo",  "block", "echo_listed", "block_listed", "b",     "i",
                            "j",     "k",     "beams", "field_x0",    "field_y0",     "field_step",
                            "dist",  "grid_x0", "grid_y0", "grid_cell", "grid_nx",    "grid_ny",
                            "grid_start", "grid_items", "grid_facets", "jobs", NULL};
    PyObject *o_boxes, *o_echo, *o_block, *o_el, *o_bl, *o_b, *o_i, *o_j, *o_k, *o_beams, *o_dist, *o_start,
        *o_items, *o_gf;
    double fx0, fy0, fstep, gx0, gy0, gcell;
    long long gnx, gny;
    int jobs = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOOOOOOOOdddOdddLLOOO|i", names, &o_boxes, &o_echo, &o_block,
                                     &o_el, &o_bl, &o_b, &o_i, &o_j, &o_k, &o_beams, &fx0, &fy0, &fstep, &o_dist,
                                     &gx0, &gy0, &gcell, &gnx, &gny, &o_start, &o_items, &o_gf, &jobs))
        return NULL;
    PyArrayObject *boxes = NULL, *el = NULL, *bl = NULL, *beams = NULL, *dist = NULL, *st = NULL, *it = NULL,
                  *gf = NULL;
    PyArrayObject *rb = NULL, *ri = NULL, *rj = NULL, *rk = NULL;
    decisions_t D = {0};
    PyObject *result = NULL;
    int64_t *pb = NULL, *pi = NULL, *where = NULL, *cand = NULL;
    double *cx = NULL, *cy = NULL, *R = NULL;
    uint8_t *clear = NULL, *keep = NULL;
    tlist_t fresh = {0};
    npy_intp ccap = 256;
    if (!(boxes = as_array(o_boxes, NPY_DOUBLE, 2, 6, "boxes"))) goto done;
    npy_intp N = PyArray_DIM(boxes, 0);
    if (!open_decisions(o_echo, o_block, o_b, o_i, o_j, o_k, N, &D)) goto done;
    npy_intp nn = D.nn, T = D.T;
    PyArrayObject *echo = D.echo, *block = D.block;
    if (o_el != Py_None && !as_inout(o_el, NPY_BOOL, N, nn, "echo_listed", &el)) goto done;
    if (o_bl != Py_None && !as_inout(o_bl, NPY_BOOL, N, nn, "block_listed", &bl)) goto done;
    if (!(beams = as_array(o_beams, NPY_DOUBLE, 2, B_COLS, "beams")) ||
        !(dist = (PyArrayObject *)PyArray_FROMANY(o_dist, NPY_DOUBLE, 2, 2, NPY_ARRAY_IN_ARRAY)) ||
        !(st = as_array(o_start, NPY_INT64, 1, 0, "grid_start")) ||
        !(it = as_array(o_items, NPY_INT64, 1, 0, "grid_items")) ||
        !(gf = as_array(o_gf, NPY_DOUBLE, 2, 4, "grid_facets")))
        goto done;
    npy_intp m = PyArray_DIM(gf, 0);
    npy_intp fny = PyArray_DIM(dist, 0), fnx = PyArray_DIM(dist, 1);
    if (!check_index(D.j, m, T, "j")) goto done;
    if (PyArray_DIM(beams, 0) < nn || fnx < 1 || fny < 1 || gnx < 1 || gny < 1 ||
        PyArray_DIM(st, 0) != gnx * gny + 1) {
        PyErr_SetString(PyExc_ValueError, "inconsistent beams, field or grid");
        goto done;
    }
    if (!check_grid((const int64_t *)PyArray_DATA(st), gnx * gny, (const int64_t *)PyArray_DATA(it),
                    PyArray_DIM(it, 0), m))
        goto done;
    npy_intp pairs = N * nn;
    pb = (int64_t *)malloc(sizeof(int64_t) * (size_t)(pairs + 1));
    pi = (int64_t *)malloc(sizeof(int64_t) * (size_t)(pairs + 1));
    where = (int64_t *)malloc(sizeof(int64_t) * (size_t)(2 * pairs + 1));
    cx = (double *)malloc(sizeof(double) * (size_t)(2 * pairs + 1));
    cy = (double *)malloc(sizeof(double) * (size_t)(2 * pairs + 1));
    R = (double *)malloc(sizeof(double) * (size_t)(2 * pairs + 1));
    clear = (uint8_t *)malloc((size_t)pairs + 1);
    cand = (int64_t *)malloc(sizeof(int64_t) * (size_t)ccap);
    if (!pb || !pi || !where || !cx || !cy || !R || !clear || !cand) {
        PyErr_NoMemory();
        goto done;
    }
    const double *pbox = (const double *)PyArray_DATA(boxes), *pbeam = (const double *)PyArray_DATA(beams);
    const int64_t *ib = (const int64_t *)PyArray_DATA(D.b), *ii = (const int64_t *)PyArray_DATA(D.i),
                  *ij = (const int64_t *)PyArray_DATA(D.j);
    const int8_t *ik = (const int8_t *)PyArray_DATA(D.k);
    facet_grid_t G = {gx0, gy0, gcell, gnx, gny, (const int64_t *)PyArray_DATA(st),
                      (const int64_t *)PyArray_DATA(it), (const double *)PyArray_DATA(gf)};
    npy_intp K = 0; /* the triples returned */
    int failed = 0;
    Py_BEGIN_ALLOW_THREADS;
    set_threads(jobs);
    for (int kind = 0; kind < 2 && !failed; kind++) {
        int8_t *dec = (int8_t *)PyArray_DATA(kind ? block : echo);
        uint8_t *listed = (kind ? bl : el) ? (uint8_t *)PyArray_DATA(kind ? bl : el) : NULL;
        int64_t *wk = where + kind * pairs;
        double *kx = cx + kind * pairs, *ky = cy + kind * pairs, *kr = R + kind * pairs;
        for (npy_intp p = 0; p < pairs; p++) wk[p] = -1;
        npy_intp P = 0;
        for (npy_intp p = 0; p < pairs; p++)
            if (dec[p] == D_OPEN) {
                pb[P] = p / nn;
                pi[P] = p % nn;
                P++;
            }
        if (P == 0) continue;
        if (!kind_discs(pbox, pbeam, pb, pi, P, kind, fx0, fy0, fstep, fnx, fny,
                        (const double *)PyArray_DATA(dist), kx, ky, kr, clear)) {
            failed = 1;
            break;
        }
        for (npy_intp q = 0; q < P; q++) {
            npy_intp p = pb[q] * nn + pi[q];
            wk[p] = q;
            if (clear[q]) dec[p] = D_NO;
        }
        if (!listed) continue;
        for (npy_intp q = 0; q < P && !failed; q++) {
            npy_intp p = pb[q] * nn + pi[q];
            if (clear[q] || listed[p] || !(kr[q] <= gcell)) continue;
            npy_intp nc = 0;
            if (!near_one(&G, kx[q], ky[q], kr[q], &cand, &ccap, &nc)) {
                failed = 1;
                break;
            }
            listed[p] = 1;
            for (npy_intp c = 0; c < nc && !failed; c++)
                if (!tlist_push(&fresh, pb[q], pi[q], cand[c], (int8_t)kind)) failed = 1;
        }
    }
    /* The triples kept: in the disc of their (open) pair, and the pair still open. */
    if (!failed && !(keep = (uint8_t *)malloc((size_t)T + 1))) failed = 1;
    if (!failed) {
        const int8_t *dec[2] = {(const int8_t *)PyArray_DATA(echo), (const int8_t *)PyArray_DATA(block)};
        disc_t D = {ib, ii, ij, ik, nn, pairs, where, dec, cx, cy, R, G.facets};
        npy_intp blocks = (T + DISC_BLOCK - 1) / DISC_BLOCK;
#pragma omp parallel for schedule(dynamic, 1) if (blocks > 2)
        for (npy_intp c = 0; c < blocks; c++)
            keep_in_disc(&D, c * DISC_BLOCK, (c + 1) * DISC_BLOCK < T ? (c + 1) * DISC_BLOCK : T, keep);
    }
    for (npy_intp t = 0; t < T && !failed; t++) K += keep[t];
    K += fresh.n;
    Py_END_ALLOW_THREADS;
    if (failed) {
        PyErr_NoMemory();
        goto done;
    }
    /* The kept triples in their order, then the fresh ones, written straight into the results. */
    if (!(rb = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(ri = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(rj = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(rk = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT8)))
        goto done;
    {
        int64_t *ob = (int64_t *)PyArray_DATA(rb), *oi = (int64_t *)PyArray_DATA(ri),
                *oj = (int64_t *)PyArray_DATA(rj);
        int8_t *ok = (int8_t *)PyArray_DATA(rk);
        Py_BEGIN_ALLOW_THREADS;
        npy_intp w = 0;
        for (npy_intp t = 0; t < T; t++) {
            if (!keep[t]) continue;
            ob[w] = ib[t];
            oi[w] = ii[t];
            oj[w] = ij[t];
            ok[w] = ik[t];
            w++;
        }
        if (fresh.n) {
            memcpy(ob + w, fresh.b, sizeof(int64_t) * (size_t)fresh.n);
            memcpy(oi + w, fresh.i, sizeof(int64_t) * (size_t)fresh.n);
            memcpy(oj + w, fresh.j, sizeof(int64_t) * (size_t)fresh.n);
            memcpy(ok + w, fresh.k, (size_t)fresh.n);
        }
        Py_END_ALLOW_THREADS;
    }
    result = Py_BuildValue("OOOO", rb, ri, rj, rk);
done:
    free(pb);
    free(pi);
    free(where);
    free(cx);
    free(cy);
    free(R);
    free(clear);
    free(keep);
    free(cand);
    free(fresh.b);
    free(fresh.i);
    free(fresh.j);
    free(fresh.k);
    close_decisions(&D);
    if (el) PyArray_ResolveWritebackIfCopy(el);
    if (bl) PyArray_ResolveWritebackIfCopy(bl);
    Py_XDECREF(boxes);
    Py_XDECREF(el);
    Py_XDECREF(bl);
    Py_XDECREF(beams);
    Py_XDECREF(dist);
    Py_XDECREF(st);
    Py_XDECREF(it);
    Py_XDECREF(gf);
    Py_XDECREF(rb);
    Py_XDECREF(ri);
    Py_XDECREF(rj);
    Py_XDECREF(rk);
    return result;
}

/* ---- children of a cell-grid batch (batch.split_cells, cellgrid.halves, cellgrid.cells_hull) ---- */

/* cellgrid.cells_hull for one frame box and its cells. */
static void hull_of_cells(const double *frame, uint64_t cells, double *out) {
    for (int d = 0; d < 3; d++) {
        int k0 = GRID, k1 = -1;
        for (int c = 0; c < GRID * GRID * GRID; c++) {
            if (!((cells >> c) & 1)) continue;
            int idx = cell_index(c, d);
            if (idx < k0) k0 = idx;
            if (idx > k1) k1 = idx;
        }
        double lo = frame[2 * d], hi = frame[2 * d + 1], w = hi - lo;
        double new_lo = lo + w * ((double)k0 / GRID), new_hi = lo + w * ((double)(k1 + 1) / GRID);
        new_lo = next_down(new_lo - (w * 1e-9 + fabs(new_lo) * 8.881784197001252e-16));
        new_hi = next_up(new_hi + (w * 1e-9 + fabs(new_hi) * 8.881784197001252e-16));
        out[2 * d] = k0 <= 0 ? lo : npmax(lo, new_lo);
        out[2 * d + 1] = k1 >= GRID - 1 ? hi : npmin(hi, new_hi);
    }
}

static PyObject *py_cells_hull(PyObject *self, PyObject *args) {
    PyObject *o_f, *o_c;
    if (!PyArg_ParseTuple(args, "OO", &o_f, &o_c)) return NULL;
    PyArrayObject *f = NULL, *c = NULL, *out = NULL;
    PyObject *result = NULL;
    if (!(f = as_array(o_f, NPY_DOUBLE, 2, 6, "frames")) || !(c = as_array(o_c, NPY_UINT64, 1, 0, "cells")))
        goto done;
    npy_intp n = PyArray_DIM(f, 0);
    if (PyArray_DIM(c, 0) != n) {
        PyErr_SetString(PyExc_ValueError, "one cell mask per frame");
        goto done;
    }
    npy_intp dims[2] = {n, 6};
    if (!(out = (PyArrayObject *)PyArray_SimpleNew(2, dims, NPY_DOUBLE))) goto done;
    const double *pf = (const double *)PyArray_DATA(f);
    const uint64_t *pc = (const uint64_t *)PyArray_DATA(c);
    double *po = (double *)PyArray_DATA(out);
    for (npy_intp r = 0; r < n; r++) hull_of_cells(pf + 6 * r, pc[r], po + 6 * r);
    result = (PyObject *)out;
    Py_INCREF(result);
done:
    Py_XDECREF(f);
    Py_XDECREF(c);
    Py_XDECREF(out);
    return result;
}

/* batch.split_cells without the reset: per box to split (rows), the halves along its widest
 * dimension (relative to scale; the first on ties) that keep cells, each the hull of its cells;
 * each triple goes to the children of its box whose cells it reaches, octant by octant.
 * Returns (children (C, 6), src (C,) parent rows, triple index (T',), child (T',)). */
/* bisect(boxes (N, 6), rows (P,) ascending, (sx, sy, st), tb (T,)) -> children (2P, 6), ti, tc:
 * batch.bisect's children of the boxes `rows`, each halved across its widest dimension in units of
 * the scale (the first of equal ones), left half first; and the triples of those boxes, each once per
 * child (ti: the parent triple, tc: the child box), in the parents' triple order. */
static PyObject *py_bisect(PyObject *self, PyObject *args) {
    PyObject *o_boxes, *o_rows, *o_tb;
    double scale[3];
    if (!PyArg_ParseTuple(args, "OO(ddd)O", &o_boxes, &o_rows, &scale[0], &scale[1], &scale[2], &o_tb)) return NULL;
    PyArrayObject *boxes = NULL, *rows = NULL, *tb = NULL, *rch = NULL, *rti = NULL, *rtc = NULL;
    PyObject *result = NULL;
    int64_t *child = NULL;
    if (!(boxes = as_array(o_boxes, NPY_DOUBLE, 2, 6, "boxes")) || !(rows = as_array(o_rows, NPY_INT64, 1, 0, "rows")) ||
        !(tb = as_array(o_tb, NPY_INT64, 1, 0, "b")))
        goto done;
    npy_intp N = PyArray_DIM(boxes, 0), P = PyArray_DIM(rows, 0), T = PyArray_DIM(tb, 0);
    const int64_t *pr = (const int64_t *)PyArray_DATA(rows), *pb = (const int64_t *)PyArray_DATA(tb);
    if (!check_index(rows, N, P, "rows") || !check_index(tb, N, T, "b")) goto done;
    if (!(child = (int64_t *)malloc(sizeof(int64_t) * (size_t)(N + 1)))) {
        PyErr_NoMemory();
        goto done;
    }
    for (npy_intp q = 0; q < N; q++) child[q] = -1;
    for (npy_intp q = 0; q < P; q++) child[pr[q]] = q;
    npy_intp K = 0;
    for (npy_intp t = 0; t < T; t++) K += child[pb[t]] >= 0;
    npy_intp dc[2] = {2 * P, 6}, dt = 2 * K;
    if (!(rch = (PyArrayObject *)PyArray_SimpleNew(2, dc, NPY_DOUBLE)) ||
        !(rti = (PyArrayObject *)PyArray_SimpleNew(1, &dt, NPY_INT64)) ||
        !(rtc = (PyArrayObject *)PyArray_SimpleNew(1, &dt, NPY_INT64)))
        goto done;
    const double *pbox = (const double *)PyArray_DATA(boxes);
    double *pc = (double *)PyArray_DATA(rch);
    int64_t *pti = (int64_t *)PyArray_DATA(rti), *ptc = (int64_t *)PyArray_DATA(rtc);
    for (npy_intp q = 0; q < P; q++) {
        const double *b = pbox + 6 * pr[q];
        int dim = 0;
        double widest = (b[1] - b[0]) / scale[0];
        for (int d = 1; d < 3; d++) {
            double w = (b[2 * d + 1] - b[2 * d]) / scale[d];
            if (widest == widest && (w > widest || w != w)) { /* np.argmax: the first maximum, a NaN first */
                widest = w;
                dim = d;
            }
        }
        double mid = 0.5 * (b[2 * dim] + b[2 * dim + 1]);
        double *left = pc + 12 * q, *right = left + 6;
        memcpy(left, b, 6 * sizeof(double));
        memcpy(right, b, 6 * sizeof(double));
        left[2 * dim + 1] = mid;
        right[2 * dim] = mid;
    }
    for (npy_intp t = 0, k = 0; t < T; t++) {
        int64_t c = child[pb[t]];
        if (c < 0) continue;
        pti[k] = pti[k + 1] = t;
        ptc[k] = 2 * c;
        ptc[k + 1] = 2 * c + 1;
        k += 2;
    }
    result = Py_BuildValue("OOO", rch, rti, rtc);
done:
    free(child);
    Py_XDECREF(boxes);
    Py_XDECREF(rows);
    Py_XDECREF(tb);
    Py_XDECREF(rch);
    Py_XDECREF(rti);
    Py_XDECREF(rtc);
    return result;
}

/* take_rows(arrays, index) -> tuple of arrays[a][index] (rows of C-contiguous 1-D or 2-D arrays):
 * a batch's children take their parents' decision rows and triple columns in one call, copied
 * with the GIL released. */
static PyObject *py_take_rows(PyObject *self, PyObject *args) {
    PyObject *o_seq, *o_idx;
    if (!PyArg_ParseTuple(args, "OO", &o_seq, &o_idx)) return NULL;
    PyObject *seq = PySequence_Fast(o_seq, "arrays must be a sequence");
    if (!seq) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    PyArrayObject *idx = NULL, **in = NULL, **out = NULL;
    PyObject *result = NULL;
    if (!(in = (PyArrayObject **)calloc((size_t)n + 1, sizeof(PyArrayObject *))) ||
        !(out = (PyArrayObject **)calloc((size_t)n + 1, sizeof(PyArrayObject *)))) {
        PyErr_NoMemory();
        goto done;
    }
    if (!(idx = as_array(o_idx, NPY_INT64, 1, 0, "index"))) goto done;
    npy_intp K = PyArray_DIM(idx, 0), rows = -1;
    const int64_t *pi = (const int64_t *)PyArray_DATA(idx);
    for (Py_ssize_t a = 0; a < n; a++) {
        PyObject *o = PySequence_Fast_GET_ITEM(seq, a);
        in[a] = (PyArrayObject *)PyArray_FromAny(o, NULL, 1, 2, NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_ALIGNED, NULL);
        if (!in[a]) goto done;
        if (PyDataType_REFCHK(PyArray_DESCR(in[a]))) {
            PyErr_SetString(PyExc_TypeError, "take_rows copies plain numbers only");
            goto done;
        }
        if (rows < 0 || PyArray_DIM(in[a], 0) < rows) rows = PyArray_DIM(in[a], 0);
        npy_intp dims[2] = {K, PyArray_NDIM(in[a]) == 2 ? PyArray_DIM(in[a], 1) : 1};
        PyArray_Descr *d = PyArray_DESCR(in[a]);
        Py_INCREF(d);
        out[a] = (PyArrayObject *)PyArray_NewFromDescr(&PyArray_Type, d, PyArray_NDIM(in[a]), dims, NULL, NULL, 0, NULL);
        if (!out[a]) goto done;
    }
    if (n && !check_index(idx, rows, K, "index")) goto done;
    Py_BEGIN_ALLOW_THREADS;
    for (Py_ssize_t a = 0; a < n; a++) {
        size_t rb = (size_t)PyArray_ITEMSIZE(in[a]) * (size_t)(PyArray_NDIM(in[a]) == 2 ? PyArray_DIM(in[a], 1) : 1);
        const char *src = (const char *)PyArray_DATA(in[a]);
        char *dst = (char *)PyArray_DATA(out[a]);
        if (rb == 8)
            for (npy_intp k = 0; k < K; k++) ((int64_t *)dst)[k] = ((const int64_t *)src)[pi[k]];
        else if (rb == 1)
            for (npy_intp k = 0; k < K; k++) dst[k] = src[pi[k]];
        else
            for (npy_intp k = 0; k < K; k++) memcpy(dst + (size_t)k * rb, src + (size_t)pi[k] * rb, rb);
    }
    Py_END_ALLOW_THREADS;
    if (!(result = PyTuple_New(n))) goto done;
    for (Py_ssize_t a = 0; a < n; a++) {
        PyTuple_SET_ITEM(result, a, (PyObject *)out[a]);
        out[a] = NULL;
    }
done:
    for (Py_ssize_t a = 0; in && a < n; a++) Py_XDECREF(in[a]);
    for (Py_ssize_t a = 0; out && a < n; a++) Py_XDECREF(out[a]);
    free(in);
    free(out);
    Py_XDECREF(idx);
    Py_DECREF(seq);
    return result;
}

static PyObject *py_split_cells(PyObject *self, PyObject *args) {
    PyObject *o_boxes, *o_cells, *o_rows, *o_tb, *o_tm;
    double s0, s1, s2;
    if (!PyArg_ParseTuple(args, "OOO(ddd)OO", &o_boxes, &o_cells, &o_rows, &s0, &s1, &s2, &o_tb, &o_tm))
        return NULL;
    PyArrayObject *boxes = NULL, *cells = NULL, *rows = NULL, *tb = NULL, *tm = NULL;
    PyArrayObject *rch = NULL, *rsrc = NULL, *rt = NULL, *rc = NULL;
    PyObject *result = NULL;
    int64_t *child_of = NULL, *pos = NULL;
    if (!(boxes = as_array(o_boxes, NPY_DOUBLE, 2, 6, "boxes")) ||
        !(cells = as_array(o_cells, NPY_UINT64, 1, 0, "cells")) ||
        !(rows = as_array(o_rows, NPY_INT64, 1, 0, "rows")) || !(tb = as_array(o_tb, NPY_INT64, 1, 0, "b")))
        goto done;
    if (o_tm != Py_None && !(tm = as_array(o_tm, NPY_UINT64, 1, 0, "tm"))) goto done;
    npy_intp N = PyArray_DIM(boxes, 0), P = PyArray_DIM(rows, 0), T = PyArray_DIM(tb, 0);
    if (PyArray_DIM(cells, 0) != N || (tm && PyArray_DIM(tm, 0) != T)) {
        PyErr_SetString(PyExc_ValueError, "one cell mask per box and per triple");
        goto done;
    }
    if (!check_index(rows, N, P, "rows") || !check_index(tb, N, T, "b")) goto done;
    const double *pb = (const double *)PyArray_DATA(boxes), scale[3] = {s0, s1, s2};
    const uint64_t *pc = (const uint64_t *)PyArray_DATA(cells);
    const int64_t *pr = (const int64_t *)PyArray_DATA(rows), *ptb = (const int64_t *)PyArray_DATA(tb);
    const uint64_t *ptm = tm ? (const uint64_t *)PyArray_DATA(tm) : NULL;
    /* Children in parent order, the lower half first (cellgrid.halves' order). */
    npy_intp C = 0, dims[2];
    child_of = (int64_t *)malloc(sizeof(int64_t) * (size_t)(2 * N + 1));
    pos = (int64_t *)malloc(sizeof(int64_t) * (size_t)(2 * P + 1));
    uint64_t *cm = (uint64_t *)malloc(sizeof(uint64_t) * (size_t)(2 * P + 1));
    if (!child_of || !pos || !cm) {
        free(cm);
        PyErr_NoMemory();
        goto done;
    }
    for (npy_intp x = 0; x < 2 * N; x++) child_of[x] = -1;
    for (npy_intp r = 0; r < P; r++) {
        const double *f = pb + 6 * pr[r];
        /* np.argmax: the first maximum, or the first NaN */
        int d = 0;
        double best = (f[1] - f[0]) / scale[0];
        for (int e = 1; e < 3 && best == best; e++) {
            double w = (f[2 * e + 1] - f[2 * e]) / scale[e];
            if (w > best || w != w) {
                best = w;
                d = e;
            }
        }
        for (int upper = 0; upper < 2; upper++) {
            uint64_t part = upper ? RANGE_MASKS[d][2][3] : RANGE_MASKS[d][0][1];
            uint64_t c = pc[pr[r]] & part;
            if (!c) continue;
            pos[C] = pr[r];
            cm[C] = c;
            child_of[2 * pr[r] + upper] = C;
            C++;
        }
    }
    dims[0] = C;
    dims[1] = 6;
    if (!(rch = (PyArrayObject *)PyArray_SimpleNew(2, dims, NPY_DOUBLE)) ||
        !(rsrc = (PyArrayObject *)PyArray_SimpleNew(1, &C, NPY_INT64))) {
        free(cm);
        goto done;
    }
    double *pch = (double *)PyArray_DATA(rch);
    for (npy_intp c = 0; c < C; c++) hull_of_cells(pb + 6 * pos[c], cm[c], pch + 6 * c);
    memcpy(PyArray_DATA(rsrc), pos, sizeof(int64_t) * (size_t)C);
    /* Triples in triple order, each on its box's lower half (octant 0), then on its upper half. */
    npy_intp K = 0;
    int64_t *ot = (int64_t *)malloc(sizeof(int64_t) * (size_t)(2 * T + 1));
    int64_t *oc = (int64_t *)malloc(sizeof(int64_t) * (size_t)(2 * T + 1));
    if (!ot || !oc) {
        free(ot);
        free(oc);
        free(cm);
        PyErr_NoMemory();
        goto done;
    }
    for (npy_intp t = 0; t < T; t++) {
        int64_t x = ptb[t];
        uint64_t m = ptm ? ptm[t] : ~(uint64_t)0;
        for (int upper = 0; upper < 2; upper++) {
            int64_t c = child_of[2 * x + upper];
            if (c < 0 || !(m & cm[c])) continue;
            ot[K] = t;
            oc[K] = c;
            K++;
        }
    }
    free(cm);
    if (!(rt = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(rc = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64))) {
        free(ot);
        free(oc);
        goto done;
    }
    memcpy(PyArray_DATA(rt), ot, sizeof(int64_t) * (size_t)K);
    memcpy(PyArray_DATA(rc), oc, sizeof(int64_t) * (size_t)K);
    free(ot);
    free(oc);
    result = Py_BuildValue("OOOO", rch, rsrc, rt, rc);
done:
    free(child_of);
    free(pos);
    Py_XDECREF(boxes);
    Py_XDECREF(cells);
    Py_XDECREF(rows);
    Py_XDECREF(tb);
    Py_XDECREF(tm);
    Py_XDECREF(rch);
    Py_XDECREF(rsrc);
    Py_XDECREF(rt);
    Py_XDECREF(rc);
    return result;
}

/* compiled.evaluate: the whole of evaluate.evaluate after the disc pruning, in one call. */
static PyObject *py_evaluate_batch(PyObject *self, PyObject *args, PyObject *kw) {
    static char *names[] = {"boxes", "echo",   "block",       "echo_listed", "block_listed", "b",
                            "i",     "j",      "k",           "beams",       "facets",       "n_o",
                            "inside_test",     "contract",    "cells",       "jobs",         NULL};
    PyObject *o_boxes, *o_echo, *o_block, *o_el, *o_bl, *o_b, *o_i, *o_j, *o_k, *o_beams, *o_facets;
    long long n_o;
    int inside_test = 1, contract = 1, want_cells = 1, jobs = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "OOOOOOOOOOOL|pppi", names, &o_boxes, &o_echo, &o_block, &o_el,
                                     &o_bl, &o_b, &o_i, &o_j, &o_k, &o_beams, &o_facets, &n_o, &inside_test,
                                     &contract, &want_cells, &jobs))
        return NULL;
    PyArrayObject *boxes = NULL, *el = NULL, *bl = NULL, *beams = NULL, *facets = NULL;
    PyArrayObject *rb = NULL, *ri = NULL, *rj = NULL, *rk = NULL, *rtm = NULL, *rcells = NULL, *rin = NULL,
                  *rund = NULL;
    decisions_t D = {0};
    PyObject *result = NULL;
    cols_t C = {0};
    uint8_t *outside = NULL, *has = NULL, *full = NULL, *keep = NULL, *emptied = NULL;
    int64_t *sb = NULL, *si = NULL;
    double *se = NULL;
    uint64_t *masks = NULL, *cells = NULL;
    by_box_t G = {NULL, NULL};
    if (!as_inout(o_boxes, NPY_DOUBLE, -1, 6, "boxes", &boxes)) goto done;
    npy_intp N = PyArray_DIM(boxes, 0);
    if (!open_decisions(o_echo, o_block, o_b, o_i, o_j, o_k, N, &D)) goto done;
    npy_intp nn = D.nn, T = D.T;
    if (!(el = as_array(o_el, NPY_BOOL, 2, nn, "echo_listed")) || !(bl = as_array(o_bl, NPY_BOOL, 2, nn, "block_listed")))
        goto done;
    if (PyArray_DIM(el, 0) != N || PyArray_DIM(bl, 0) != N) {
        PyErr_SetString(PyExc_ValueError, "echo_listed and block_listed must be (N, n)");
        goto done;
    }
    if (!(beams = as_array(o_beams, NPY_DOUBLE, 2, B_COLS, "beams")) ||
        !(facets = as_array(o_facets, NPY_DOUBLE, 2, F_COLS, "facets")))
        goto done;
    if (!check_index(D.j, PyArray_DIM(facets, 0), T, "j")) goto done;
    if (PyArray_DIM(beams, 0) < nn) {
        PyErr_SetString(PyExc_ValueError, "beams must have one row per beam");
        goto done;
    }
    long long q = (long long)nn - n_o;
    if (n_o < 0 || (contract && nn > 0 && q < 1)) {
        PyErr_SetString(PyExc_ValueError, "n_o must be in [0, n)");
        goto done;
    }
    npy_intp pairs = N * nn;
    C.b = (int64_t *)malloc(sizeof(int64_t) * (size_t)(T + 1));
    C.i = (int64_t *)malloc(sizeof(int64_t) * (size_t)(T + 1));
    C.j = (int64_t *)malloc(sizeof(int64_t) * (size_t)(T + 1));
    C.k = (int8_t *)malloc((size_t)(T + 1));
    outside = (uint8_t *)calloc((size_t)N + 1, 1);
    has = (uint8_t *)malloc((size_t)pairs + 1);
    full = (uint8_t *)malloc((size_t)pairs + 1);
    if (!C.b || !C.i || !C.j || !C.k || !outside || !has || !full) {
        PyErr_NoMemory();
        goto done;
    }
    double *pbox = (double *)PyArray_DATA(boxes);
    int8_t *pecho = (int8_t *)PyArray_DATA(D.echo), *pblock = (int8_t *)PyArray_DATA(D.block);
    const uint8_t *pel = (const uint8_t *)PyArray_DATA(el), *pbl = (const uint8_t *)PyArray_DATA(bl);
    const int64_t *ib = (const int64_t *)PyArray_DATA(D.b), *ii = (const int64_t *)PyArray_DATA(D.i),
                  *ij = (const int64_t *)PyArray_DATA(D.j);
    const int8_t *ik = (const int8_t *)PyArray_DATA(D.k);
    int failed = 0, have_cells = 0;
    npy_intp K = 0, tested = 0;
    Py_BEGIN_ALLOW_THREADS;
    set_threads(jobs);
    /* Boxes already refuted by enough beams spend nothing on facet tests. */
    mark_outside(pecho, pblock, N, nn, n_o, outside);
    for (npy_intp t = 0; t < T; t++) {
        if (outside[ib[t]]) continue;
        C.b[K] = ib[t];
        C.i[K] = ii[t];
        C.j[K] = ij[t];
        C.k[K] = ik[t];
        K++;
    }
    tested = K;
    C.out = (uint8_t *)malloc((size_t)K + 1);
    C.proven = (uint8_t *)malloc((size_t)K + 1);
    C.flag = (uint8_t *)malloc((size_t)K + 1);
    C.enc = (double *)malloc(sizeof(double) * (size_t)(6 * K + 1));
    if (!C.out || !C.proven || !C.flag || !C.enc) failed = 1;
    if (!failed && K) {
        job_t J = {pbox, C.b, C.i, C.j, C.k, (const double *)PyArray_DATA(beams),
                   (const double *)PyArray_DATA(facets), inside_test, contract, C.out, C.proven, C.enc, NULL};
        npy_intp blocks = (K + CHUNK - 1) / CHUNK;
        int exact = nan_given(pbox, N, beams, facets);
#pragma omp parallel for schedule(dynamic, 4) if (K > 2048)
        for (npy_intp c = 0; c < blocks; c++)
            eval_checked(&J, c * CHUNK, (c + 1) * CHUNK < K ? (c + 1) * CHUNK : K, exact);
        for (npy_intp t = 0; t < K; t++) C.flag[t] = !C.out[t];
        K = compact(&C, C.flag, K);
    }
    if (!failed) {
        /* No candidate facet left: no echo is possible / the inner sector is free. */
        refute(pecho, pel, pairs, C.b, C.i, C.k, NULL, K, 0, nn, has);
        refute(pblock, pbl, pairs, C.b, C.i, C.k, NULL, K, 1, nn, has);
        memset(outside, 0, (size_t)N);
        mark_outside(pecho, pblock, N, nn, n_o, outside);
    }
    if (!failed && K) {
        for (npy_intp t = 0; t < K; t++) C.flag[t] = !outside[C.b[t]];
        K = compact(&C, C.flag, K);
        if (inside_test) {
            int any = 0;
            for (npy_intp t = 0; t < K; t++) {
                if (!C.proven[t]) continue;
                any = 1;
                (C.k[t] == 1 ? pblock : pecho)[C.b[t] * nn + C.i[t]] = D_YES;
            }
            if (any) mark_outside(pecho, pblock, N, nn, n_o, outside);
        }
        /* flag: still open; keep: selected for the contractions (open echo triples). */
        uint8_t *still = C.flag;
        for (npy_intp t = 0; t < K; t++) {
            npy_intp p = C.b[t] * nn + C.i[t];
            still[t] = (C.k[t] == 0 ? pecho[p] : pblock[p]) == D_OPEN && !outside[C.b[t]];
        }
        if (contract) {
            npy_intp ns = 0;
            int impossible = 0;
            if (!(keep = (uint8_t *)malloc((size_t)K + 1))) failed = 1;
            for (npy_intp t = 0; !failed && t < K; t++) {
                keep[t] = still[t] && C.k[t] == 0;
                if (!keep[t]) continue;
                ns++;
                const double *e = C.enc + 6 * t;
                if (e[0] > e[1] || e[2] > e[3] || e[4] > e[5]) {
                    /* A triple with no feasible pose left in its box is no candidate any more. */
                    still[t] = 0;
                    impossible = 1;
                }
            }
            if (!failed && impossible) {
                refute(pecho, pel, pairs, C.b, C.i, C.k, still, K, 0, nn, has);
                mark_outside(pecho, pblock, N, nn, n_o, outside);
            }
            sb = (int64_t *)malloc(sizeof(int64_t) * (size_t)(ns + 1));
            si = (int64_t *)malloc(sizeof(int64_t) * (size_t)(ns + 1));
            se = (double *)malloc(sizeof(double) * (size_t)(6 * ns + 1));
            emptied = (uint8_t *)malloc((size_t)N + 1);
            if (failed || !sb || !si || !se || !emptied) failed = 1;
            if (!failed) {
                npy_intp s = 0;
                for (npy_intp t = 0; t < K; t++) {
                    if (!keep[t]) continue;
                    sb[s] = C.b[t];
                    si[s] = C.i[t];
                    memcpy(se + 6 * s, C.enc + 6 * t, 6 * sizeof(double));
                    s++;
                }
                holds_anywhere(pecho, pblock, pel, pairs, full);
                if (!by_box(sb, ns, N, &G) || !q_relaxed_core(pbox, N, nn, full, &G, si, se, q, emptied))
                    failed = 1;
                for (npy_intp x = 0; !failed && x < N; x++) outside[x] |= emptied[x];
            }
            if (!failed && want_cells) {
                masks = (uint64_t *)malloc(sizeof(uint64_t) * (size_t)(ns + 1));
                cells = (uint64_t *)malloc(sizeof(uint64_t) * (size_t)(N + 1));
                C.tm = (uint64_t *)malloc(sizeof(uint64_t) * (size_t)(K + 1));
                if (!masks || !cells || !C.tm) failed = 1;
            }
            if (!failed && want_cells) {
#pragma omp parallel for schedule(static, 256) if (ns > 1024)
                for (npy_intp s = 0; s < ns; s++) masks[s] = triple_cells(pbox + 6 * sb[s], se + 6 * s);
                /* the decisions are unchanged since the q-relaxed contraction: `full` holds */
                if (!surviving_core(N, nn, &G, si, masks, full, q, cells)) failed = 1;
                for (npy_intp x = 0; x < N; x++) outside[x] |= cells[x] == 0;
                have_cells = 1;
                npy_intp s = 0;
                for (npy_intp t = 0; t < K; t++) C.tm[t] = keep[t] ? masks[s++] : ~(uint64_t)0;
            }
            for (npy_intp t = 0; t < K; t++) still[t] = still[t] && !outside[C.b[t]];
        }
        if (!failed) K = compact(&C, still, K);
    }
    Py_END_ALLOW_THREADS;
    if (failed) {
        PyErr_NoMemory();
        goto done;
    }
    if (!(rb = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(ri = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(rj = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT64)) ||
        !(rk = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_INT8)) ||
        !(rin = (PyArrayObject *)PyArray_SimpleNew(1, &N, NPY_BOOL)) ||
        !(rund = (PyArrayObject *)PyArray_SimpleNew(1, &N, NPY_BOOL)))
        goto done;
    memcpy(PyArray_DATA(rb), C.b, sizeof(int64_t) * (size_t)K);
    memcpy(PyArray_DATA(ri), C.i, sizeof(int64_t) * (size_t)K);
    memcpy(PyArray_DATA(rj), C.j, sizeof(int64_t) * (size_t)K);
    memcpy(PyArray_DATA(rk), C.k, (size_t)K);
    if (have_cells) {
        if (!(rtm = (PyArrayObject *)PyArray_SimpleNew(1, &K, NPY_UINT64)) ||
            !(rcells = (PyArrayObject *)PyArray_SimpleNew(1, &N, NPY_UINT64)))
            goto done;
        memcpy(PyArray_DATA(rtm), C.tm, sizeof(uint64_t) * (size_t)K);
        memcpy(PyArray_DATA(rcells), cells, sizeof(uint64_t) * (size_t)N);
    }
    {
        uint8_t *pin = (uint8_t *)PyArray_DATA(rin), *pund = (uint8_t *)PyArray_DATA(rund);
        for (npy_intp x = 0; x < N; x++) {
            long long c = 0;
            for (npy_intp y = 0; y < nn; y++) c += (pecho[x * nn + y] == D_YES) & (pblock[x * nn + y] == D_NO);
            pin[x] = !outside[x] && c >= q;
            pund[x] = !outside[x] && !pin[x];
        }
    }
    result = Py_BuildValue("OOOOOOOOn", rb, ri, rj, rk, rtm ? (PyObject *)rtm : Py_None,
                           rcells ? (PyObject *)rcells : Py_None, rin, rund, (Py_ssize_t)tested);
done:
    free(C.b);
    free(C.i);
    free(C.j);
    free(C.k);
    free(C.out);
    free(C.proven);
    free(C.flag);
    free(C.enc);
    free(C.tm);
    free(outside);
    free(has);
    free(full);
    free(keep);
    free(emptied);
    free(sb);
    free(si);
    free(se);
    free_by_box(&G);
    free(masks);
    free(cells);
    if (boxes) PyArray_ResolveWritebackIfCopy(boxes);
    close_decisions(&D);
    Py_XDECREF(boxes);
    Py_XDECREF(el);
    Py_XDECREF(bl);
    Py_XDECREF(beams);
    Py_XDECREF(facets);
    Py_XDECREF(rb);
    Py_XDECREF(ri);
    Py_XDECREF(rj);
    Py_XDECREF(rk);
    Py_XDECREF(rtm);
    Py_XDECREF(rcells);
    Py_XDECREF(rin);
    Py_XDECREF(rund);
    return result;
}

/* next_steps(a) -> (next_down(a), next_up(a)) elementwise, for the tests. */
static PyObject *py_next_steps(PyObject *self, PyObject *args) {
    PyObject *o;
    if (!PyArg_ParseTuple(args, "O", &o)) return NULL;
    PyArrayObject *a = as_array(o, NPY_DOUBLE, 1, 0, "a");
    if (!a) return NULL;
    npy_intp n = PyArray_DIM(a, 0);
    PyArrayObject *lo = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_DOUBLE);
    PyArrayObject *hi = (PyArrayObject *)PyArray_SimpleNew(1, &n, NPY_DOUBLE);
    if (!lo || !hi) {
        Py_DECREF(a);
        Py_XDECREF(lo);
        Py_XDECREF(hi);
        return NULL;
    }
    const double *pa = (const double *)PyArray_DATA(a);
    for (npy_intp q = 0; q < n; q++) {
        ((double *)PyArray_DATA(lo))[q] = next_down(pa[q]);
        ((double *)PyArray_DATA(hi))[q] = next_up(pa[q]);
    }
    Py_DECREF(a);
    return Py_BuildValue("NN", lo, hi);
}

/* set_trig_cache(on) -> the previous setting: sincos_kept's table on or off, for the tests and
 * benchmarks (the same results either way). */
static PyObject *py_set_trig_cache(PyObject *self, PyObject *args) {
    int on;
    if (!PyArg_ParseTuple(args, "p", &on)) return NULL;
    int was = KEEP_TRIG;
    KEEP_TRIG = on;
    return PyBool_FromLong(was);
}

static PyObject *py_max_threads(PyObject *self, PyObject *noargs) {
#ifdef _OPENMP
    return PyLong_FromLong(omp_get_max_threads());
#else
    return PyLong_FromLong(1);
#endif
}

static PyMethodDef methods[] = {
    {"evaluate", (PyCFunction)(void (*)(void))py_evaluate, METH_VARARGS | METH_KEYWORDS,
     "evaluate(boxes, b, i, j, k, beams, facets, inside_test=True, contract=True, jobs=0, detail=False)\n"
     "Per triple: never (out), always (proven) and the contracted (x, y, theta) enclosures (K, 6)."},
    {"triple_cells", (PyCFunction)(void (*)(void))py_triple_cells, METH_VARARGS | METH_KEYWORDS,
     "triple_cells(boxes, b, enc, jobs=0)\nCells of box b that each enclosure meets (uint64 masks)."},
    {"cos_sin", py_cos_sin, METH_VARARGS, "cos_sin(lo, hi) -> (K, 4): cos lo, hi, sin lo, hi."},
    {"disc_keep", (PyCFunction)(void (*)(void))py_disc_keep, METH_VARARGS | METH_KEYWORDS,
     "disc_keep(pos, cx, cy, r, segments, j, jobs=0)\nWhether facet j[t] reaches disc pos[t] (-1: no disc)."},
    {"explain_poses", py_explain_poses, METH_VARARGS,
     "explain_poses(facets, mounts, angles, half_widths, ranges, range_errors, poses, tie, grid, jobs=0)\n"
     "-> (facet (p, n), consistent (p, n)): pointbatch.explain_poses."},
    {"grid_near", py_grid_near, METH_VARARGS,
     "grid_near(cx, cy, r, x0, y0, cell, nx, ny, start, items, facets) -> (query, facet)."},
    {"pair_hulls", py_pair_hulls, METH_VARARGS, "pair_hulls(N, n, b, i, enc) -> lo, hi (3, N, n)."},
    {"surviving_cells", py_surviving_cells, METH_VARARGS,
     "surviving_cells(N, n, b, i, masks, full, q) -> (N,) uint64."},
    {"q_relaxed", py_q_relaxed, METH_VARARGS,
     "q_relaxed(boxes, full, b, i, enc, q) -> emptied (N,): boxes shrunk in place to where q beams reach."},
    {"cells_hull", py_cells_hull, METH_VARARGS, "cells_hull(frames, cells) -> (K, 6) hulls."},
    {"bisect", py_bisect, METH_VARARGS, "Children of boxes halved across their widest dimension, and their triples."},
    {"take_rows", py_take_rows, METH_VARARGS, "Rows of several arrays at one index, in one call."},
    {"next_steps", py_next_steps, METH_VARARGS, "The kernel's nextafter towards -inf and +inf, elementwise."},
    {"split_cells", py_split_cells, METH_VARARGS,
     "split_cells(boxes, cells, rows, scale, b, tm) -> (children, src, triple, child)."},
    {"nearest_facet", py_nearest_facet, METH_VARARGS,
     "nearest_facet(cx, cy, x0, y0, cell, nx, ny, start, items, facets, cap, jobs=0) -> (k,)\n"
     "Per point, the least distance to the facets of the 3 x 3 grid cells around it, at most cap."},
    {"disc_prune", (PyCFunction)(void (*)(void))py_disc_prune, METH_VARARGS | METH_KEYWORDS,
     "disc_prune(boxes, echo, block, echo_listed, block_listed, b, i, j, k, beams, field..., grid..., jobs=0)\n"
     "-> (b, i, j, k)."},
    {"evaluate_batch", (PyCFunction)(void (*)(void))py_evaluate_batch, METH_VARARGS | METH_KEYWORDS,
     "evaluate_batch(boxes, echo, block, echo_listed, block_listed, b, i, j, k, beams, facets, n_o,\n"
     "               inside_test=True, contract=True, cells=True, jobs=0)\n"
     "One batch's evaluation after the disc pruning (boxes, echo, block updated in place)\n"
     "-> (b, i, j, k, tm or None, cells or None, inside, undecided, tested)."},
    {"set_trig_cache", py_set_trig_cache, METH_VARARGS,
     "set_trig_cache(on) -> previous: keep recent sines and cosines (the same results either way)."},
    {"max_threads", py_max_threads, METH_NOARGS, "Threads the kernel may use (1 without OpenMP)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernel",
                                    "Compiled per-triple tests of the range engine.", -1, methods};

/* The float64 loop of numpy's ufunc `name` (all arguments double), or NULL. */
static loop_t find_loop(PyObject *numpy_mod, const char *name, void **data) {
    PyObject *u = PyObject_GetAttrString(numpy_mod, name);
    loop_t found = NULL;
    if (u && PyObject_TypeCheck(u, &PyUFunc_Type)) {
        PyUFuncObject *uf = (PyUFuncObject *)u;
        for (int t = 0; t < uf->ntypes && !found; t++) {
            int all = 1;
            for (int a = 0; a < uf->nargs; a++) all &= uf->types[t * uf->nargs + a] == NPY_DOUBLE;
            if (all && uf->functions[t]) {
                found = (loop_t)uf->functions[t];
                *data = uf->data ? uf->data[t] : NULL;
            }
        }
    }
    Py_XDECREF(u);
    PyErr_Clear();
    return found;
}

PyMODINIT_FUNC PyInit__kernel(void) {
    import_array();
    import_umath();
    PyObject *numpy_mod = PyImport_ImportModule("numpy");
    if (numpy_mod) {
        L_ACOS = find_loop(numpy_mod, "arccos", &D_ACOS);
        L_ASIN = find_loop(numpy_mod, "arcsin", &D_ASIN);
        L_ATAN = find_loop(numpy_mod, "arctan", &D_ATAN);
        L_ATAN2 = find_loop(numpy_mod, "arctan2", &D_ATAN2);
        L_COS = find_loop(numpy_mod, "cos", &D_COS);
        L_SIN = find_loop(numpy_mod, "sin", &D_SIN);
        L_HYPOT = find_loop(numpy_mod, "hypot", &D_HYPOT);
        Py_DECREF(numpy_mod);
    }
    PyErr_Clear();
    TWO_PI_LO = dn(TWO_PI + -1e-15);
    TWO_PI_HI = up(TWO_PI + 1e-15);
    for (int d = 0; d < 3; d++)
        for (int a = 0; a < GRID; a++)
            for (int b = 0; b < GRID; b++) {
                uint64_t m = 0;
                for (int c = 0; c < GRID * GRID * GRID; c++) {
                    int idx = cell_index(c, d);
                    if (b >= a && idx >= a && idx <= b) m |= (uint64_t)1 << c;
                }
                RANGE_MASKS[d][a][b] = m;
            }
    return PyModule_Create(&module);
}
