"""Outward-rounded interval ``atan2`` and the angle tests of a bearing over a box.

The direction from a box of positions to a landmark is an arc of the circle.
Over a rectangle of offsets ``[dx] × [dy]`` that does not contain the origin the
extreme directions are those of its corners (rays from the origin touch a
convex polygon at vertices), so the arc is the hull of four ``atan2`` values
unwrapped around the direction of the rectangle's centre. Every result is
widened outwards (METHOD.md §1.6); a rectangle that touches the origin gets
the whole circle.

Examples
--------
>>> dx = Interval(np.array([1.0]), np.array([2.0]))
>>> dy = Interval(np.array([-1.0]), np.array([1.0]))
>>> a = atan2(dy, dx)
>>> bool(a.lo[0] < -np.pi / 4 < np.pi / 4 < a.hi[0]), round(float(a.hi[0] - a.lo[0]), 9)
(True, 1.570796327)
"""

from __future__ import annotations

import numpy as np

from localizer.core.angles import TWO_PI
from localizer.geometry.interval import Interval, reduce_angle, two_pi

#: Absolute widening of an arc (rad). glibc's atan2 is accurate to about one ulp
#: of π and the unwrapping adds a few more roundings of numbers below 2π; 1e-12
#: covers all of it many times over and is 10⁻¹⁰ of a degree.
ATAN2_SLACK = 1e-12
#: Arcs at least this wide are reported as the whole circle: near half a turn the
#: unwrapping around the centre direction could pick the wrong side.
_NEAR_HALF_TURN = np.pi - 1e-6


def atan2(dy: Interval, dx: Interval) -> Interval:
    """An enclosure of ``{atan2(v, u) : u ∈ [dx], v ∈ [dy]}`` modulo ``2π``.

    The result is an interval of real angles whose image on the circle contains
    every direction; it lies within ``[−π − 1, π + 1]``, and has width
    ``> 2π`` (the whole circle) where the rectangle touches the origin.

    Parameters
    ----------
    dy, dx
        Offsets of the target from the positions, elementwise.
    """
    touches = (dx.lo <= 0) & (dx.hi >= 0) & (dy.lo <= 0) & (dy.hi >= 0)
    ref = np.arctan2(0.5 * (dy.lo + dy.hi), 0.5 * (dx.lo + dx.hi))
    lo = np.full(ref.shape, np.inf)
    hi = np.full(ref.shape, -np.inf)
    for u in (dx.lo, dx.hi):
        for v in (dy.lo, dy.hi):
            d = np.arctan2(v, u) - ref
            d = np.where(d > np.pi, d - TWO_PI, np.where(d < -np.pi, d + TWO_PI, d))
            lo = np.minimum(lo, d)
            hi = np.maximum(hi, d)
    full = touches | ~(hi - lo < _NEAR_HALF_TURN) | ~np.isfinite(ref)
    ref = np.where(np.isfinite(ref), ref, 0.0)
    lo = np.where(full, -np.pi - 0.5, ref + lo - ATAN2_SLACK)
    hi = np.where(full, np.pi + 0.5, ref + hi + ATAN2_SLACK)
    return Interval(lo, hi)


def bearing_error(phi: Interval, theta: Interval, beta: np.ndarray) -> Interval:
    """``φ − θ − β`` (the negated bearing error), shifted by whole turns to lie around 0.

    Parameters
    ----------
    phi
        World directions to the landmark (from :func:`atan2`).
    theta
        Headings.
    beta
        Measured bearings (rad, robot frame), exact floats.
    """
    return reduce_angle(phi - theta - np.asarray(beta, dtype=float))


def never_within(e: Interval, bound: np.ndarray) -> np.ndarray:
    """Mask where no angle of ``e`` is within ``bound`` of ``0`` modulo ``2π``.

    ``e`` comes from :func:`bearing_error` (midpoint within a turn of 0), so the
    bands ``[−δ, δ] + 2kπ`` for ``k ∈ {−1, 0, 1}`` are the only ones it can
    meet; each band is enclosed outwards, which can only make the test say
    "maybe" more often.

    Examples
    --------
    >>> e = Interval(np.array([0.2, 6.2]), np.array([0.3, 6.25]))
    >>> never_within(e, np.array([0.1, 0.1])).tolist()
    [True, False]
    """
    delta = np.asarray(bound, dtype=float)
    band = Interval(-delta, delta)
    hit = np.zeros(np.broadcast(e.lo, delta).shape, dtype=bool)
    tp = two_pi()
    for k in (-1.0, 0.0, 1.0):
        t = band + tp.scale(k) if k else band
        hit |= e.overlaps(t)
    # An interval wider than a turn meets every band.
    return ~hit & (e.width < TWO_PI)


def always_within(e: Interval, bound: np.ndarray) -> np.ndarray:
    """Mask where every angle of ``e`` lies within ``bound`` of ``0``.

    Examples
    --------
    >>> e = Interval(np.array([-0.05, 0.05]), np.array([0.05, 0.2]))
    >>> always_within(e, np.array([0.1, 0.1])).tolist()
    [True, False]
    """
    delta = np.asarray(bound, dtype=float)
    return (e.lo >= -delta) & (e.hi <= delta)
