"""Interval atan2 and the bearing angle tests against high-precision arithmetic (mpmath)."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from localizer.bearings.atan2 import always_within, atan2, bearing_error, never_within
from localizer.geometry.interval import Interval

mpmath.mp.dps = 40
TWO_PI = 2 * mpmath.pi


def _in_arc(a: mpmath.mpf, lo: float, hi: float) -> bool:
    """Whether the exact angle ``a`` equals some ``φ + 2kπ`` with ``φ ∈ [lo, hi]`` (exact floats)."""
    lo_m, hi_m = mpmath.mpf(lo), mpmath.mpf(hi)
    k = mpmath.floor((hi_m - a) / TWO_PI)
    return bool(a + k * TWO_PI >= lo_m) and bool(a + k * TWO_PI <= hi_m)


def _random_boxes(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    scale = 10.0 ** rng.uniform(-9, 4, n)
    cx = rng.normal(0, 1, n) * scale
    cy = rng.normal(0, 1, n) * scale
    # Some boxes on the branch cut (negative x axis), some thin, some huge.
    cy[: n // 8] = rng.uniform(-1e-12, 1e-12, n // 8)
    cx[: n // 8] = -np.abs(cx[: n // 8])
    w = scale * 10.0 ** rng.uniform(-12, -0.5, n)
    h = scale * 10.0 ** rng.uniform(-12, -0.5, n)
    return cx - w, cx + w, cy - h, cy + h


def test_atan2_encloses_corners_and_interior_points() -> None:
    rng = np.random.default_rng(7)
    x0, x1, y0, y1 = _random_boxes(rng, 400)
    a = atan2(Interval(y0, y1), Interval(x0, x1))
    for j in range(len(x0)):
        pts = [(x0[j], y0[j]), (x0[j], y1[j]), (x1[j], y0[j]), (x1[j], y1[j])]
        u, v = rng.random(3), rng.random(3)
        pts += list(zip(x0[j] + u * (x1[j] - x0[j]), y0[j] + v * (y1[j] - y0[j]), strict=True))
        for px, py in pts:
            if px == 0 and py == 0:
                continue
            exact = mpmath.atan2(mpmath.mpf(float(py)), mpmath.mpf(float(px)))
            assert _in_arc(exact, a.lo[j], a.hi[j]), (j, px, py, a.lo[j], a.hi[j])


def test_atan2_is_tight_away_from_the_origin() -> None:
    """Outward, but not by much: the arc is the exact corner span plus a tiny slack."""
    rng = np.random.default_rng(8)
    x0, x1, y0, y1 = _random_boxes(rng, 200)
    a = atan2(Interval(y0, y1), Interval(x0, x1))
    for j in range(len(x0)):
        corners = [
            mpmath.atan2(mpmath.mpf(float(y)), mpmath.mpf(float(x)))
            for x in (x0[j], x1[j])
            for y in (y0[j], y1[j])
        ]
        ref = corners[0]
        offs = []
        for cval in corners:
            d = cval - ref
            d -= TWO_PI * mpmath.nint(d / TWO_PI)
            offs.append(d)
        span = float(max(offs) - min(offs))
        width = float(a.hi[j] - a.lo[j])
        if span < math.pi - 1e-3:
            assert width >= span
            assert width <= span + 1e-11


def test_box_around_the_origin_is_the_whole_circle() -> None:
    dy = Interval(np.array([-1.0, 0.0]), np.array([1.0, 1.0]))
    a = atan2(dy, Interval(np.array([-1.0, -2.0]), np.array([1.0, 0.0])))
    assert (a.hi - a.lo > 2 * math.pi).all()


@pytest.mark.parametrize("seed", range(5))
def test_never_and_always_agree_with_sampled_errors(seed: int) -> None:
    """``never``: no sampled error within the bound; ``always``: every sampled error within it."""
    rng = np.random.default_rng(seed)
    n = 300
    phi_lo = rng.uniform(-4, 4, n)
    phi = Interval(phi_lo, phi_lo + rng.uniform(0, 0.5, n))
    th_lo = rng.uniform(-1, 7, n)
    theta = Interval(th_lo, th_lo + rng.uniform(0, 0.5, n))
    beta = rng.uniform(-math.pi, math.pi, n)
    delta = rng.uniform(0.01, 1.0, n)
    e = bearing_error(phi, theta, beta)
    never, always = never_within(e, delta), always_within(e, delta)
    assert not (never & always).any()
    for j in range(n):
        p = phi.lo[j] + rng.random(50) * (phi.hi[j] - phi.lo[j])
        t = theta.lo[j] + rng.random(50) * (theta.hi[j] - theta.lo[j])
        err = np.abs(np.remainder(p - t - beta[j] + math.pi, 2 * math.pi) - math.pi)
        if never[j]:
            assert (err > delta[j] - 1e-12).all()
        if always[j]:
            assert (err <= delta[j] + 1e-12).all()
    assert never.any() and always.any()
