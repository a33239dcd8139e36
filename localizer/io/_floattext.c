/*
 * Floats as text, fast (localizer.io._floattext): the shortest decimal string
 * that reads back as the same double, written as Python's repr() writes it,
 * for the paving's rows (millions of numbers, where repr() costs ~0.4 us each).
 *
 * The digits come from Ryu (Ulf Adams, "Ryu: fast float-to-string conversion",
 * PLDI 2018): the shortest digit string inside the double's rounding interval
 * (its ends included when the mantissa is even, as round-half-even reading
 * does), and of those the nearest to the double, ties away from the last digit
 * removed unless the exact value ends in ...50..0 (then to even). Python's
 * repr() (David Gay's dtoa, mode 0) picks the same string; the tests compare
 * the two on millions of doubles. The tables of 5^i and 2^j / 5^i are made in
 * Python from exact integers (floattext.py) and handed over once.
 *
 * Layout, as float.__repr__: plain notation when the decimal point falls
 * after -4 < decpt <= 16 digits, with ".0" after an integer; else d.ddde+XX
 * with at least two exponent digits; "-0.0", "inf", "-inf", "nan".
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_20_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define MANTISSA_BITS 52
#define BIAS 1023
#define POW5_INV_BITCOUNT 125
#define POW5_BITCOUNT 125
#define POW5_INV_TABLE_SIZE 342
#define POW5_TABLE_SIZE 326

typedef unsigned __int128 u128;

/* [i][0]: low 64 bits, [i][1]: high bits; filled by set_tables(). */
static uint64_t POW5_INV_SPLIT[POW5_INV_TABLE_SIZE][2];
static uint64_t POW5_SPLIT[POW5_TABLE_SIZE][2];
static int have_tables = 0;

/* ceil(log2(5^e)) for 0 <= e <= 3528; floor(log10(2^e)) for e <= 1650; floor(log10(5^e)) for e <= 2620. */
static inline int32_t pow5bits(int32_t e) { return (int32_t)(((uint32_t)e * 1217359) >> 19) + 1; }
static inline uint32_t log10_pow2(int32_t e) { return ((uint32_t)e * 78913) >> 18; }
static inline uint32_t log10_pow5(int32_t e) { return ((uint32_t)e * 732923) >> 20; }

static inline uint32_t pow5_factor(uint64_t v) {
    uint32_t count = 0;
    while (v % 5 == 0) {
        v /= 5;
        count++;
    }
    return count;
}
static inline int multiple_of_pow5(uint64_t v, uint32_t p) { return pow5_factor(v) >= p; }
static inline int multiple_of_pow2(uint64_t v, uint32_t p) { return (v & ((1ull << p) - 1)) == 0; }

/* (m * mul) >> j for the 128-bit mul, j >= 64. */
static inline uint64_t mul_shift(uint64_t m, const uint64_t *mul, int32_t j) {
    u128 low = (u128)m * mul[0], high = (u128)m * mul[1];
    return (uint64_t)(((low >> 64) + high) >> (j - 64));
}

/* The shortest digits `*digits` and exponent `*exp10` (value = digits 10^exp10) of a finite, nonzero
 * double of IEEE fields (mantissa, exponent). */
static void shortest(uint64_t ieee_mantissa, uint32_t ieee_exponent, uint64_t *digits, int32_t *exp10) {
    int32_t e2;
    uint64_t m2;
    if (ieee_exponent == 0) {
        e2 = 1 - BIAS - MANTISSA_BITS - 2;
        m2 = ieee_mantissa;
    } else {
        e2 = (int32_t)ieee_exponent - BIAS - MANTISSA_BITS - 2;
        m2 = (1ull << MANTISSA_BITS) | ieee_mantissa;
    }
    const int accept_bounds = (m2 & 1) == 0;
    /* The interval [mm, mp] of numbers that round to the double, in units of 2^e2 (times 4). */
    const uint64_t mv = 4 * m2;
    const uint32_t mm_shift = ieee_mantissa != 0 || ieee_exponent <= 1;
    uint64_t vr, vp, vm;
    int32_t e10;
    int vm_trailing_zeros = 0, vr_trailing_zeros = 0;
    if (e2 >= 0) {
        const uint32_t q = log10_pow2(e2) - (e2 > 3);
        e10 = (int32_t)q;
        const int32_t k = POW5_INV_BITCOUNT + pow5bits((int32_t)q) - 1;
        const int32_t i = -e2 + (int32_t)q + k;
        vr = mul_shift(mv, POW5_INV_SPLIT[q], i);
        vp = mul_shift(mv + 2, POW5_INV_SPLIT[q], i);
        vm = mul_shift(mv - 1 - mm_shift, POW5_INV_SPLIT[q], i);
        if (q <= 21) {
            /* At most one of mp, mv, mm is a multiple of 5. */
            if (mv % 5 == 0)
                vr_trailing_zeros = multiple_of_pow5(mv, q);
            else if (accept_bounds)
                vm_trailing_zeros = multiple_of_pow5(mv - 1 - mm_shift, q);
            else
                vp -= multiple_of_pow5(mv + 2, q);
        }
    } else {
        const uint32_t q = log10_pow5(-e2) - (-e2 > 1);
        e10 = (int32_t)q + e2;
        const int32_t i = -e2 - (int32_t)q;
        const int32_t k = pow5bits(i) - POW5_BITCOUNT;
        const int32_t j = (int32_t)q - k;
        vr = mul_shift(mv, POW5_SPLIT[i], j);
        vp = mul_shift(mv + 2, POW5_SPLIT[i], j);
        vm = mul_shift(mv - 1 - mm_shift, POW5_SPLIT[i], j);
        if (q <= 1) {
            /* mv = 4 m2 has two trailing zero bits; mm has one iff mm_shift; mp = mv + 2 has one. */
            vr_trailing_zeros = 1;
            if (accept_bounds)
                vm_trailing_zeros = mm_shift == 1;
            else
                --vp;
        } else if (q < 63) {
            /* vr is exact iff mv 5^i is a multiple of 2^q: iff mv has q trailing zero bits. */
            vr_trailing_zeros = multiple_of_pow2(mv, q);
        }
    }
    /* Drop digits while the interval still holds a shorter number. */
    int32_t removed = 0;
    uint8_t last_removed = 0;
    uint64_t output;
    if (vm_trailing_zeros || vr_trailing_zeros) {
        for (;;) {
            const uint64_t vp10 = vp / 10, vm10 = vm / 10;
            if (vp10 <= vm10) break;
            const uint32_t vm_mod = (uint32_t)(vm - 10 * vm10);
            const uint64_t vr10 = vr / 10;
            const uint32_t vr_mod = (uint32_t)(vr - 10 * vr10);
            vm_trailing_zeros &= vm_mod == 0;
            vr_trailing_zeros &= last_removed == 0;
            last_removed = (uint8_t)vr_mod;
            vr = vr10;
            vp = vp10;
            vm = vm10;
            removed++;
        }
        if (vm_trailing_zeros) {
            for (;;) {
                const uint64_t vm10 = vm / 10;
                const uint32_t vm_mod = (uint32_t)(vm - 10 * vm10);
                if (vm_mod != 0) break;
                const uint64_t vp10 = vp / 10, vr10 = vr / 10;
                const uint32_t vr_mod = (uint32_t)(vr - 10 * vr10);
                vr_trailing_zeros &= last_removed == 0;
                last_removed = (uint8_t)vr_mod;
                vr = vr10;
                vp = vp10;
                vm = vm10;
                removed++;
            }
        }
        if (vr_trailing_zeros && last_removed == 5 && vr % 2 == 0) last_removed = 4; /* exactly ...5: to even */
        output = vr + ((vr == vm && (!accept_bounds || !vm_trailing_zeros)) || last_removed >= 5);
    } else {
        int round_up = 0;
        const uint64_t vp100 = vp / 100, vm100 = vm / 100;
        if (vp100 > vm100) { /* two digits at once, the common case */
            const uint64_t vr100 = vr / 100;
            round_up = (uint32_t)(vr - 100 * vr100) >= 50;
            vr = vr100;
            vp = vp100;
            vm = vm100;
            removed += 2;
        }
        for (;;) {
            const uint64_t vp10 = vp / 10, vm10 = vm / 10;
            if (vp10 <= vm10) break;
            const uint64_t vr10 = vr / 10;
            round_up = (uint32_t)(vr - 10 * vr10) >= 5;
            vr = vr10;
            vp = vp10;
            vm = vm10;
            removed++;
        }
        output = vr + (vr == vm || round_up);
    }
    *digits = output;
    *exp10 = e10 + removed;
}

/* Write repr(x) at out (room for 32 characters); returns its length. */
static int write_double(double x, char *out) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    const int negative = (int)(bits >> 63);
    const uint64_t ieee_mantissa = bits & ((1ull << MANTISSA_BITS) - 1);
    const uint32_t ieee_exponent = (uint32_t)((bits >> MANTISSA_BITS) & 0x7ff);
    char *p = out;
    if (ieee_exponent == 0x7ff) {
        if (ieee_mantissa) {
            memcpy(p, "nan", 3);
            return 3;
        }
        if (negative) *p++ = '-';
        memcpy(p, "inf", 3);
        return (int)(p - out) + 3;
    }
    if (negative) *p++ = '-';
    if (ieee_exponent == 0 && ieee_mantissa == 0) {
        memcpy(p, "0.0", 3);
        return (int)(p - out) + 3;
    }
    uint64_t digits;
    int32_t exp10;
    shortest(ieee_mantissa, ieee_exponent, &digits, &exp10);
    char d[20];
    int n = 0;
    for (uint64_t v = digits; v; v /= 10) d[n++] = (char)('0' + v % 10); /* reversed */
    const int decpt = exp10 + n;                                          /* digits, then decpt - n zeros */
    if (decpt > -4 && decpt <= 16) {
        if (decpt <= 0) {
            *p++ = '0';
            *p++ = '.';
            for (int z = 0; z < -decpt; z++) *p++ = '0';
            for (int k = n - 1; k >= 0; k--) *p++ = d[k];
        } else if (decpt >= n) {
            for (int k = n - 1; k >= 0; k--) *p++ = d[k];
            for (int z = 0; z < decpt - n; z++) *p++ = '0';
            *p++ = '.';
            *p++ = '0';
        } else {
            for (int k = n - 1; k >= n - decpt; k--) *p++ = d[k];
            *p++ = '.';
            for (int k = n - decpt - 1; k >= 0; k--) *p++ = d[k];
        }
    } else {
        *p++ = d[n - 1];
        if (n > 1) {
            *p++ = '.';
            for (int k = n - 2; k >= 0; k--) *p++ = d[k];
        }
        int e = decpt - 1;
        *p++ = 'e';
        *p++ = e < 0 ? '-' : '+';
        if (e < 0) e = -e;
        if (e >= 100) *p++ = (char)('0' + e / 100);
        *p++ = (char)('0' + (e / 10) % 10);
        *p++ = (char)('0' + e % 10);
    }
    return (int)(p - out);
}

static int write_int(long long v, char *out) {
    char d[24];
    int n = 0;
    unsigned long long u = v < 0 ? 0ull - (unsigned long long)v : (unsigned long long)v;
    do {
        d[n++] = (char)('0' + u % 10);
        u /= 10;
    } while (u);
    char *p = out;
    if (v < 0) *p++ = '-';
    while (n) *p++ = d[--n];
    return (int)(p - out);
}

/* set_tables(inverse: bytes, powers: bytes): the (342, 2) and (326, 2) uint64 tables, low word first. */
static PyObject *set_tables(PyObject *self, PyObject *args) {
    Py_buffer inv, pow;
    if (!PyArg_ParseTuple(args, "y*y*", &inv, &pow)) return NULL;
    int ok = inv.len == (Py_ssize_t)sizeof POW5_INV_SPLIT && pow.len == (Py_ssize_t)sizeof POW5_SPLIT;
    if (ok) {
        memcpy(POW5_INV_SPLIT, inv.buf, sizeof POW5_INV_SPLIT);
        memcpy(POW5_SPLIT, pow.buf, sizeof POW5_SPLIT);
        have_tables = 1;
    }
    PyBuffer_Release(&inv);
    PyBuffer_Release(&pow);
    if (!ok) {
        PyErr_SetString(PyExc_ValueError, "tables of the wrong size");
        return NULL;
    }
    Py_RETURN_NONE;
}

static int ready(void) {
    if (!have_tables) PyErr_SetString(PyExc_RuntimeError, "set_tables() first");
    return have_tables;
}

/* reprs(values: float64 array) -> str: repr() of each, one per line. */
static PyObject *reprs(PyObject *self, PyObject *arg) {
    if (!ready()) return NULL;
    PyArrayObject *a = (PyArrayObject *)PyArray_FROMANY(arg, NPY_FLOAT64, 1, 1, NPY_ARRAY_C_CONTIGUOUS);
    if (!a) return NULL;
    const npy_intp n = PyArray_DIM(a, 0);
    const double *x = (const double *)PyArray_DATA(a);
    char *buf = (char *)PyMem_Malloc((size_t)n * 33 + 1);
    if (!buf) {
        Py_DECREF(a);
        return PyErr_NoMemory();
    }
    size_t len = 0;
    for (npy_intp i = 0; i < n; i++) {
        len += (size_t)write_double(x[i], buf + len);
        buf[len++] = '\n';
    }
    Py_DECREF(a);
    PyObject *text = PyUnicode_DecodeASCII(buf, (Py_ssize_t)len, NULL);
    PyMem_Free(buf);
    return text;
}

/* box_rows(boxes (k, 6) float64, inside (k,) bool, labels (k,) int64, json: bool, suffix: str = "")
 * -> str. CSV: "x_lo,x_hi,y_lo,y_hi,theta_lo,theta_hi,status,component<suffix>\n" per box; JSON: the
 * rows as '[x_lo, ..., "status", component<suffix>]' joined by ", " (no brackets around them). */
static PyObject *box_rows(PyObject *self, PyObject *args) {
    PyObject *ob, *oi, *ol;
    int json;
    const char *suffix = "";
    Py_ssize_t suffix_len = 0;
    if (!PyArg_ParseTuple(args, "OOOp|s#", &ob, &oi, &ol, &json, &suffix, &suffix_len) || !ready()) return NULL;
    PyArrayObject *b = (PyArrayObject *)PyArray_FROMANY(ob, NPY_FLOAT64, 2, 2, NPY_ARRAY_C_CONTIGUOUS);
    PyArrayObject *in = b ? (PyArrayObject *)PyArray_FROMANY(oi, NPY_BOOL, 1, 1, NPY_ARRAY_C_CONTIGUOUS) : NULL;
    PyArrayObject *lab = in ? (PyArrayObject *)PyArray_FROMANY(ol, NPY_INT64, 1, 1, NPY_ARRAY_C_CONTIGUOUS) : NULL;
    PyObject *text = NULL;
    char *buf = NULL;
    if (!lab) goto done;
    const npy_intp k = PyArray_DIM(b, 0);
    if (PyArray_DIM(b, 1) != 6 || PyArray_DIM(in, 0) != k || PyArray_DIM(lab, 0) != k) {
        PyErr_SetString(PyExc_ValueError, "boxes (k, 6), inside (k,) and labels (k,) expected");
        goto done;
    }
    /* A row: six numbers of at most 32 characters, the status, the label, separators. */
    const size_t row_max = 6 * 34 + 16 + 24 + 16 + (size_t)suffix_len;
    if (!(buf = (char *)PyMem_Malloc((size_t)k * row_max + 1))) {
        PyErr_NoMemory();
        goto done;
    }
    const double *x = (const double *)PyArray_DATA(b);
    const npy_bool *ins = (const npy_bool *)PyArray_DATA(in);
    const npy_int64 *l = (const npy_int64 *)PyArray_DATA(lab);
    const char *sep = json ? ", " : ",";
    const size_t sep_len = json ? 2 : 1;
    size_t len = 0;
    Py_BEGIN_ALLOW_THREADS;
    for (npy_intp r = 0; r < k; r++) {
        if (json) {
            if (r) {
                memcpy(buf + len, ", ", 2);
                len += 2;
            }
            buf[len++] = '[';
        }
        for (int c = 0; c < 6; c++) {
            const double v = x[6 * r + c];
            if (json && !isfinite(v)) { /* strict JSON: null, as the summary writes them */
                memcpy(buf + len, "null", 4);
                len += 4;
            } else {
                len += (size_t)write_double(v, buf + len);
            }
            memcpy(buf + len, sep, sep_len);
            len += sep_len;
        }
        const char *status = ins[r] ? (json ? "\"inside\"" : "inside") : (json ? "\"boundary\"" : "boundary");
        const size_t status_len = strlen(status);
        memcpy(buf + len, status, status_len);
        len += status_len;
        memcpy(buf + len, sep, sep_len);
        len += sep_len;
        len += (size_t)write_int((long long)l[r], buf + len);
        memcpy(buf + len, suffix, (size_t)suffix_len);
        len += (size_t)suffix_len;
        buf[len++] = json ? ']' : '\n';
    }
    Py_END_ALLOW_THREADS;
    text = PyUnicode_DecodeUTF8(buf, (Py_ssize_t)len, NULL); /* a suffix may be any text */
done:
    PyMem_Free(buf);
    Py_XDECREF(b);
    Py_XDECREF(in);
    Py_XDECREF(lab);
    return text;
}

static PyMethodDef methods[] = {
    {"set_tables", set_tables, METH_VARARGS, "Set the tables of powers of five (floattext.py makes them)."},
    {"reprs", reprs, METH_O, "repr() of each float64, one per line."},
    {"box_rows", box_rows, METH_VARARGS, "The paving's rows as CSV or JSON text."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_floattext", NULL, -1, methods};

PyMODINIT_FUNC PyInit__floattext(void) {
    import_array();
    return PyModule_Create(&module);
}
