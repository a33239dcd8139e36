"""Vectorised interval arithmetic on numpy arrays, rounded outwards.

An :class:`Interval` holds two float64 arrays ``lo`` and ``hi`` of the same
shape; every operation returns an enclosure of the exact real result
(METHOD.md §1.6). Basic operations are widened on each side by a relative
step of 2⁻⁵¹ (an overflowed bound becomes the largest float, not an infinity
on the wrong side); ``sin``, ``cos``, ``atan`` by a fixed absolute slack that
covers the few-ulp error of numpy's libm; ``sqrt`` is correctly rounded and
needs one step.

Examples
--------
>>> a = Interval(np.array([0.1]), np.array([0.2]))
>>> s = a + a
>>> bool(s.lo[0] <= 0.2 <= s.hi[0]), bool(s.lo[0] < 0.2)
(True, True)
>>> c = cos(Interval.point(np.array([0.0])))
>>> float(c.hi[0]) == 1.0 and float(c.lo[0]) < 1.0
True
>>> w = sin(Interval(np.array([0.0]), np.array([10.0])))  # wider than a turn
>>> float(w.lo[0]), float(w.hi[0])
(-1.0, 1.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.core.angles import TWO_PI

_INF = np.inf
# numpy's sin/cos/arctan are accurate to a few ulps of 1; 1e-14 covers that
# with a wide margin and costs nothing measurable in metres.
_TRIG_SLACK = 1e-14
# Slack used only to decide whether an extremum lies in an interval: erring
# on the side of "yes" widens the result, which is safe.
_EXTREMUM_SLACK = 1e-9
# Relative error bound of the float turn count (x - phase) / TWO_PI: 2^-50 is
# twice the worst case of three roundings and the representation of 2π.
_TURN_REL = 2.0**-50


# Outward rounding by a relative step of 2^-51 (two ulps and more) plus a tiny
# absolute one: for a result x = fl(t) rounded to nearest, fl(x - |x| 2^-51)
# is below t even after its own rounding. Four array passes, each much faster
# than numpy.nextafter, which is not vectorised.
_REL = 2.0**-51
_TINY = 1e-300
_MAX = float(np.finfo(float).max)


def _down(a: np.ndarray) -> np.ndarray:
    """A float at or below every real that rounds to ``a`` (``+inf``: an overflowed result).

    Examples
    --------
    >>> bool(_down(np.array(np.inf)) == np.finfo(float).max), float(_down(np.array(-np.inf)))
    (True, -inf)
    """
    step = np.abs(a)
    step *= _REL
    step += _TINY
    if np.ndim(a) and not np.isinf(a).any():
        return np.subtract(a, step)
    # +inf - inf is NaN. A lower bound of +inf comes from an overflow: the exact
    # value is finite, so the largest float is below it; -inf stays -inf.
    with np.errstate(invalid="ignore"):
        out = np.subtract(a, step)
    return np.where(a == _INF, _MAX, out)


def _up(a: np.ndarray) -> np.ndarray:
    """A float at or above every real that rounds to ``a`` (``-inf``: an overflowed result).

    Examples
    --------
    >>> bool(_up(np.array(-np.inf)) == -np.finfo(float).max), float(_up(np.array(np.inf)))
    (True, inf)
    """
    step = np.abs(a)
    step *= _REL
    step += _TINY
    if np.ndim(a) and not np.isinf(a).any():
        return np.add(a, step)
    with np.errstate(invalid="ignore"):
        out = np.add(a, step)
    return np.where(a == -_INF, -_MAX, out)


@dataclass(frozen=True, slots=True)
class Interval:
    """Arrays of closed intervals ``[lo, hi]``, elementwise.

    Empty intervals are represented by ``lo > hi`` (see :meth:`is_empty`).
    """

    lo: np.ndarray
    hi: np.ndarray

    @staticmethod
    def point(a: np.ndarray | float) -> Interval:
        """The degenerate intervals ``[a, a]`` (exact: ``a`` is a float)."""
        arr = np.asarray(a, dtype=float)
        return Interval(arr, arr)

    @staticmethod
    def around(a: np.ndarray | float, slack: float) -> Interval:
        """``[a - slack, a + slack]``, rounded outwards."""
        arr = np.asarray(a, dtype=float)
        return Interval(_down(arr - slack), _up(arr + slack))

    def __getitem__(self, key: object) -> Interval:
        return Interval(self.lo[key], self.hi[key])

    @property
    def mid(self) -> np.ndarray:
        """Midpoints (not rounded: used only to choose, never to prove)."""
        return 0.5 * (self.lo + self.hi)

    @property
    def width(self) -> np.ndarray:
        """Widths ``hi - lo``."""
        return self.hi - self.lo

    def is_empty(self) -> np.ndarray:
        """Boolean mask of empty intervals."""
        return self.lo > self.hi

    def __add__(self, other: Interval | float | np.ndarray) -> Interval:
        o = _as_interval(other)
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __sub__(self, other: Interval | float | np.ndarray) -> Interval:
        o = _as_interval(other)
        return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __rsub__(self, other: Interval | float | np.ndarray) -> Interval:
        return _as_interval(other) - self

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __mul__(self, other: Interval | float | np.ndarray) -> Interval:
        o = _as_interval(other)
        p1, p2 = self.lo * o.lo, self.lo * o.hi
        p3, p4 = self.hi * o.lo, self.hi * o.hi
        lo = np.minimum(np.minimum(p1, p2), np.minimum(p3, p4))
        hi = np.maximum(np.maximum(p1, p2), np.maximum(p3, p4))
        return Interval(_down(lo), _up(hi))

    __rmul__ = __mul__

    def scale(self, k: np.ndarray | float) -> Interval:
        """Multiply by exact floats ``k`` (cheaper than a general product)."""
        k = np.asarray(k, dtype=float)
        a, b = self.lo * k, self.hi * k
        return Interval(_down(np.minimum(a, b)), _up(np.maximum(a, b)))

    def intersect(self, other: Interval) -> Interval:
        """Elementwise intersection (possibly empty)."""
        return Interval(np.maximum(self.lo, other.lo), np.minimum(self.hi, other.hi))

    def hull(self, other: Interval) -> Interval:
        """Elementwise interval hull."""
        return Interval(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def overlaps(self, other: Interval) -> np.ndarray:
        """Mask where the two intervals share at least one point."""
        return (self.lo <= other.hi) & (other.lo <= self.hi)

    def within(self, other: Interval) -> np.ndarray:
        """Mask where ``self ⊆ other``."""
        return (self.lo >= other.lo) & (self.hi <= other.hi)


def _as_interval(v: Interval | float | np.ndarray) -> Interval:
    if isinstance(v, Interval):
        return v
    return Interval.point(v)


def sqr(a: Interval) -> Interval:
    """Square, tight even for intervals containing zero.

    Examples
    --------
    >>> r = sqr(Interval(np.array([-1.0]), np.array([2.0])))
    >>> float(r.lo[0]), float(r.hi[0]) >= 4.0
    (0.0, True)
    """
    lo2, hi2 = a.lo * a.lo, a.hi * a.hi
    straddles = (a.lo <= 0) & (a.hi >= 0)
    lo = np.where(straddles, 0.0, _down(np.minimum(lo2, hi2)))
    hi = _up(np.maximum(lo2, hi2))
    return Interval(np.maximum(lo, 0.0), hi)


def sqrt(a: Interval) -> Interval:
    """Square root of the non-negative part (IEEE sqrt is correctly rounded)."""
    lo = np.sqrt(np.maximum(a.lo, 0.0))
    hi = np.sqrt(np.maximum(a.hi, 0.0))
    return Interval(np.maximum(_down(lo), 0.0), _up(hi))


def _contains_shifted(a: Interval, phase: float) -> np.ndarray:
    """Mask where ``[lo, hi]`` may contain ``phase + 2kπ`` for some integer ``k``.

    The turn count ``(x - phase) / 2π`` is computed in floats with a relative
    error below ``4·2⁻⁵³`` (the subtraction, the division and the float ``2π``),
    so the slack grows with it: exact near zero, conservative (wider) for huge
    angles, where a few ulps of ``x`` are a large part of a turn.

    Examples
    --------
    >>> bool(_contains_shifted(Interval(np.array([1e13]), np.array([1e13 + 7.0])), 0.0)[0])
    True
    """
    q_lo = (a.lo - phase) / TWO_PI
    q_hi = (a.hi - phase) / TWO_PI
    k_lo = np.ceil(q_lo - (_EXTREMUM_SLACK + _TURN_REL * np.abs(q_lo)))
    k_hi = np.floor(q_hi + (_EXTREMUM_SLACK + _TURN_REL * np.abs(q_hi)))
    return k_lo <= k_hi


def _trig(a: Interval, fn: np.ufunc, phase_max: float, phase_min: float) -> Interval:
    with np.errstate(invalid="ignore"):
        v1, v2 = fn(a.lo), fn(a.hi)
    lo = np.minimum(v1, v2) - _TRIG_SLACK
    hi = np.maximum(v1, v2) + _TRIG_SLACK
    full = ~(a.width < TWO_PI) | ~np.isfinite(a.lo) | ~np.isfinite(a.hi)
    hi = np.where(full | _contains_shifted(a, phase_max), 1.0, hi)
    lo = np.where(full | _contains_shifted(a, phase_min), -1.0, lo)
    return Interval(np.clip(lo, -1.0, 1.0), np.clip(hi, -1.0, 1.0))


def sin(a: Interval) -> Interval:
    """Interval sine of any interval, including ones wider than ``2π``."""
    return _trig(a, np.sin, 0.5 * np.pi, -0.5 * np.pi)


def cos(a: Interval) -> Interval:
    """Interval cosine of any interval, including ones wider than ``2π``."""
    return _trig(a, np.cos, 0.0, np.pi)


def cos_sin(a: Interval) -> tuple[Interval, Interval]:
    """``(cos(a), sin(a))`` together: one pass finds the extrema inside each interval.

    The same enclosures as :func:`cos` and :func:`sin`. The extrema of both lie
    at multiples of ``π/2``: ``k π/2`` is a maximum of cos for ``k ≡ 0``, of sin
    for ``k ≡ 1``, a minimum of cos for ``k ≡ 2`` and of sin for ``k ≡ 3 (mod 4)``.

    Examples
    --------
    >>> c, s = cos_sin(Interval(np.array([0.1, 3.0, -1.0]), np.array([1.5, 3.5, 7.0])))
    >>> c.lo.round(3).tolist(), c.hi.round(3).tolist(), s.lo.round(3).tolist(), s.hi.round(3).tolist()
    ([0.071, -1.0, -1.0], [0.995, -0.936, 1.0], [0.1, -0.351, -1.0], [0.997, 0.141, 1.0])
    """
    with np.errstate(invalid="ignore"):
        c1, c2 = np.cos(a.lo), np.cos(a.hi)
        s1, s2 = np.sin(a.lo), np.sin(a.hi)
    full = ~(a.width < TWO_PI) | ~np.isfinite(a.lo) | ~np.isfinite(a.hi)
    quarter = 0.5 * np.pi
    with np.errstate(invalid="ignore"):
        q_lo = a.lo / quarter
        q_hi = a.hi / quarter
        k_lo = np.ceil(q_lo - (_EXTREMUM_SLACK + _TURN_REL * np.abs(q_lo)))
        k_hi = np.floor(q_hi + (_EXTREMUM_SLACK + _TURN_REL * np.abs(q_hi)))
        count = np.where(full, 4.0, np.clip(k_hi - k_lo + 1, 0.0, 4.0))
        first = np.where(full, 0.0, np.mod(k_lo, 4.0))

    def has(phase: float) -> np.ndarray:
        return np.mod(phase - first, 4.0) < count

    def bound(v1: np.ndarray, v2: np.ndarray, top: float, bottom: float) -> Interval:
        lo = np.where(has(bottom), -1.0, np.minimum(v1, v2) - _TRIG_SLACK)
        hi = np.where(has(top), 1.0, np.maximum(v1, v2) + _TRIG_SLACK)
        return Interval(np.clip(lo, -1.0, 1.0), np.clip(hi, -1.0, 1.0))

    return bound(c1, c2, 0.0, 2.0), bound(s1, s2, 1.0, 3.0)


def atan(a: Interval) -> Interval:
    """Interval arctangent (monotone)."""
    return Interval(np.arctan(a.lo) - _TRIG_SLACK, np.arctan(a.hi) + _TRIG_SLACK)


def divide_positive(a: Interval, b: Interval) -> Interval:
    """``a / b`` for ``b`` strictly positive (``b.lo > 0``); unbounded elsewhere."""
    pos = b.lo > 0
    safe_lo = np.where(pos, b.lo, 1.0)
    safe_hi = np.where(pos, b.hi, 1.0)
    q = [a.lo / safe_lo, a.lo / safe_hi, a.hi / safe_lo, a.hi / safe_hi]
    lo = np.minimum(np.minimum(q[0], q[1]), np.minimum(q[2], q[3]))
    hi = np.maximum(np.maximum(q[0], q[1]), np.maximum(q[2], q[3]))
    return Interval(np.where(pos, _down(lo), -_INF), np.where(pos, _up(hi), _INF))


def two_pi() -> Interval:
    """An enclosure of the real number ``2π``."""
    return Interval.point(TWO_PI) + Interval(np.array(-1e-15), np.array(1e-15))


def reduce_angle(a: Interval, center: np.ndarray | float = 0.0) -> Interval:
    """Shift ``a`` by a multiple of ``2π`` so that its midpoint is near ``center``.

    The shift is exact up to the enclosure of ``2π`` used, so the result is a
    valid enclosure of the same angles modulo ``2π``.
    """
    k = np.round((a.mid - center) / TWO_PI)
    return a - Interval.point(k) * two_pi()
