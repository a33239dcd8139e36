/* The per-triple evaluation of the kernel (_kernel.c includes it twice).
 *
 * First as it is: numpy's NaN-propagating minimum and maximum. Then with KERNEL_EVAL_FAST
 * defined and every function renamed with a _fast suffix: plain minimum and maximum, the
 * same code otherwise. The two give the same numbers wherever no NaN appears; a NaN can only
 * appear through an invalid operation (inf - inf, 0 * inf, ...: the inputs are finite, and the
 * NaN constants here never reach a minimum or maximum), which raises FE_INVALID. So the
 * kernel runs each chunk of triples fast, and again exactly where the flag was raised
 * (eval_checked in _kernel.c).
 */
#ifndef KERNEL_EVAL_FAST
/* numpy's minimum / maximum: a NaN in either argument propagates. */
static inline double npmin(double a, double b) { return (a < b || a != a) ? a : b; }
static inline double npmax(double a, double b) { return (a > b || a != a) ? a : b; }
#else
/* Where no NaN is ever made (no invalid operation: the caller checks), numpy's minimum and
 * maximum are the plain ones: one instruction each, without the test for NaN. */
static inline double npmin(double a, double b) { return a < b ? a : b; }
static inline double npmax(double a, double b) { return a > b ? a : b; }
#endif
static inline double clip(double a, double lo, double hi) { return npmin(npmax(a, lo), hi); }

/* The outward step |a| 2^-51 + 1e-300 of interval._down and _up. From |a| >= 2^-892 on, 1e-300 is
 * below half an ulp of |a| 2^-51 (>= 2^-943) and the sum rounds to |a| 2^-51 itself: the same
 * number without the addition, which every bound would otherwise wait for. */
#ifndef OUTWARD_STEP /* the same function for both inclusions */
#define OUTWARD_STEP
static inline double outward_step(double a) {
    double step = fabs(a);
    if (__builtin_expect(step >= 0x1p-892, 1)) return step * REL;
    step *= REL;
    return step + TINY;
}
#endif

static inline double dn(double a) {
    double step = outward_step(a);
    if (a == INFINITY) return DBL_MAX;
    return a - step;
}

static inline double up(double a) {
    double step = outward_step(a);
    if (a == -INFINITY) return -DBL_MAX;
    return a + step;
}

/* nextafter(a, -inf) and nextafter(a, +inf), the same numbers without the libm call: one step of
 * the bit pattern (IEEE doubles are ordered as sign and magnitude). */
static inline double next_down(double a) {
    if (a != a || a == -INFINITY) return a;
    if (a == 0) return -4.9406564584124654e-324; /* the least subnormal, either zero */
    uint64_t u;
    memcpy(&u, &a, sizeof u);
    u = a > 0 ? u - 1 : u + 1;
    memcpy(&a, &u, sizeof u);
    return a;
}
static inline double next_up(double a) { return -next_down(-a); }

static inline iv_t mk(double lo, double hi) {
    iv_t r = {lo, hi};
    return r;
}
static inline iv_t pt(double a) { return mk(a, a); }
static inline iv_t add(iv_t a, iv_t b) { return mk(dn(a.lo + b.lo), up(a.hi + b.hi)); }
static inline iv_t sub(iv_t a, iv_t b) { return mk(dn(a.lo - b.hi), up(a.hi - b.lo)); }
static inline iv_t neg(iv_t a) { return mk(-a.hi, -a.lo); }
static inline double mid(iv_t a) { return 0.5 * (a.lo + a.hi); }

static inline iv_t mul(iv_t a, iv_t b) {
    double p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
    double lo = npmin(npmin(p1, p2), npmin(p3, p4));
    double hi = npmax(npmax(p1, p2), npmax(p3, p4));
    return mk(dn(lo), up(hi));
}

static inline iv_t scale(iv_t a, double k) {
    double p = a.lo * k, q = a.hi * k;
    return mk(dn(npmin(p, q)), up(npmax(p, q)));
}

static inline iv_t inter(iv_t a, iv_t b) { return mk(npmax(a.lo, b.lo), npmin(a.hi, b.hi)); }

static inline iv_t sqr(iv_t a) {
    double lo2 = a.lo * a.lo, hi2 = a.hi * a.hi;
    int straddles = (a.lo <= 0) && (a.hi >= 0);
    double lo = straddles ? 0.0 : dn(npmin(lo2, hi2));
    double hi = up(npmax(lo2, hi2));
    return mk(npmax(lo, 0.0), hi);
}

static inline iv_t isqrt(iv_t a) {
    double lo = sqrt(npmax(a.lo, 0.0));
    double hi = sqrt(npmax(a.hi, 0.0));
    return mk(npmax(dn(lo), 0.0), up(hi));
}


static inline double np_unary(loop_t f, void *data, double x) {
    double y;
    char *args[2] = {(char *)&x, (char *)&y};
    npy_intp n = 1, steps[2] = {sizeof(double), sizeof(double)};
    f(args, &n, steps, data);
    return y;
}
static inline double np_atan(double x) { return L_ATAN ? np_unary(L_ATAN, D_ATAN, x) : atan(x); }
static inline double np_atan2(double y, double x) {
    if (!L_ATAN2) return atan2(y, x);
    double r;
    char *args[3] = {(char *)&y, (char *)&x, (char *)&r};
    npy_intp n = 1, steps[3] = {sizeof(double), sizeof(double), sizeof(double)};
    L_ATAN2(args, &n, steps, D_ATAN2);
    return r;
}

static inline iv_t iatan(iv_t a) { return mk(np_atan(a.lo) - TRIG_SLACK, np_atan(a.hi) + TRIG_SLACK); }

static inline iv_t divide_positive(iv_t a, iv_t b) {
    int pos = b.lo > 0;
    double sl = pos ? b.lo : 1.0, sh = pos ? b.hi : 1.0;
    double q0 = a.lo / sl, q1 = a.lo / sh, q2 = a.hi / sl, q3 = a.hi / sh;
    double lo = npmin(npmin(q0, q1), npmin(q2, q3));
    double hi = npmax(npmax(q0, q1), npmax(q2, q3));
    return mk(pos ? dn(lo) : -INFINITY, pos ? up(hi) : INFINITY);
}

/* Python's / numpy's float modulo: the result has the sign of the divisor. */
static inline double npmod(double a, double b) {
    double m = fmod(a, b);
    if (m != 0 && ((b < 0) != (m < 0))) m += b;
    return m;
}

/* npmod(k, 4) for an integer-valued k: k - 4 floor(k / 4) is exact (a power-of-two divisor). */
static inline double mod4(double k) {
    double m = k - 4.0 * floor(k * 0.25);
    return m == 0 ? 0.0 : m;
}

/* mod4 as an int, by integer arithmetic where k fits one (the same value: k is integer-valued,
 * and two's complement & 3 is the residue modulo 4 of negative numbers too). */
static inline int mod4_int(double k) {
    if (fabs(k) < 9.0e18) return (int)((long long)k & 3);
    return (int)mod4(k);
}

static inline int contains_shifted(iv_t a, double phase) {
    double q_lo = (a.lo - phase) / TWO_PI;
    double q_hi = (a.hi - phase) / TWO_PI;
    double k_lo = ceil(q_lo - (EXTREMUM_SLACK + TURN_REL * fabs(q_lo)));
    double k_hi = floor(q_hi + (EXTREMUM_SLACK + TURN_REL * fabs(q_hi)));
    return k_lo <= k_hi;
}

static inline int is_full(iv_t a) {
    return !((a.hi - a.lo) < TWO_PI) || !isfinite(a.lo) || !isfinite(a.hi);
}

/* interval._trig: sin (is_sin) or cos of any interval. */
static inline iv_t trig(iv_t a, int is_sin) {
    double v1 = is_sin ? sin(a.lo) : cos(a.lo), v2 = is_sin ? sin(a.hi) : cos(a.hi);
    double pmax = is_sin ? 0.5 * PI : 0.0, pmin = is_sin ? -0.5 * PI : PI;
    double lo = npmin(v1, v2) - TRIG_SLACK, hi = npmax(v1, v2) + TRIG_SLACK;
    int full = is_full(a);
    if (full || contains_shifted(a, pmax)) hi = 1.0;
    if (full || contains_shifted(a, pmin)) lo = -1.0;
    return mk(clip(lo, -1.0, 1.0), clip(hi, -1.0, 1.0));
}

/* trig() of the point interval [a, a], cos and sin at once (one sincos call, the same values). */
static inline void trig_point(double a, iv_t *c, iv_t *s) {
    double sv, cv;
    sincos(a, &sv, &cv);
    iv_t p = pt(a);
    int full = is_full(p);
    double lo = cv - TRIG_SLACK, hi = cv + TRIG_SLACK;
    if (full || contains_shifted(p, 0.0)) hi = 1.0;
    if (full || contains_shifted(p, PI)) lo = -1.0;
    *c = mk(clip(lo, -1.0, 1.0), clip(hi, -1.0, 1.0));
    lo = sv - TRIG_SLACK;
    hi = sv + TRIG_SLACK;
    if (full || contains_shifted(p, 0.5 * PI)) hi = 1.0;
    if (full || contains_shifted(p, -0.5 * PI)) lo = -1.0;
    *s = mk(clip(lo, -1.0, 1.0), clip(hi, -1.0, 1.0));
}


/* interval.cos_sin: both enclosures from the multiples of pi/2 inside the interval. `keep` (optional)
 * receives the ends' sines and cosines; `known` (optional) gives those of an end already computed
 * (sincos of the same number is the same number: the results do not change). */
static inline void cos_sin_ends(iv_t a, iv_t *c, iv_t *s, ends_t *keep, const ends_t *known) {
    int full = is_full(a);
    double quarter = 0.5 * PI;
    double q_lo = a.lo / quarter, q_hi = a.hi / quarter;
    double k_lo = ceil(q_lo - (EXTREMUM_SLACK + TURN_REL * fabs(q_lo)));
    double k_hi = floor(q_hi + (EXTREMUM_SLACK + TURN_REL * fabs(q_hi)));
    double count = full ? 4.0 : clip(k_hi - k_lo + 1, 0.0, 4.0);
    /* Whether the multiple of pi/2 of phase p (mod 4) is among the count from k_lo on: mod4(p - first)
     * of small integers, in integers. */
    int first = full ? 0 : mod4_int(k_lo);
#define HAS(phase) (((phase) - first) & 3) < count
    int c_top = HAS(0), s_top = HAS(1), c_bot = HAS(2), s_bot = HAS(3);
#undef HAS
    /* The end values only matter where an extremum does not decide the bound. */
    double c1 = 0, c2 = 0, s1 = 0, s2 = 0;
    int ends = !(c_top && c_bot) || !(s_top && s_bot);
    if (ends) {
        if (known && known->have && known->lo == a.lo) {
            s1 = known->s1;
            c1 = known->c1;
        } else {
            sincos_kept(a.lo, &s1, &c1);
        }
        if (known && known->have && known->hi == a.hi) {
            s2 = known->s2;
            c2 = known->c2;
        } else {
            sincos_kept(a.hi, &s2, &c2);
        }
    }
    if (keep) {
        ends_t e = {a.lo, a.hi, s1, c1, s2, c2, ends};
        *keep = e;
    }
    double lo, hi;
    lo = c_bot ? -1.0 : npmin(c1, c2) - TRIG_SLACK;
    hi = c_top ? 1.0 : npmax(c1, c2) + TRIG_SLACK;
    *c = mk(clip(lo, -1.0, 1.0), clip(hi, -1.0, 1.0));
    lo = s_bot ? -1.0 : npmin(s1, s2) - TRIG_SLACK;
    hi = s_top ? 1.0 : npmax(s1, s2) + TRIG_SLACK;
    *s = mk(clip(lo, -1.0, 1.0), clip(hi, -1.0, 1.0));
}

static inline void cos_sin(iv_t a, iv_t *c, iv_t *s) { cos_sin_ends(a, c, s, NULL, NULL); }

static inline iv_t reduce_angle(iv_t a) {
    double k = nearbyint((mid(a) - 0.0) / TWO_PI);
    return sub(a, mul(pt(k), mk(TWO_PI_LO, TWO_PI_HI)));
}

/* ---- sector.py ---- */


/* sector.mount_offset for one triple; 0 when the sensor sits at the robot's origin. */
static inline int mount_offset(iv_t theta, const double *beam, iv_t *ox, iv_t *oy) {
    double r = beam[B_MOUNT_R];
    if (r == 0.0) return 0;
    iv_t cw, sw;
    cos_sin(add(theta, pt(beam[B_MOUNT_PHI])), &cw, &sw);
    *ox = scale(cw, r);
    *oy = scale(sw, r);
    return 1;
}

static inline void triple_frame(const double *box, const double *beam, const double *fac, frame_t *fr) {
    iv_t x = mk(box[0], box[1]), y = mk(box[2], box[3]), theta = mk(box[4], box[5]);
    iv_t ct = mk(fac[F_COS_LO], fac[F_COS_HI]), st = mk(fac[F_SIN_LO], fac[F_SIN_HI]);
    iv_t tx = x, ty = y, ox, oy;
    if (mount_offset(theta, beam, &ox, &oy)) {
        tx = add(x, ox);
        ty = add(y, oy);
    }
    iv_t dx = sub(tx, pt(fac[F_AX])), dy = sub(ty, pt(fac[F_AY]));
    iv_t u = add(mul(dx, ct), mul(dy, st));
    iv_t v = sub(mul(dy, ct), mul(dx, st));
    fr->f[T_U] = u;
    fr->f[T_V] = v;
    fr->f[T_THETA] = theta;
    fr->f[T_TX] = tx;
    fr->f[T_TY] = ty;
}

/* The beam directions of the frame: apart from the rest, since a facet seen from behind needs none.
 * ends: the sines and cosines of psi's ends, for the contraction's narrower directions. */
static inline void frame_directions(const double *beam, const double *fac, frame_t *fr, ends_t *ends) {
    double g = beam[B_GAMMA];
    iv_t psi = add(sub(add(fr->f[T_THETA], pt(beam[B_ALPHA])), pt(fac[F_ANGLE])), mk(-g, g));
    fr->f[T_PSI] = psi;
    cos_sin_ends(psi, &fr->f[T_COS], &fr->f[T_SIN], ends, NULL);
}

/* sector.never_radius for one triple: 1 when no pose's sector meets the facet; radii in *rho_c. */
static inline int never_radius(const frame_t *fr, iv_t rho, double length, int two, iv_t *rho_c) {
    iv_t v = fr->f[T_V], s = fr->f[T_SIN];
    int out = !two && (v.hi < -ETA);
    if (two && v.hi < 0) {
        v = mk(-v.hi, -v.lo);
        s = mk(-s.hi, -s.lo);
    }
    iv_t on_line = add(v, mul(rho, s));
    out |= (on_line.lo > ETA) || (on_line.hi < -ETA);
    double s1 = npmax(-s.hi, 0.0), s2 = -s.lo;
    double v_lo = npmax(v.lo, 0.0) - ETA, v_hi = v.hi + ETA;
    double hit_lo = s2 > 0 ? next_down(npmax(v_lo, 0.0) / s2) : 0.0;
    double hit_hi = s1 > 0 ? next_up(v_hi / s1) : INFINITY;
    hit_lo = isfinite(hit_lo) ? npmax(hit_lo, 0.0) : 0.0;
    int usable = two ? (v.lo >= -ETA) : (v.hi >= -ETA);
    iv_t rc = usable ? mk(npmax(rho.lo, hit_lo), npmin(rho.hi, hit_hi)) : rho;
    out |= usable && (rc.lo > rc.hi);
    rc.lo = npmin(rc.lo, rc.hi);
    iv_t absc = add(fr->f[T_U], mul(rc, fr->f[T_COS]));
    out |= (absc.hi < -ETA) || (absc.lo > length + ETA);
    *rho_c = rc;
    return out;
}


static inline wit_t witness_base(const double *box, const double *beam, const double *fac) {
    double xm = 0.5 * (box[0] + box[1]), ym = 0.5 * (box[2] + box[3]), tm = 0.5 * (box[4] + box[5]);
    double r = beam[B_MOUNT_R], phm = beam[B_MOUNT_PHI];
    /* r * cos(...) is a zero at the origin (its sign is lost in dx below). */
    double tx = r == 0.0 ? xm : xm + r * cos(tm + phm);
    double ty = r == 0.0 ? ym : ym + r * sin(tm + phm);
    double ca = fac[F_COS], sa = fac[F_SIN]; /* libm's cos and sin of the facet's angle */
    double dx = tx - fac[F_AX], dy = ty - fac[F_AY];
    wit_t w = {dx * ca + dy * sa, dy * ca - dx * sa, tm, 0.0, 0.0};
    /* witness_point's direction with frac = 0, written the same way: the same number (-0.0 too) */
    sincos_kept(tm + beam[B_ALPHA] - fac[F_ANGLE] + 0.0 * beam[B_GAMMA], &w.sp0, &w.cp0);
    return w;
}

/* Witness k (0: central beam, 1 and 3: the line at mid range, 2 and 4: half-way beams), in [0, 1]. */
static inline double witness_point(const wit_t *W, const double *beam, const double *fac, iv_t rho, int k) {
    double length = fac[F_LEN], w;
    if (k == 1 || k == 3) {
        double d = mid(rho);
        double chord2 = d * d - W->v0 * W->v0;
        /* NaN where the line misses the circle, as sqrt gives it, but without an invalid
         * operation (the kernel's fast pass takes one as a NaN made: see eval_checked) */
        double half_chord = chord2 >= 0 ? sqrt(chord2) : NAN;
        w = (W->u0 + (k == 1 ? -half_chord : half_chord)) / length;
    } else {
        double sp = W->sp0, cp = W->cp0;
        if (k != 0) {
            double frac = k == 2 ? -0.5 : 0.5;
            sincos_kept(W->tm + beam[B_ALPHA] - fac[F_ANGLE] + frac * beam[B_GAMMA], &sp, &cp);
        }
        double hit = sp < -1e-12 ? -W->v0 / sp : NAN;
        w = (W->u0 + hit * cp) / length;
    }
    return isfinite(w) ? clip(w, 0.0, 1.0) : 0.5;
}

/* sector.ray_directions for one triple (possibly empty: lo > hi), in two halves around the
 * arccos and arcsin calls, so that these run over many triples at once (numpy's loops are
 * far cheaper per element over an array). ray_args: the cosine bounds c and the sine m. */
static inline void ray_args(const frame_t *fr, double length, iv_t rho, double *c_lo, double *c_hi,
                            double *m) {
    iv_t u = fr->f[T_U], v = fr->f[T_V];
    iv_t reach = sub(mk(-ETA, length + ETA), u);
    iv_t c = divide_positive(reach, rho);
    *c_lo = c.lo;
    *c_hi = c.hi;
    double mm = rho.hi > 0 ? npmax(v.lo, 0.0) / rho.hi : 0.0;
    *m = clip(mm * (1 - TURN_REL), 0.0, 1.0);
}

/* The rest of ray_directions, from acos(clip(c, -1, 1)) and asin(m). */
static inline iv_t ray_finish(const frame_t *fr, iv_t rho, double c_lo, double c_hi, double acos_lo,
                              double acos_hi, double asin_m) {
    int empty = (c_lo > 1.0) || (c_hi < -1.0);
    int whole = rho.lo < 1e-6;
    double eps = 4 * ETA / (whole ? 1.0 : rho.lo) + ANGLE_SLACK;
    double p_lo = -acos_lo - eps;
    double p_hi = -acos_hi + eps;
    double a = asin_m - ANGLE_SLACK;
    p_lo = npmax(p_lo, -PI + a - eps);
    p_hi = npmin(p_hi, -a + eps);
    empty |= p_lo > p_hi;
    iv_t psi = fr->f[T_PSI];
    double k_lo = ceil((psi.lo - p_hi) / TWO_PI - 1e-9);
    double k_hi = floor((psi.hi - p_lo) / TWO_PI + 1e-9);
    empty |= k_lo > k_hi;
    double h_lo = npmax(psi.lo, p_lo + k_lo * TWO_PI - ANGLE_SLACK);
    double h_hi = npmin(psi.hi, p_hi + k_hi * TWO_PI + ANGLE_SLACK);
    empty |= h_lo > h_hi;
    if (whole) return psi;
    return empty ? mk(INFINITY, -INFINITY) : mk(h_lo, h_hi);
}

/* sector.contract_theta from the ray directions. */
static inline iv_t contract_theta(const frame_t *fr, const double *beam, const double *fac, iv_t h) {
    int empty = h.lo > h.hi;
    double g = beam[B_GAMMA];
    iv_t shift = sub(pt(fac[F_ANGLE]), pt(beam[B_ALPHA]));
    iv_t theta = add(add(empty ? mk(0.0, 0.0) : h, shift), mk(-g, g));
    theta = inter(theta, fr->f[T_THETA]);
    return empty ? mk(INFINITY, -INFINITY) : theta;
}

/* sector.contract_xy, with the frame's directions already narrowed to the rays. */
static inline void contract_xy(const frame_t *fr, const double *beam, const double *fac, iv_t rho, iv_t *x,
                               iv_t *y) {
    iv_t eta = mk(-ETA, ETA);
    iv_t v_need = inter(mul(rho, neg(fr->f[T_SIN])), mk(0.0, INFINITY));
    iv_t v_new = inter(fr->f[T_V], add(v_need, eta));
    iv_t u_need = sub(mk(0.0, fac[F_LEN]), mul(rho, fr->f[T_COS]));
    iv_t u_new = inter(fr->f[T_U], add(u_need, eta));
    int empty = (v_new.lo > v_new.hi) || (u_new.lo > u_new.hi);
    if (empty) {
        *x = *y = mk(INFINITY, -INFINITY);
        return;
    }
    iv_t ct = mk(fac[F_COS_LO], fac[F_COS_HI]), st = mk(fac[F_SIN_LO], fac[F_SIN_HI]);
    iv_t tx = add(sub(mul(u_new, ct), mul(v_new, st)), pt(fac[F_AX]));
    iv_t ty = add(add(mul(u_new, st), mul(v_new, ct)), pt(fac[F_AY]));
    tx = inter(tx, fr->f[T_TX]);
    ty = inter(ty, fr->f[T_TY]);
    iv_t ox, oy;
    if (mount_offset(fr->f[T_THETA], beam, &ox, &oy)) {
        tx = sub(tx, ox);
        ty = sub(ty, oy);
    }
    *x = tx;
    *y = ty;
}

/* ---- one triple, end to end ---- */



/* Whether a witness of a provable triple can pass both of always()'s first checks (prove_rounds):
 * its distance from the sensor box inside rho_in, and in_cone_possible, its bearing from the box's
 * centre c within reach of the beam's axis at mid heading. Every witness lies on the facet, and both
 * checks hold at c (a point of the box, hence of the distance's enclosure): a witness that passes
 * lies on the part of the facet inside the wedge of half angle reach about the axis from c, at a
 * distance from c in rho_in. 0 when no point of the facet is both: none of the witnesses could prove
 * the triple, so they are skipped and the decisions do not change; else the part of the facet in
 * the wedge is [p->t0, p->t1], and a witness elsewhere is skipped alike. The wedge is widened (tan(R) <=
 * R / (1 - R^2 / 2), R one nanoradian past the reach) and every bound by 1e-9 m and 1e-9 of the
 * lengths, far above the roundings here (1e-15 relative). */
static inline int witnesses_possible(pending_t *p, const double *beam, const double *fac) {
    p->t0 = 0.0;
    p->t1 = 1.0;
    iv_t tx = p->fr.f[T_TX], ty = p->fr.f[T_TY], theta = p->fr.f[T_THETA];
    double half = 0.5 * (theta.hi - theta.lo);
    double R = beam[B_GAMMA] - half + 2e-9;
    if (!(R < 1.0)) return 1; /* a wide wedge (or NaN): no test */
    if (R < 0) return 0;      /* in_cone_possible never holds */
    double T = R / (1 - 0.5 * R * R);
    double L = fac[F_LEN], ca = fac[F_COS], sa = fac[F_SIN], cw = p->W.cp0, sw = p->W.sp0;
    double dx = mid(tx) - fac[F_AX], dy = mid(ty) - fac[F_AY];
    double u = dx * ca + dy * sa, v = dy * ca - dx * sa; /* c in the facet's frame */
    double size = fabs(u) + fabs(v) + L + 1.0, slack = 1e-9 * size;
    /* e(t) = (t L - u, -v) from c to the facet's point t; f+ = a T - b, f- = a T + b with a, b the
     * components of e along and across the axis: e is in the wedge where both are >= 0. */
    double a0 = -u * cw - v * sw, b0 = -v * cw + u * sw, da = L * cw, db = -L * sw;
    double t0 = 0.0, t1 = 1.0;
    for (int side = -1; side <= 1; side += 2) {
        double f0 = a0 * T - side * b0, df = da * T - side * db; /* f(t) = f0 + t df >= -slack */
        if (!(f0 == f0 && df == df)) return 1;
        if (df == 0) {
            if (f0 < -slack) return 0;
            continue;
        }
        double at = (-slack - f0) / df;
        if (df > 0) t0 = npmax(t0, at - 1e-9);
        else t1 = npmin(t1, at + 1e-9);
    }
    if (t0 > t1) return 0;
    p->t0 = t0;
    p->t1 = t1;
    /* Every point of the box within h of c: a witness's distances from the box reach h past
     * its distance from c on both sides. */
    double h = 0.5 * npmin(tx.hi - tx.lo, ty.hi - ty.lo);
    double lo = p->prho.lo + 2 * ETA + h, hi = p->prho.hi - 2 * ETA - h;
    double tc = clip(u / L, t0, t1);
    double en = tc * L - u, e0 = t0 * L - u, e1 = t1 * L - u;
    double near = sqrt(en * en + v * v), far = sqrt(npmax(e0 * e0, e1 * e1) + v * v);
    if (near > hi + slack || far < lo - slack) return 0;
    return 1;
}

/* First pass: frame, never, always; the arguments of the ray directions' arccos and arcsin. */
static void eval_first(const job_t *J, npy_intp t, pending_t *P, double *args, directions_t *D) {
    const double *box = J->boxes + 6 * J->b[t];
    const double *beam = J->beams + B_COLS * J->i[t];
    const double *fac = J->facets + F_COLS * J->j[t];
    int two = J->k[t] == 1;
    double *enc = J->enc + 6 * t;
    frame_t *fr = &P->fr;
    P->contract = 0;
    P->prove = 0;
    P->rho_c = mk(NAN, NAN);
    triple_frame(box, beam, fac, fr);
    for (int d = 0; d < 3; d++) {
        enc[2 * d] = INFINITY;
        enc[2 * d + 1] = -INFINITY;
    }
    /* never_radius's first test: an echo facet seen wholly from behind. */
    if (!two && fr->f[T_V].hi < -ETA && !J->detail) {
        J->out[t] = 1;
        J->proven[t] = 0;
        return;
    }
    uint64_t th_lo, th_hi;
    memcpy(&th_lo, &box[4], sizeof th_lo);
    memcpy(&th_hi, &box[5], sizeof th_hi);
    if (D->from && D->beam == J->i[t] && D->facet == J->j[t] && D->theta_lo == th_lo && D->theta_hi == th_hi) {
        const pending_t *q = D->from;
        fr->f[T_PSI] = q->fr.f[T_PSI];
        fr->f[T_COS] = q->fr.f[T_COS];
        fr->f[T_SIN] = q->fr.f[T_SIN];
        P->ends = q->ends;
    } else {
        frame_directions(beam, fac, fr, &P->ends);
        D->from = P;
        D->beam = J->i[t];
        D->facet = J->j[t];
        D->theta_lo = th_lo;
        D->theta_hi = th_hi;
    }
    iv_t rho = two ? mk(0.0, beam[B_FREE_HI]) : mk(beam[B_RHO_LO], beam[B_RHO_HI]);
    iv_t rho_c;
    int out = never_radius(fr, rho, fac[F_LEN], two, &rho_c);
    P->rho_c = rho_c;
    if (!out && J->inside_test && (box[5] - box[4]) < 2 * beam[B_GAMMA] && (two || fr->f[T_V].lo >= ETA)) {
        /* always(), in rounds over the chunk (prove_rounds). A blocking witness must lie
         * strictly nearer than the free radius. */
        P->prove = 1;
        P->prho = two ? mk(2e-9, rho.hi) : rho;
        P->W = witness_base(box, beam, fac);
        P->prove = witnesses_possible(P, beam, fac);
    }
    J->out[t] = (uint8_t)out;
    J->proven[t] = 0;
    if (!out && J->contract && !two) {
        P->contract = 1;
        ray_args(fr, fac[F_LEN], rho_c, &args[0], &args[1], &args[2]);
    }
}

/* Second pass: the heading and position contractions, from the ray directions. */
static void eval_second(const job_t *J, npy_intp t, pending_t *P, const double *args, const double *acs,
                        const double *as) {
    const double *beam = J->beams + B_COLS * J->i[t];
    const double *fac = J->facets + F_COLS * J->j[t];
    double *enc = J->enc + 6 * t;
    frame_t *fr = &P->fr;
    iv_t rays = mk(NAN, NAN);
    if (P->contract) {
        rays = ray_finish(fr, P->rho_c, args[0], args[1], acs[0], acs[1], as[0]);
        iv_t ct = contract_theta(fr, beam, fac, rays);
        frame_t sub_fr = *fr;
        /* The rays narrow the directions, often at one end or none: an unchanged end keeps its
         * sine and cosine, unchanged directions their enclosures (the same numbers either way). */
        if (rays.lo <= rays.hi && !(rays.lo == fr->f[T_PSI].lo && rays.hi == fr->f[T_PSI].hi)) {
            sub_fr.f[T_PSI] = rays;
            cos_sin_ends(rays, &sub_fr.f[T_COS], &sub_fr.f[T_SIN], NULL, &P->ends);
        }
        iv_t cx, cy;
        contract_xy(&sub_fr, beam, fac, P->rho_c, &cx, &cy);
        enc[0] = cx.lo;
        enc[1] = cx.hi;
        enc[2] = cy.lo;
        enc[3] = cy.hi;
        enc[4] = ct.lo;
        enc[5] = ct.hi;
    }
    if (J->detail) {
        double *d = J->detail + (2 * T_FIELDS + 4) * t;
        for (int f = 0; f < T_FIELDS; f++) {
            d[2 * f] = fr->f[f].lo;
            d[2 * f + 1] = fr->f[f].hi;
        }
        d[2 * T_FIELDS] = P->rho_c.lo;
        d[2 * T_FIELDS + 1] = P->rho_c.hi;
        d[2 * T_FIELDS + 2] = rays.lo;
        d[2 * T_FIELDS + 3] = rays.hi;
    }
}

/* out[q] = f(in[q]) over packed arrays, by numpy's loop (one call) or libm. */
static void apply_loop(loop_t f, void *data, double (*fallback)(double), const double *in, double *out,
                       npy_intp n) {
    if (n == 0) return;
    if (f) {
        char *argv[2] = {(char *)in, (char *)out};
        npy_intp steps[2] = {sizeof(double), sizeof(double)};
        f(argv, &n, steps, data);
    } else {
        for (npy_intp q = 0; q < n; q++) out[q] = fallback(in[q]);
    }
}


/* out[q] = f(y[q], x[q]) by numpy's loop, or `fallback`. */
static void apply_binary(loop_t f, void *data, double (*fallback)(double, double), const double *y,
                         const double *x, double *out, npy_intp n) {
    if (n == 0) return;
    if (f) {
        char *argv[3] = {(char *)y, (char *)x, (char *)out};
        npy_intp steps[3] = {sizeof(double), sizeof(double), sizeof(double)};
        f(argv, &n, steps, data);
    } else {
        for (npy_intp q = 0; q < n; q++) out[q] = fallback(y[q], x[q]);
    }
}



/* Whether the cone test at the end of prove_rounds can pass for a witness at bearing phi0 from the
 * sensor box's centre. That test needs the interval rel = phi0 + offset - theta - alpha, reduced to
 * a turn, inside [-gamma + slack, gamma - slack]; rel holds phi0 - theta - alpha for every theta of
 * the box (offset holds 0: its TRIG_SLACK is far wider than the rounding of the across component at
 * the centre), an interval of half width h about r. So the test fails when |r| + h > gamma: such a
 * witness is skipped, with its sincos and two arctangents, and the decisions stay the reference's.
 * The margin of 1e-9 is above every rounding here by six orders. */
static inline int in_cone_possible(double phi0, const pending_t *p, const double *beam) {
    iv_t theta = p->fr.f[T_THETA];
    double half = 0.5 * (theta.hi - theta.lo);
    double r = phi0 - 0.5 * (theta.lo + theta.hi) - beam[B_ALPHA];
    r -= nearbyint(r / TWO_PI) * TWO_PI;
    double reach = beam[B_GAMMA] - half + 1e-9;
    return fabs(r) <= reach;
}

/* 0 when the test below of the distances from the sensor box (tx, ty) to the point (px, py) must
 * fail: the interval distances hold the exact ones, so they fail when the farthest corner lies past
 * rho.hi or the nearest point short of rho.lo. Those are decided here on squares, without the
 * interval operations and square roots, where the margin of 1e-10 (far above the few ulps of these
 * sums) leaves no doubt; anything else goes to the test (1). The same decisions, sooner. */
static inline int witness_in_reach(double px, double py, iv_t tx, iv_t ty, iv_t rho) {
    /* Radii below 1e-100 would square into the subnormals, where a few ulps are no longer tiny. */
    if (!(rho.hi >= 1e-100)) return 1;
    double fx = npmax(fabs(px - tx.lo), fabs(px - tx.hi)), fy = npmax(fabs(py - ty.lo), fabs(py - ty.hi));
    if (fx * fx + fy * fy > rho.hi * rho.hi * (1 + 1e-10)) return 0;
    if (rho.lo >= 1e-100) {
        double nx = npmax(npmax(tx.lo - px, px - tx.hi), 0.0), ny = npmax(npmax(ty.lo - py, py - ty.hi), 0.0);
        if (nx * nx + ny * ny < rho.lo * rho.lo * (1 - 1e-10)) return 0;
    }
    return 1;
}

/* sector.always for the chunk's triples [c0, c1): always() above, witness by witness over the whole
 * chunk so that arctan2 and arctan run over arrays; the same tests, hence the same decisions. */
static void prove_rounds(const job_t *J, npy_intp c0, npy_intp c1, pending_t *P, witness_t *Wt, double *y,
                         double *x, double *phi, double *q_in, double *q_out) {
    for (int k = 0; k < 5; k++) {
        npy_intp na = 0;
        for (npy_intp t = c0; t < c1; t++) {
            pending_t *p = &P[t - c0];
            if (!p->prove) continue;
            const double *beam = J->beams + B_COLS * J->i[t];
            const double *fac = J->facets + F_COLS * J->j[t];
            iv_t rho_in = mk(p->prho.lo + 2 * ETA, p->prho.hi - 2 * ETA);
            double s = witness_point(&p->W, beam, fac, p->prho, k);
            if (s < p->t0 || s > p->t1) continue; /* outside the wedge: in_cone_possible fails */
            double px = fac[F_AX] + s * (fac[F_BX] - fac[F_AX]), py = fac[F_AY] + s * (fac[F_BY] - fac[F_AY]);
            iv_t tx = p->fr.f[T_TX], ty = p->fr.f[T_TY];
            if (!witness_in_reach(px, py, tx, ty, rho_in)) continue;
            iv_t dx = sub(pt(px), tx), dy = sub(pt(py), ty);
            iv_t dist = isqrt(add(sqr(dx), sqr(dy)));
            if (!((dist.lo >= rho_in.lo) && (dist.hi <= rho_in.hi))) continue;
            witness_t *w = &Wt[na];
            w->t = t;
            w->dx = dx;
            w->dy = dy;
            w->dist_lo = dist.lo;
            y[na] = py - mid(ty);
            x[na] = px - mid(tx);
            na++;
        }
        apply_binary(L_ATAN2, D_ATAN2, atan2, y, x, phi, na);
        npy_intp nb = 0;
        for (npy_intp a = 0; a < na; a++) {
            witness_t *w = &Wt[a];
            if (!in_cone_possible(phi[a], &P[w->t - c0], J->beams + B_COLS * J->i[w->t])) continue;
            iv_t c0_, s0_;
            w->phi0 = phi[a];
            trig_point(phi[a], &c0_, &s0_);
            iv_t along = add(mul(w->dx, c0_), mul(w->dy, s0_));
            if (!(along.lo > 0)) continue;
            iv_t across = sub(mul(w->dy, c0_), mul(w->dx, s0_));
            iv_t ratio = divide_positive(across, along);
            Wt[nb] = *w;
            q_in[2 * nb] = ratio.lo;
            q_in[2 * nb + 1] = ratio.hi;
            nb++;
        }
        apply_loop(L_ATAN, D_ATAN, atan, q_in, q_out, 2 * nb);
        for (npy_intp a = 0; a < nb; a++) {
            witness_t *w = &Wt[a];
            pending_t *p = &P[w->t - c0];
            const double *beam = J->beams + B_COLS * J->i[w->t];
            double gamma = beam[B_GAMMA];
            double ang_slack = 2 * ETA / npmax(w->dist_lo, ETA);
            iv_t offset = mk(q_out[2 * a] - TRIG_SLACK, q_out[2 * a + 1] + TRIG_SLACK);
            iv_t rel = reduce_angle(sub(sub(add(pt(w->phi0), offset), p->fr.f[T_THETA]), pt(beam[B_ALPHA])));
            if ((rel.lo >= -gamma + ang_slack) && (rel.hi <= gamma - ang_slack)) {
                J->proven[w->t] = 1;
                p->prove = 0;
            }
        }
    }
}



/* Triples [t0, t1) in chunks: first pass, arccos and arcsin over the chunk, second pass. */
static void eval_range(const job_t *J, npy_intp t0, npy_intp t1) {
    pending_t P[CHUNK];
    double args[3 * CHUNK], cin[2 * CHUNK], acs[2 * CHUNK], min_[CHUNK], as[CHUNK];
    npy_intp slot[CHUNK];
    witness_t Wt[CHUNK];
    double y[CHUNK], x[CHUNK], phi[CHUNK], q_in[2 * CHUNK], q_out[2 * CHUNK];
    for (npy_intp c0 = t0; c0 < t1; c0 += CHUNK) {
        npy_intp c1 = c0 + CHUNK < t1 ? c0 + CHUNK : t1, used = 0;
        directions_t last = {0};
        for (npy_intp t = c0; t < c1; t++) {
            pending_t *p = &P[t - c0];
            eval_first(J, t, p, &args[3 * (t - c0)], &last);
            if (p->contract) {
                slot[t - c0] = used;
                cin[2 * used] = clip(args[3 * (t - c0)], -1.0, 1.0);
                cin[2 * used + 1] = clip(args[3 * (t - c0) + 1], -1.0, 1.0);
                min_[used] = args[3 * (t - c0) + 2];
                used++;
            }
        }
        if (J->inside_test) prove_rounds(J, c0, c1, P, Wt, y, x, phi, q_in, q_out);
        apply_loop(L_ACOS, D_ACOS, acos, cin, acs, 2 * used);
        apply_loop(L_ASIN, D_ASIN, asin, min_, as, used);
        for (npy_intp t = c0; t < c1; t++) {
            pending_t *p = &P[t - c0];
            if (!p->contract && !J->detail) continue;
            npy_intp q = p->contract ? slot[t - c0] : 0;
            eval_second(J, t, p, &args[3 * (t - c0)], &acs[2 * q], &as[q]);
        }
    }
}
