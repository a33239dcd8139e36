"""Whether a small polygon ring is simple, and which way it turns, decided exactly or not at all.

A map's free space is checked as it is read. shapely (GEOS) decides every
ring exactly, but importing it takes longer than localizing in a small map.
Rings of up to :data:`RING_VERTICES` vertices are decided here from
orientation tests whose floating-point sign is used only where a static error
bound (Shewchuk's ``ccwerrboundA``) proves it; where one test is too close to
call the answer is ``None``, and the caller asks shapely. The common maps
(rectilinear rooms, coordinates in centimetres) are decided here.

Examples
--------
>>> is_simple([(0, 0), (2, 0), (2, 1), (0, 1)]), is_simple([(0, 0), (1, 1), (1, 0), (0, 1)])
(True, False)
>>> is_ccw([(0, 0), (2, 0), (2, 1), (0, 1)]), is_ccw([(0, 1), (2, 1), (2, 0), (0, 0)])
(True, False)
"""

from __future__ import annotations

from collections.abc import Sequence

Point = tuple[float, float]

#: Rings with more vertices are left to shapely (pairs of edges grow as the square).
RING_VERTICES = 32
#: Shewchuk's bound on the rounding of the 2-D orientation determinant, relative to its terms.
_ORIENT_ERROR = (3.0 + 16.0 * 2.0**-53) * 2.0**-53
#: Whole numbers below this are exact doubles; so are differences of whole numbers below half of it.
_EXACT = 2.0**53
_WHOLE = 2.0**52


def without_repeats(points: Sequence[Point]) -> list[Point]:
    """The ring through ``points`` with each vertex once: a point equal to the one before it
    dropped, and a last point equal to the first.

    Examples
    --------
    >>> without_repeats([(0, 0), (1, 0), (1, 0), (1, 1), (0, 0)])
    [(0, 0), (1, 0), (1, 1)]
    """
    out: list[Point] = []
    for p in points:
        if not out or p != out[-1]:
            out.append(p)
    # One drop is enough: the point before the last differs from the last, so from the first.
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def orientation(a: Point, b: Point, c: Point) -> int | None:
    """The side of ``c`` from the line ``a → b``: 1 left, -1 right, 0 on it; ``None`` when the
    rounding could have changed the sign.

    Examples
    --------
    >>> [orientation((0, 0), (1, 0), (5, y)) for y in (1, 0, -1)]
    [1, 0, -1]
    >>> orientation((1, 1), (2, 2), (3, 3)), orientation((0.1, 0.1), (0.2, 0.2), (0.3, 0.3)) is None
    (0, True)
    """
    dxa, dyb = float(a[0] - c[0]), float(b[1] - c[1])
    dya, dxb = float(a[1] - c[1]), float(b[0] - c[0])
    left, right = dxa * dyb, dya * dxb
    det = left - right
    bound = _ORIENT_ERROR * (abs(left) + abs(right))
    if det > bound:
        return 1
    if det < -bound:
        return -1
    # Both terms exactly zero (a factor of each is: a product can underflow to zero, a
    # factor cannot be zero by rounding, since x - y == 0 only where x == y).
    if (dxa == 0.0 or dyb == 0.0) and (dya == 0.0 or dxb == 0.0):
        return 0
    # Whole coordinates below 2^52 (metres, or millimetres written as such): their differences
    # are exact, so are products below 2^53, and so is the determinant (here at most 1 or so).
    if _whole(a) and _whole(b) and _whole(c) and abs(left) < _EXACT and abs(right) < _EXACT:
        return (det > 0) - (det < 0)
    return None


def _whole(p: Point) -> bool:
    return all(float(v).is_integer() and abs(v) < _WHOLE for v in p)


def _on_segment(p: Point, q: Point, r: Point) -> bool:
    """Whether ``r``, on the line through ``p`` and ``q``, lies on the segment between them."""
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def _segments_meet(p: Point, q: Point, r: Point, s: Point) -> bool | None:
    """Whether the closed segments ``pq`` and ``rs`` share a point (``None``: too close to call)."""
    o1, o2, o3, o4 = orientation(p, q, r), orientation(p, q, s), orientation(r, s, p), orientation(r, s, q)
    if o1 is None or o2 is None or o3 is None or o4 is None:
        return None
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return (
        (o1 == 0 and _on_segment(p, q, r))
        or (o2 == 0 and _on_segment(p, q, s))
        or (o3 == 0 and _on_segment(r, s, p))
        or (o4 == 0 and _on_segment(r, s, q))
    )


def is_simple(points: Sequence[Point]) -> bool | None:
    """Whether the closed ring through ``points`` (distinct consecutive points, the first not
    repeated at the end) meets itself nowhere but at consecutive edges' shared vertices, as
    shapely's ``LinearRing.is_simple``; ``None`` for a ring too large or too close to call.
    """
    n = len(points)
    if n < 3 or n > RING_VERTICES:
        return None
    edges = [(points[k], points[(k + 1) % n]) for k in range(n)]
    for i in range(n):
        p, q = edges[i]
        # The next edge shares q: the two overlap only where they fold back along one line.
        s = edges[(i + 1) % n][1]
        o = orientation(p, q, s)
        if o is None:
            return None
        if o == 0 and (_on_segment(p, q, s) or _on_segment(q, s, p)):
            return False
        for j in range(i + 2, n if i > 0 else n - 1):  # every edge not next to edge i, once
            meet = _segments_meet(p, q, *edges[j])
            if meet is None:
                return None
            if meet:
                return False
    return True


def is_ccw(points: Sequence[Point]) -> bool | None:
    """Whether a simple ring turns counter-clockwise (``None``: too close to call).

    At the lowest-leftmost vertex the ring turns the way it runs round: its
    neighbours both lie above or to the right of it, and not on one ray from it
    (the ring would fold back there).
    """
    n = len(points)
    k = min(range(n), key=lambda i: (points[i][1], points[i][0]))
    o = orientation(points[k - 1], points[k], points[(k + 1) % n])
    return None if not o else o > 0
