"""Ring checks without shapely: the same answers as shapely wherever they give one."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LinearRing

from localizer.geometry.rings import RING_VERTICES, is_ccw, is_simple, without_repeats

# Small grids make touching vertices, edges along one line and folds common.
GRID = st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)), min_size=3, max_size=12)
# Map-like coordinates: centimetres, offsets, and a few odd floats.
COORD = st.integers(-500, 500).map(lambda v: v / 100) | st.floats(-10, 10, allow_nan=False, width=32)
FLOATS = st.lists(st.tuples(COORD, COORD), min_size=3, max_size=12)


def _check(raw: list[tuple[float, float]]) -> bool | None:
    points = without_repeats([(float(x), float(y)) for x, y in raw])
    if len(points) < 3:
        return None
    simple = is_simple(points)
    if simple is not None:
        assert simple == LinearRing(points).is_simple, points
    if simple:
        ccw = is_ccw(points)
        if ccw is not None:
            assert ccw == LinearRing(points).is_ccw, points
    return simple


@settings(max_examples=1500, deadline=None)
@given(raw=GRID)
def test_whole_coordinates_are_decided_and_agree_with_shapely(raw: list[tuple[int, int]]) -> None:
    points = without_repeats([(float(x), float(y)) for x, y in raw])
    if len(points) >= 3:
        assert _check(raw) is not None, points  # whole numbers: every test is exact
        if is_simple(points):
            assert is_ccw(points) is not None


@settings(max_examples=1500, deadline=None)
@given(raw=FLOATS)
def test_any_decision_on_floats_agrees_with_shapely(raw: list[tuple[float, float]]) -> None:
    _check(raw)


def test_rectilinear_rooms_in_centimetres_are_decided() -> None:
    room = [(0, 0.5), (2.6, 0.5), (2.6, 0), (3.4, 0), (3.4, 0.5), (4, 0.5), (4, 2), (1.4, 2), (1.4, 2.5)]
    room += [(0.6, 2.5), (0.6, 2), (0, 2)]
    assert is_simple(room) is True and is_ccw(room) is True
    assert is_ccw(room[::-1]) is False
    touching = [(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)]  # a vertex on another edge
    assert is_simple(touching) is False


def test_a_ring_too_large_is_left_to_shapely() -> None:
    import math

    n = RING_VERTICES + 1
    circle = [(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n)) for k in range(n)]
    assert is_simple(circle) is None
    assert is_simple(circle[:-1]) is not None
