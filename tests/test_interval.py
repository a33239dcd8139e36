"""The interval kernel against 50-digit arithmetic: enclosure, tightness, outward rounding.

Every operation must return ``[lo, hi]`` containing the exact real image of
its input interval (checked at the endpoints, at interior points and at the
analytic extrema, evaluated with mpmath), and must not be much wider than that
image (so that a kernel answering ``[-inf, inf]`` fails).
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from localizer.geometry import interval as iv
from localizer.geometry.interval import Interval

DPS = 50
# Relative positions of the interior sample points.
FRACTIONS = [mp.mpf(k) / 16 for k in range(1, 16)] + [mp.mpf("1e-9"), 1 - mp.mpf("1e-9")]
# Trig and atan are widened by an absolute slack of 1e-14; allow that plus a few ulps.
TRIG_TOL = 2.5e-14
PROPS = settings(deadline=None, max_examples=300)


def mpf(x: float) -> mp.mpf:
    """The exact value of a float."""
    return mp.mpf(float(x))


def one(lo: float, hi: float) -> Interval:
    return Interval(np.array([lo], dtype=float), np.array([hi], dtype=float))


def interior(lo: float, hi: float) -> list[mp.mpf]:
    """Endpoints and interior points of ``[lo, hi]``, exact."""
    a, b = mpf(lo), mpf(hi)
    return [a, b] + [a + (b - a) * t for t in FRACTIONS]


# Outward rounding may move a bound by a few ulps, and by a tiny absolute step near zero.
ROUNDING_ULPS = 8.0
ROUNDING_ABS = mp.mpf("1e-299")


def ulps(x: mp.mpf, n: float = ROUNDING_ULPS) -> mp.mpf:
    """``n`` float spacings at ``x`` plus the absolute step allowed near zero."""
    return mp.mpf(n) * mpf(np.spacing(abs(float(x)))) + ROUNDING_ABS


def assert_encloses(r: Interval, values: list[mp.mpf], k: int = 0) -> None:
    lo, hi = mpf(np.ravel(r.lo)[k]), mpf(np.ravel(r.hi)[k])
    for v in values:
        assert lo <= v <= hi, f"{mp.nstr(v, 20)} not in [{lo}, {hi}]"


def assert_tight(r: Interval, exact_lo: mp.mpf, exact_hi: mp.mpf, tol: mp.mpf | None = None, k: int = 0):
    """Neither end lies further out than ``tol`` (default: a few ulps) from the exact range."""
    if abs(exact_lo) > 1.7e308 or abs(exact_hi) > 1.7e308:
        return  # overflow: only enclosure is meaningful
    t_lo = ulps(exact_lo) if tol is None else tol
    t_hi = ulps(exact_hi) if tol is None else tol
    assert mpf(r.lo[k]) >= exact_lo - t_lo, (r.lo[k], mp.nstr(exact_lo, 20))
    assert mpf(r.hi[k]) <= exact_hi + t_hi, (r.hi[k], mp.nstr(exact_hi, 20))


# --- strategies -------------------------------------------------------------------------------------

any_float = st.floats(allow_nan=False, allow_infinity=False)
# Magnitudes whose sums (8e307) or products and quotients (1e150) stay finite: overflow is
# tested on its own (test_overflow_keeps_an_enclosure).
sum_float = st.floats(-8e307, 8e307)
product_float = st.floats(-1e150, 1e150)
moderate_float = st.floats(-1e6, 1e6, allow_nan=False)


@st.composite
def intervals(draw: st.DrawFn, values: st.SearchStrategy[float] = any_float) -> tuple[float, float]:
    """Ordered pairs, about one in five degenerate."""
    a = draw(values)
    b = a if draw(st.integers(0, 4)) == 0 else draw(values)
    return (a, b) if a <= b else (b, a)


@st.composite
def angle_intervals(draw: st.DrawFn) -> tuple[float, float]:
    """Angles: anywhere, near multiples of π/2, narrow or wider than a turn, negative too."""
    kind = draw(st.sampled_from(["free", "near_quarter", "wide"]))
    if kind == "near_quarter":
        k = draw(st.integers(-600_000, 600_000))
        lo = k * math.pi / 2 + draw(st.floats(-1e-3, 1e-3))
    else:
        lo = draw(moderate_float)
    width = draw(
        st.one_of(
            st.just(0.0),
            st.floats(0, 1e-9),
            st.floats(0, 2 * math.pi),
            st.floats(2 * math.pi - 1e-6, 2 * math.pi + 1e-6),
            st.floats(0, 50.0),
        )
        if kind != "wide"
        else st.floats(2 * math.pi, 1e5)
    )
    return lo, lo + width


def seeded_intervals(seed: int, n: int, log_mag: tuple[float, float] = (-300, 300)) -> np.ndarray:
    """``(n, 2)`` intervals over many magnitudes, signs and widths (numpy draws)."""
    rng = np.random.default_rng(seed)
    mag = 10.0 ** rng.uniform(*log_mag, n)
    lo = mag * rng.choice([-1.0, 1.0], n)
    rel_width = 10.0 ** rng.uniform(-17, 1, n)
    width = np.where(rng.uniform(size=n) < 0.15, 0.0, np.abs(lo) * rel_width)
    hi = lo + width
    crossing = rng.uniform(size=n) < 0.2  # straddle zero
    lo = np.where(crossing, -np.abs(lo), lo)
    hi = np.where(crossing, np.abs(hi), hi)
    return np.stack([lo, hi], axis=1)


def sin_cos_extrema(lo: float, hi: float, phase: mp.mpf) -> list[mp.mpf]:
    """The points ``phase + kπ`` inside ``[lo, hi]`` (at most a few: callers pass narrow intervals)."""
    a, b = mpf(lo), mpf(hi)
    k0 = int(mp.ceil((a - phase) / mp.pi))
    k1 = int(mp.floor((b - phase) / mp.pi))
    return [phase + k * mp.pi for k in range(k0, min(k1, k0 + 8) + 1)]


def exact_trig_range(fn, lo: float, hi: float, phase: mp.mpf) -> tuple[mp.mpf, mp.mpf]:
    """Exact range of sin/cos over ``[lo, hi]``."""
    a, b = mpf(lo), mpf(hi)
    if b - a >= 2 * mp.pi:
        return mp.mpf(-1), mp.mpf(1)
    vals = [fn(a), fn(b)] + [fn(p) for p in sin_cos_extrema(lo, hi, phase)]
    return min(vals), max(vals)


# --- basic arithmetic -------------------------------------------------------------------------------


@PROPS
@given(intervals(sum_float), intervals(sum_float))
def test_add_sub_enclose_and_are_tight(a: tuple[float, float], b: tuple[float, float]) -> None:
    x, y = one(*a), one(*b)
    with mp.workdps(DPS), np.errstate(over="ignore", invalid="ignore"):
        s, d = x + y, x - y
        pa, pb = interior(*a), interior(*b)
        assert_encloses(s, [u + v for u, v in zip(pa, pb, strict=True)])
        assert_encloses(s, [pa[0] + pb[0], pa[1] + pb[1]])
        assert_encloses(d, [u - v for u, v in zip(pa, reversed(pb), strict=True)])
        assert_encloses(d, [pa[0] - pb[1], pa[1] - pb[0]])
        assert_tight(s, pa[0] + pb[0], pa[1] + pb[1])
        assert_tight(d, pa[0] - pb[1], pa[1] - pb[0])


@PROPS
@given(intervals(product_float), intervals(product_float))
def test_mul_encloses_and_is_tight(a: tuple[float, float], b: tuple[float, float]) -> None:
    x, y = one(*a), one(*b)
    with mp.workdps(DPS), np.errstate(over="ignore", under="ignore", invalid="ignore"):
        p = x * y
        pa, pb = interior(*a), interior(*b)
        corners = [u * v for u in pa[:2] for v in pb[:2]]
        assert_encloses(p, corners + [u * v for u in pa[2:6] for v in pb[2:6]])
        assert_tight(p, min(corners), max(corners))


@PROPS
@given(intervals(product_float), product_float)
def test_scale_encloses_and_is_tight(a: tuple[float, float], k: float) -> None:
    x = one(*a)
    with mp.workdps(DPS), np.errstate(over="ignore", under="ignore", invalid="ignore"):
        r = x.scale(k)
        pa = interior(*a)
        ends = [mpf(k) * pa[0], mpf(k) * pa[1]]
        assert_encloses(r, [mpf(k) * v for v in pa])
        assert_tight(r, min(ends), max(ends))


@PROPS
@given(intervals(product_float))
def test_sqr_encloses_and_is_tight(a: tuple[float, float]) -> None:
    with mp.workdps(DPS), np.errstate(over="ignore", under="ignore", invalid="ignore"):
        r = iv.sqr(one(*a))
        pa = interior(*a)
        assert_encloses(r, [v * v for v in pa])
        exact_lo = mp.mpf(0) if a[0] <= 0 <= a[1] else min(pa[0] ** 2, pa[1] ** 2)
        assert_tight(r, exact_lo, max(pa[0] ** 2, pa[1] ** 2))
        assert r.lo[0] >= 0.0


@PROPS
@given(intervals(st.floats(0, 1.7e308)))
def test_sqrt_encloses_and_is_tight(a: tuple[float, float]) -> None:
    with mp.workdps(DPS):
        r = iv.sqrt(one(*a))
        pa = interior(*a)
        assert_encloses(r, [mp.sqrt(v) for v in pa])
        assert_tight(r, mp.sqrt(pa[0]), mp.sqrt(pa[1]))
        assert r.lo[0] >= 0.0


def test_sqrt_keeps_only_the_non_negative_part() -> None:
    r = iv.sqrt(one(-4.0, 9.0))
    assert r.lo[0] == 0.0
    assert 3.0 <= r.hi[0] <= 3.0 + 1e-14
    with mp.workdps(DPS):
        assert_encloses(iv.sqrt(one(-1.0, 2.0)), [mp.mpf(0), mp.sqrt(2)])


@PROPS
@given(intervals(product_float), intervals(st.floats(1e-150, 1.7e308)))
def test_divide_positive_encloses_and_is_tight(a: tuple[float, float], b: tuple[float, float]) -> None:
    with mp.workdps(DPS), np.errstate(over="ignore", under="ignore", invalid="ignore"):
        r = iv.divide_positive(one(*a), one(*b))
        pa, pb = interior(*a), interior(*b)
        corners = [u / v for u in pa[:2] for v in pb[:2]]
        assert_encloses(r, corners + [u / v for u in pa[2:6] for v in pb[2:6]])
        assert_tight(r, min(corners), max(corners))


@pytest.mark.parametrize("b", [(0.0, 1.0), (-1.0, 2.0), (-3.0, -1.0)])
def test_divide_positive_is_unbounded_when_the_divisor_is_not_positive(b: tuple[float, float]) -> None:
    r = iv.divide_positive(one(1.0, 2.0), one(*b))
    assert r.lo[0] == -np.inf and r.hi[0] == np.inf


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_arithmetic_on_seeded_arrays(seed: int) -> None:
    """Vectorised calls over many magnitudes at once, each element checked exactly."""
    n = 300
    a = seeded_intervals(seed, n, log_mag=(-150, 150))
    b = seeded_intervals(seed + 100, n, log_mag=(-150, 150))
    x, y = Interval(a[:, 0], a[:, 1]), Interval(b[:, 0], b[:, 1])
    abs_a = np.sort(np.abs(a), axis=1)
    den = np.sort(np.abs(b), axis=1) + 1e-150
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        s, d, p = x + y, x - y, x * y
        q = iv.divide_positive(x, Interval(den[:, 0], den[:, 1]))
        sq = iv.sqr(x)
        rt = iv.sqrt(Interval(abs_a[:, 0], abs_a[:, 1]))
    with mp.workdps(DPS):
        for k in range(n):
            a0, a1, b0, b1 = (mpf(v) for v in (*a[k], *b[k]))
            sums = [a0 + b0, a1 + b1]
            diffs = [a0 - b1, a1 - b0]
            prods = [a0 * b0, a0 * b1, a1 * b0, a1 * b1]
            assert_encloses(s, sums, k)
            assert_tight(s, sums[0], sums[1], k=k)
            assert_encloses(d, diffs, k)
            assert_tight(d, diffs[0], diffs[1], k=k)
            assert_encloses(p, prods, k)
            assert_tight(p, min(prods), max(prods), k=k)
            quots = [u / mpf(v) for u in (a0, a1) for v in den[k]]
            assert_encloses(q, quots, k)
            assert_tight(q, min(quots), max(quots), k=k)
            squares = [a0 * a0, a1 * a1]
            sq_lo = mp.mpf(0) if a0 <= 0 <= a1 else min(squares)
            assert_encloses(sq, [sq_lo, max(squares)], k)
            assert_tight(sq, sq_lo, max(squares), k=k)
            roots = [mp.sqrt(mpf(v)) for v in abs_a[k]]
            assert_encloses(rt, roots, k)
            assert_tight(rt, roots[0], roots[1], k=k)


def test_outward_rounding_is_strict() -> None:
    """Results that are not representable are strictly enclosed, never rounded onto."""
    with mp.workdps(DPS):
        s = Interval.point(0.1) + Interval.point(0.2)
        assert mpf(s.lo) < mp.mpf("0.3") < mpf(s.hi)
        assert mpf(s.lo) < mpf(0.1) + mpf(0.2) < mpf(s.hi)
        d = Interval.point(0.3) - Interval.point(0.1)
        assert mpf(d.lo) < mpf(0.3) - mpf(0.1) < mpf(d.hi)
        p = Interval.point(0.1) * Interval.point(3.0)
        assert mpf(p.lo) < mpf(0.1) * 3 < mpf(p.hi)
        r = iv.sqrt(Interval.point(2.0))
        assert mpf(r.lo) < mp.sqrt(2) < mpf(r.hi)
        q = iv.divide_positive(Interval.point(1.0), Interval.point(3.0))
        assert mpf(q.lo) < mp.mpf(1) / 3 < mpf(q.hi)
        # Sums that are exact are still widened, by a few ulps at most.
        e = Interval.point(1.0) + Interval.point(2.0)
        assert e.lo < 3.0 < e.hi
        assert e.hi - e.lo < 1e-14
        # Near zero and for subnormal results too.
        z = Interval.point(1e-310) * Interval.point(1e-10)
        assert mpf(z.lo) < mpf(1e-310) * mpf(1e-10) < mpf(z.hi)
        assert z.hi - z.lo < 1e-290


def test_scalar_operands_and_helpers() -> None:
    x = one(1.0, 2.0)
    for r, exact in (
        (x + 0.1, (1.1, 2.1)),
        (0.1 + x, (1.1, 2.1)),
        (1.0 - x, (-1.0, 0.0)),
        (-x, (-2.0, -1.0)),
    ):
        assert r.lo[0] <= exact[0] and r.hi[0] >= exact[1]
        assert r.hi[0] - r.lo[0] < 1.0 + 1e-14
    a = Interval.around(np.array([1.0]), 0.25)
    assert a.lo[0] < 0.75 + 1e-15 and a.lo[0] <= 0.75 and a.hi[0] >= 1.25
    assert bool(one(2.0, 1.0).is_empty()[0]) and not bool(one(1.0, 1.0).is_empty()[0])
    i = one(0.0, 2.0).intersect(one(1.0, 3.0))
    assert (i.lo[0], i.hi[0]) == (1.0, 2.0)
    h = one(0.0, 1.0).hull(one(3.0, 4.0))
    assert (h.lo[0], h.hi[0]) == (0.0, 4.0)
    assert bool(one(0.0, 1.0).overlaps(one(1.0, 2.0))[0]) and not bool(one(0.0, 1.0).overlaps(one(1.5, 2))[0])
    assert bool(one(1.0, 2.0).within(one(0.0, 2.0))[0]) and not bool(one(1.0, 3.0).within(one(0.0, 2.0))[0])


# --- trigonometry -----------------------------------------------------------------------------------

TRIG = [
    pytest.param(iv.sin, mp.sin, mp.pi / 2, id="sin"),  # extrema at π/2 + kπ
    pytest.param(iv.cos, mp.cos, mp.mpf(0), id="cos"),  # extrema at kπ
    pytest.param(lambda a: iv.cos_sin(a)[1], mp.sin, mp.pi / 2, id="cos_sin-sin"),
    pytest.param(lambda a: iv.cos_sin(a)[0], mp.cos, mp.mpf(0), id="cos_sin-cos"),
]


@pytest.mark.parametrize(("kernel", "exact", "phase"), TRIG)
@PROPS
@given(a=angle_intervals())
def test_sin_cos_enclose_and_are_tight(kernel, exact, phase, a: tuple[float, float]) -> None:
    lo, hi = a
    with mp.workdps(DPS):
        r = kernel(one(lo, hi))
        e_lo, e_hi = exact_trig_range(exact, lo, hi, phase)
        pts = interior(lo, hi) if hi - lo < 7 else interior(lo, lo + 7)  # wide: a whole turn of samples
        if hi - lo < 4:
            pts += sin_cos_extrema(lo, hi, phase)
        assert_encloses(r, [exact(p) for p in pts] + [e_lo, e_hi])
        assert_tight(r, e_lo, e_hi, tol=mp.mpf(TRIG_TOL))
        assert -1.0 <= r.lo[0] <= r.hi[0] <= 1.0


@pytest.mark.parametrize(("kernel", "exact", "phase"), TRIG)
def test_sin_cos_on_seeded_arrays(kernel, exact, phase) -> None:
    """Many intervals in one vectorised call: crossing 0, kπ/2, a full turn, negative."""
    rng = np.random.default_rng(7)
    n = 1500
    k = rng.integers(-40, 40, n)
    lo = np.where(
        rng.uniform(size=n) < 0.5, k * np.pi / 2 + rng.normal(0, 1e-6, n), rng.uniform(-1e4, 1e4, n)
    )
    width = rng.choice([0.0, 1e-12, 1e-3, 0.5, 3.0, 2 * np.pi - 1e-9, 2 * np.pi, 7.0], n) * rng.uniform(
        0.5, 1.0, n
    )
    hi = lo + width
    r = kernel(Interval(lo, hi))
    with mp.workdps(DPS):
        for j in range(n):
            e_lo, e_hi = exact_trig_range(exact, lo[j], hi[j], phase)
            samples = [exact(p) for p in interior(lo[j], min(hi[j], lo[j] + 7))[:6]]
            assert_encloses(r, [*samples, e_lo, e_hi], j)
            assert_tight(r, e_lo, e_hi, tol=mp.mpf(TRIG_TOL), k=j)


@pytest.mark.parametrize(("kernel", "exact", "phase"), TRIG)
@pytest.mark.parametrize("k", [-7, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 8, 1001, -1001])
def test_sin_cos_reach_the_extremum_at_every_quarter_turn(kernel, exact, phase, k: int) -> None:
    """An interval of a few ulps around ``kπ/2`` keeps the exact value there."""
    with mp.workdps(DPS):
        centre = k * mp.pi / 2
        c = float(centre)
        for lo, hi in (
            (c, c),
            (float(np.nextafter(c, -np.inf)), float(np.nextafter(c, np.inf))),
            (c - 1e-9, c),
        ):
            a, b = mpf(lo), mpf(hi)
            pts = [a, b] + ([centre] if a <= centre <= b else [])
            assert_encloses(kernel(one(lo, hi)), [exact(p) for p in pts])


@pytest.mark.parametrize(("kernel", "exact", "phase"), TRIG)
def test_sin_cos_of_wide_or_unbounded_intervals_are_the_full_range(kernel, exact, phase) -> None:
    for lo, hi in ((0.0, 2 * math.pi), (-10.0, 10.0), (-1e300, 1e300), (-np.inf, 0.0), (0.0, np.inf)):
        r = kernel(one(lo, hi))
        assert (r.lo[0], r.hi[0]) == (-1.0, 1.0)


@PROPS
@given(intervals())
def test_atan_encloses_and_is_tight(a: tuple[float, float]) -> None:
    with mp.workdps(DPS):
        r = iv.atan(one(*a))
        pa = interior(*a)
        assert_encloses(r, [mp.atan(v) for v in pa])
        assert_tight(r, mp.atan(pa[0]), mp.atan(pa[1]), tol=mp.mpf(TRIG_TOL))


def test_atan_of_infinite_bounds() -> None:
    r = iv.atan(one(-np.inf, np.inf))
    with mp.workdps(DPS):
        assert mpf(r.lo[0]) <= -mp.pi / 2 and mpf(r.hi[0]) >= mp.pi / 2
        assert r.hi[0] - r.lo[0] < math.pi + 1e-13


# --- angles: 2π and reduction -----------------------------------------------------------------------


def test_two_pi_encloses_two_pi_tightly() -> None:
    t = iv.two_pi()
    with mp.workdps(DPS):
        assert mpf(t.lo) < 2 * mp.pi < mpf(t.hi)
    assert float(t.hi - t.lo) < 1e-14


@st.composite
def reducible(draw: st.DrawFn, max_mag: float) -> tuple[float, float, float]:
    lo = draw(st.floats(-max_mag, max_mag))
    width = draw(st.one_of(st.just(0.0), st.floats(0, 1e-6), st.floats(0, 7.0)))
    centre = draw(st.floats(-10, 10))
    return lo, lo + width, centre


def _check_reduction(lo: float, hi: float, centre: float, tight: bool) -> None:
    a = one(lo, hi)
    r = iv.reduce_angle(a, centre)
    with mp.workdps(DPS + 20):
        # The shift is a whole number of turns; recover it from the two midpoints.
        k = int(mp.nint((mpf(a.mid[0]) - mpf(r.mid[0])) / (2 * mp.pi)))
        assert_encloses(r, [v - 2 * k * mp.pi for v in interior(lo, hi)])
        # "Near centre": within half a turn, up to the rounding of the turn count of a huge angle.
        assert abs(r.mid[0] - centre) <= math.pi * (1 + 1e-9) + 1e-9 + 1e-15 * abs(lo)
        if tight:
            # Each turn removed costs the width of the enclosure of 2π (about 1e-14).
            extra = abs(k) * 2e-14 + 16 * float(np.spacing(abs(r.hi[0]) + abs(r.lo[0]) + 1.0))
            assert r.width[0] <= a.width[0] + extra


@PROPS
@given(reducible(1e6))
def test_reduce_angle_encloses_the_shifted_angles_tightly(t: tuple[float, float, float]) -> None:
    _check_reduction(*t, tight=True)


@settings(deadline=None, max_examples=100)
@given(reducible(1e15))
def test_reduce_angle_encloses_for_huge_angles(t: tuple[float, float, float]) -> None:
    _check_reduction(*t, tight=False)


def test_reduce_angle_vectorised_with_array_centres() -> None:
    rng = np.random.default_rng(3)
    lo = rng.uniform(-1e3, 1e3, 500)
    hi = lo + rng.uniform(0, 4, 500)
    centre = rng.uniform(-4, 4, 500)
    r = iv.reduce_angle(Interval(lo, hi), centre)
    assert np.all(np.abs(r.mid - centre) <= np.pi + 1e-9)
    turns = np.round((0.5 * (lo + hi) - r.mid) / (2 * np.pi))
    with mp.workdps(DPS):
        for j in range(0, 500, 5):
            shift = 2 * int(turns[j]) * mp.pi
            assert_encloses(r, [mpf(lo[j]) - shift, mpf(hi[j]) - shift], j)


@pytest.mark.parametrize(
    ("case", "exact"),
    [
        (lambda: Interval.point(1e308) + Interval.point(1e308), lambda: mpf(1e308) * 2),
        (lambda: Interval.point(-1e308) - Interval.point(1e308), lambda: mpf(-1e308) * 2),
        (lambda: Interval.point(1e200) * Interval.point(1e200), lambda: mpf(1e200) ** 2),
        (lambda: iv.sqr(Interval.point(1e155)), lambda: mpf(1e155) ** 2),
        (lambda: iv.divide_positive(Interval.point(1.0), Interval.point(5e-324)), lambda: 1 / mpf(5e-324)),
    ],
    ids=["add", "sub", "mul", "sqr", "divide"],
)
def test_overflow_keeps_an_enclosure(case, exact) -> None:
    with np.errstate(over="ignore", invalid="ignore"):
        r = case()
    with mp.workdps(DPS):
        assert_encloses(r, [exact()])  # got [inf, inf] (or [-inf, -inf])


# --- known defect at huge angles --------------------------------------------------------------------


def test_sin_keeps_an_interior_maximum_at_huge_angles() -> None:
    lo, hi = 13709852259752.803, 13709852259752.846
    with mp.workdps(DPS + 20):
        k = 2181990756199
        peak = mp.pi / 2 + 2 * k * mp.pi
        assert mpf(lo) < peak < mpf(hi)  # the maximum 1 is inside
    r = iv.sin(one(lo, hi))
    assert r.hi[0] == 1.0
    assert iv.cos_sin(one(lo, hi))[1].hi[0] == 1.0
