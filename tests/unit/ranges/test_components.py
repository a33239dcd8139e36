"""Connected components of box sets, heading arcs and circular means, against brute force."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from localizer.core.compiled import compiled_function
from localizer.ranges import components
from localizer.ranges.components import label_components, label_touching, touching_pairs
from localizer.ranges.extent import circular_mean, heading_arc

TWO_PI = 2 * math.pi
FULL_TURN_HI = float(np.nextafter(TWO_PI, np.inf))  # the solver's full-turn domain ends here


# --- brute force ------------------------------------------------------------------------------------


def brute_pairs(boxes: np.ndarray, periodic: bool, tol: float = 1e-12) -> set[tuple[int, int]]:
    """Every pair of boxes that overlap or touch (gap ≤ tol) in x, y and θ (θ mod 2π if periodic)."""
    shifts = (0.0, TWO_PI, -TWO_PI) if periodic else (0.0,)
    out = set()
    for p in range(len(boxes)):
        a = boxes[p]
        for q in range(p + 1, len(boxes)):
            b = boxes[q]
            if not (a[0] <= b[1] + tol and b[0] <= a[1] + tol and a[2] <= b[3] + tol and b[2] <= a[3] + tol):
                continue
            if any(a[4] + s <= b[5] + tol and b[4] <= a[5] + s + tol for s in shifts):
                out.add((p, q))
    return out


def bfs_labels(k: int, edges: set[tuple[int, int]] | list[tuple[int, int]]) -> np.ndarray:
    """Labels by BFS, numbered in order of each component's smallest node."""
    adj: list[list[int]] = [[] for _ in range(k)]
    for p, q in edges:
        adj[p].append(q)
        adj[q].append(p)
    labels = np.full(k, -1)
    nxt = 0
    for start in range(k):
        if labels[start] >= 0:
            continue
        labels[start] = nxt
        todo = deque([start])
        while todo:
            u = todo.popleft()
            for v in adj[u]:
                if labels[v] < 0:
                    labels[v] = nxt
                    todo.append(v)
        nxt += 1
    return labels


def as_set(p: np.ndarray, q: np.ndarray) -> set[tuple[int, int]]:
    pairs = list(zip(p.tolist(), q.tolist(), strict=True))
    assert all(a < b for a, b in pairs), "pairs must be ordered p < q"
    assert len(set(pairs)) == len(pairs), "pairs must not repeat"
    return set(pairs)


# --- box generators ---------------------------------------------------------------------------------


def bisected_paving(rng: np.random.Generator, domain: np.ndarray, splits: int, keep: float) -> np.ndarray:
    """Boxes of a random bisection of ``domain`` (exactly touching, like the solver's), a random subset."""
    boxes = [domain.copy()]
    for _ in range(splits):
        k = int(rng.integers(len(boxes)))
        b = boxes.pop(k)
        d = int(rng.integers(3))
        mid = 0.5 * (b[2 * d] + b[2 * d + 1])
        left, right = b.copy(), b.copy()
        left[2 * d + 1] = mid
        right[2 * d] = mid
        boxes += [left, right]
    arr = np.array(boxes)
    return arr[rng.uniform(size=len(arr)) < keep]


def grid_boxes(rng: np.random.Generator, n: int, periodic_theta: bool) -> np.ndarray:
    """Random boxes with corners on a grid (exact touching), overlapping freely."""
    step_xy, nt = 0.25, 16
    step_t = TWO_PI / nt
    x0 = rng.integers(0, 12, n)
    y0 = rng.integers(0, 8, n)
    t0 = rng.integers(0, nt, n)
    wx = rng.integers(1, 4, n)
    wy = rng.integers(1, 4, n)
    wt = rng.integers(1, 5, n)
    t1 = np.minimum(t0 + wt, nt) if periodic_theta else t0 + wt
    return np.stack(
        [x0 * step_xy, (x0 + wx) * step_xy, y0 * step_xy, (y0 + wy) * step_xy, t0 * step_t, t1 * step_t],
        axis=1,
    )


# --- touching_pairs ---------------------------------------------------------------------------------


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_touching_pairs_on_bisected_pavings(seed: int, periodic: bool) -> None:
    rng = np.random.default_rng(seed)
    t_hi = FULL_TURN_HI if periodic else 2.0
    boxes = bisected_paving(rng, np.array([0.0, 4.0, 0.0, 2.5, 0.0, t_hi]), 250, keep=0.5)
    p, q = touching_pairs(boxes, periodic)
    assert as_set(p, q) == brute_pairs(boxes, periodic)


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_touching_pairs_on_grid_boxes(seed: int, periodic: bool) -> None:
    rng = np.random.default_rng(100 + seed)
    boxes = grid_boxes(rng, 150, periodic_theta=periodic)
    p, q = touching_pairs(boxes, periodic)
    assert as_set(p, q) == brute_pairs(boxes, periodic)


@pytest.mark.parametrize("seed", range(4))
def test_touching_pairs_across_the_heading_seam(seed: int) -> None:
    """Boxes at θ = 0 and at θ = 2π connect when (and only when) heading is periodic."""
    rng = np.random.default_rng(200 + seed)
    n = 80
    x0 = rng.integers(0, 6, n) * 0.5
    y0 = rng.integers(0, 6, n) * 0.5
    low = rng.uniform(size=n) < 0.5
    t_lo = np.where(low, 0.0, TWO_PI - rng.integers(1, 4, n) * (TWO_PI / 32))
    t_hi = np.where(low, rng.integers(1, 4, n) * (TWO_PI / 32), FULL_TURN_HI)
    boxes = np.stack([x0, x0 + 0.5, y0, y0 + 0.5, t_lo, t_hi], axis=1)
    for periodic in (False, True):
        p, q = touching_pairs(boxes, periodic)
        assert as_set(p, q) == brute_pairs(boxes, periodic)
    seam = brute_pairs(boxes, True) - brute_pairs(boxes, False)
    assert seam, "the draw should have pairs that only touch across the seam"


@pytest.mark.parametrize("t0", [-math.pi, -0.3, 0.0, 2.0])
@pytest.mark.parametrize("seed", range(3))
def test_touching_pairs_for_any_heading_origin(seed: int, t0: float) -> None:
    """A full-turn domain ``[t0, t0 + 2π]`` (e.g. ``-180:180deg``): boxes at both ends connect."""
    rng = np.random.default_rng(300 + seed)
    boxes = bisected_paving(rng, np.array([0.0, 2.0, 0.0, 2.0, t0, t0 + TWO_PI]), 200, keep=0.5)
    assert as_set(*touching_pairs(boxes, True)) == brute_pairs(boxes, True)


@pytest.mark.parametrize("seed", range(3))
def test_touching_pairs_with_boxes_straddling_the_seam(seed: int) -> None:
    """Heading intervals that cross θ = 0 (negative lower bound) meet boxes just below 2π.

    All headings stay within the turn ``[-0.5, 2π − 0.5]``, as in any paving.
    """
    rng = np.random.default_rng(400 + seed)
    n = 60
    x0 = rng.integers(0, 5, n) * 0.5
    y0 = rng.integers(0, 5, n) * 0.5
    centre = rng.choice([0.0, TWO_PI - 0.5, 3.0], n) + rng.uniform(-0.2, 0.2, n)
    half = rng.uniform(0.2, 0.6, n)
    lo = np.maximum(centre - half, -0.5)
    hi = np.minimum(centre + half, TWO_PI - 0.5)
    boxes = np.stack([x0, x0 + 0.5, y0, y0 + 0.5, lo, hi], axis=1)
    p, q = touching_pairs(boxes, True)
    assert as_set(p, q) == brute_pairs(boxes, True)
    assert brute_pairs(boxes, True) - brute_pairs(boxes, False), (
        "some pairs should touch only across the seam"
    )


def test_touching_pairs_periodic_beyond_one_turn() -> None:
    theta = [[0.4, 1.1], [-0.2, 2.0], [6.8, 6.9]]  # 6.8 − 2π = 0.517 lies inside [0.4, 1.1]
    boxes = np.array([[0.0, 1.0, 0.0, 1.0, *t] for t in theta])
    assert as_set(*touching_pairs(boxes, True)) == brute_pairs(boxes, True) == {(0, 1), (0, 2), (1, 2)}


@pytest.mark.parametrize("max_cells", [1, 4, 64, 4096])
@pytest.mark.parametrize("periodic", [False, True])
def test_touching_pairs_with_big_boxes(max_cells: int, periodic: bool) -> None:
    """Boxes meeting more than ``max_cells`` grid cells take the all-pairs path; same answer."""
    rng = np.random.default_rng(11)
    t_hi = FULL_TURN_HI if periodic else 3.0
    small = bisected_paving(rng, np.array([0.0, 4.0, 0.0, 4.0, 0.0, t_hi]), 400, keep=0.6)
    big = np.array(
        [
            [0.0, 4.0, 0.0, 4.0, 0.0, t_hi],  # the whole domain
            [1.0, 1.5, 0.0, 4.0, 0.0, t_hi],  # a slab
            [5.0, 6.0, 0.0, 4.0, 0.0, t_hi],  # far away: touches nothing
            [4.0, 4.5, 0.0, 4.0, 0.0, 1.0],  # touches the x = 4 face
        ]
    )
    boxes = np.concatenate([small, big])
    p, q = touching_pairs(boxes, periodic, max_cells=max_cells)
    assert as_set(p, q) == brute_pairs(boxes, periodic)


def test_touching_pairs_tolerance_and_gaps() -> None:
    a = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0]
    touching = [1.0 + 1e-13, 2.0, 0.0, 1.0, 0.0, 1.0]  # gap below tol
    apart = [1.0 + 1e-9, 2.0, 0.0, 1.0, 0.0, 1.0]  # gap above tol
    corner = [1.0, 2.0, 1.0, 2.0, 1.0, 2.0]  # touches at one point
    boxes = np.array([a, touching, apart, corner])
    assert as_set(*touching_pairs(boxes, False)) == brute_pairs(boxes, False)
    assert (0, 1) in as_set(*touching_pairs(boxes, False))
    assert (0, 2) not in as_set(*touching_pairs(boxes, False))
    assert (0, 3) in as_set(*touching_pairs(boxes, False))


def test_touching_pairs_trivial_sizes() -> None:
    for boxes in (np.zeros((0, 6)), np.array([[0.0, 1, 0, 1, 0, 1]])):
        p, q = touching_pairs(boxes, True)
        assert len(p) == len(q) == 0


@settings(deadline=None, max_examples=60)
@given(seed=st.integers(0, 2**32 - 1), periodic=st.booleans(), splits=st.integers(1, 120))
def test_touching_pairs_property(seed: int, periodic: bool, splits: int) -> None:
    rng = np.random.default_rng(seed)
    t_hi = FULL_TURN_HI if periodic else 1.0
    boxes = bisected_paving(rng, np.array([-1.0, 1.0, -2.0, 2.0, 0.0, t_hi]), splits, keep=0.7)
    assert as_set(*touching_pairs(boxes, periodic)) == brute_pairs(boxes, periodic)


# --- label_components -------------------------------------------------------------------------------


@settings(deadline=None, max_examples=200)
@given(
    k=st.integers(1, 60),
    edges=st.lists(st.tuples(st.integers(0, 59), st.integers(0, 59)), max_size=120),
)
def test_label_components_matches_bfs(k: int, edges: list[tuple[int, int]]) -> None:
    edges = [(p % k, q % k) for p, q in edges]  # self loops and repeats included
    p = np.array([e[0] for e in edges], dtype=np.int64)
    q = np.array([e[1] for e in edges], dtype=np.int64)
    labels = label_components(k, p, q)
    assert labels.shape == (k,)
    assert np.array_equal(labels, bfs_labels(k, edges))


def test_label_components_long_chain_and_star() -> None:
    k = 2000
    rng = np.random.default_rng(5)
    perm = rng.permutation(k)  # a chain visiting the nodes in random order: worst case for hooking
    p, q = perm[:-1], perm[1:]
    assert np.array_equal(label_components(k, p, q), np.zeros(k, dtype=int))
    star_p = np.full(k - 1, k - 1)
    star_q = np.arange(k - 1)
    assert np.array_equal(label_components(k, star_p, star_q), np.zeros(k, dtype=int))


@pytest.mark.parametrize("seed", range(3))
def test_components_of_pavings_match_bfs(seed: int) -> None:
    rng = np.random.default_rng(50 + seed)
    boxes = bisected_paving(rng, np.array([0.0, 4.0, 0.0, 2.5, 0.0, FULL_TURN_HI]), 300, keep=0.35)
    p, q = touching_pairs(boxes, True)
    labels = label_components(len(boxes), p, q)
    assert np.array_equal(labels, bfs_labels(len(boxes), brute_pairs(boxes, True)))


def numpy_labels(boxes: np.ndarray, periodic: bool, max_cells: int = 4096) -> np.ndarray:
    """``label_touching`` on the numpy path, whatever is built."""
    saved = components.compiled_function
    components.compiled_function = lambda module, name: None
    try:
        return label_touching(boxes, periodic, max_cells=max_cells)
    finally:
        components.compiled_function = saved


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_label_touching_matches_bfs(seed: int, periodic: bool) -> None:
    rng = np.random.default_rng(70 + seed)
    top = FULL_TURN_HI if periodic else 3.0
    boxes = np.concatenate(
        [
            bisected_paving(rng, np.array([0.0, 4.0, 0.0, 2.5, 0.0, top]), 400, keep=0.4),
            grid_boxes(rng, 60, periodic),
        ]
    )
    expected = bfs_labels(len(boxes), brute_pairs(boxes, periodic))
    assert np.array_equal(label_touching(boxes, periodic), expected)
    # Boxes meeting many cells take the compare-with-everything path.
    assert np.array_equal(label_touching(boxes, periodic, max_cells=2), expected)


@pytest.mark.skipif(
    compiled_function("localizer.ranges._components", "label") is None,
    reason="the compiled components extension is not built (pip install -e . with a C compiler)",
)
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_compiled_components_equal_the_numpy_ones(seed: int, periodic: bool) -> None:
    rng = np.random.default_rng(90 + seed)
    top = FULL_TURN_HI if periodic else 3.0
    boxes = bisected_paving(rng, np.array([-2.0, 3.0, 1.0, 2.5, 0.0, top]), 6000, keep=0.5)
    # Boxes written a turn apart, and ties in x_lo, exercise the seam and the sweep order.
    shifted = boxes[: len(boxes) // 10].copy()
    if periodic:
        shifted[:, 4:] += TWO_PI
    boxes = np.concatenate([boxes, shifted, boxes[:50]])
    assert np.array_equal(label_touching(boxes, periodic), numpy_labels(boxes, periodic))


# --- heading_arc ------------------------------------------------------------------------------------

BINS = 36_000
BIN = TWO_PI / BINS


def brute_min_arc(lo: np.ndarray, hi: np.ndarray) -> float:
    """Shortest covering arc, from the bins the intervals meet: 2π minus the longest free run.

    Marking every bin an interval meets makes the free runs truly free, so the
    result is at least the exact minimum and at most two bins above it.
    """
    covered = np.zeros(BINS, bool)
    for a, b in zip(lo, hi, strict=True):
        if b - a >= TWO_PI:
            return TWO_PI
        first = int(np.floor(np.mod(a, TWO_PI) / BIN))
        last = int(np.floor((np.mod(a, TWO_PI) + (b - a)) / BIN))
        covered[np.arange(first, last + 1) % BINS] = True
    if covered.all():
        return TWO_PI
    # Longest circular run of free bins.
    free = np.concatenate([~covered, ~covered]).astype(np.int8)
    edges = np.diff(np.concatenate([[0], free, [0]]))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    return TWO_PI - min(int(runs.max()), BINS) * BIN


def assert_arc_covers(start: float, width: float, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-9) -> None:
    assert 0.0 <= start < TWO_PI
    assert 0.0 <= width <= TWO_PI + 1e-12
    if width >= TWO_PI - 1e-12:
        return
    for a, b in zip(lo, hi, strict=True):
        d = float(np.mod(a - start, TWO_PI))
        if d > TWO_PI - tol:
            d -= TWO_PI
        assert d + (b - a) <= width + tol, f"[{a}, {b}] not in arc from {start} over {width}"


@st.composite
def heading_sets(draw: st.DrawFn, one_turn: bool) -> tuple[np.ndarray, np.ndarray]:
    """Heading intervals; with ``one_turn`` they lie in ``[0, 2π]`` as in a default full-turn paving."""
    n = draw(st.integers(1, 8))
    if one_turn:
        lo = np.array([draw(st.floats(0, TWO_PI, exclude_max=True)) for _ in range(n)])
        widths = np.array(
            [draw(st.one_of(st.just(0.0), st.floats(0, 0.5), st.floats(0, 3.0))) for _ in range(n)]
        )
        return lo, np.minimum(lo + widths, FULL_TURN_HI)
    base = draw(st.floats(-10, 10))
    lo = np.array([base + draw(st.floats(-3, 3)) for _ in range(n)])
    widths = np.array([draw(st.one_of(st.floats(0, 0.5), st.floats(0, 3.0), st.just(0.0))) for _ in range(n)])
    return lo, lo + widths


@settings(deadline=None, max_examples=150)
@given(heading_sets(one_turn=True))
def test_heading_arc_is_a_minimal_cover(h: tuple[np.ndarray, np.ndarray]) -> None:
    lo, hi = h
    start, width = heading_arc(lo, hi, periodic=True)
    assert_arc_covers(start, width, lo, hi)
    assert width <= brute_min_arc(lo, hi) + 1e-9


def test_heading_arc_covers_intervals_that_cross_zero() -> None:
    lo, hi = np.array([-0.1, 0.05]), np.array([0.1, 0.08])
    start, width = heading_arc(lo, hi, periodic=True)
    assert_arc_covers(start, width, lo, hi)  # got (6.183, 0.18): misses (0.08, 0.1]


@pytest.mark.parametrize("seed", range(3))
def test_heading_arc_from_a_paving_covers_every_box(seed: int) -> None:
    rng = np.random.default_rng(60 + seed)
    boxes = bisected_paving(rng, np.array([0.0, 2.0, 0.0, 2.0, 0.0, FULL_TURN_HI]), 200, keep=0.3)
    labels = label_components(len(boxes), *touching_pairs(boxes, True))
    for c in range(int(labels.max()) + 1):
        lo, hi = boxes[labels == c, 4], boxes[labels == c, 5]
        start, width = heading_arc(lo, hi, periodic=True)
        assert_arc_covers(start, width, lo, hi)
        assert width <= brute_min_arc(lo, hi) + 1e-9


def test_heading_arc_seam_cases() -> None:
    # Boxes on both sides of θ = 0 as a full-turn paving gives them: one short arc across the seam.
    lo = np.array([0.0, TWO_PI - 0.3, 0.1])
    hi = np.array([0.2, FULL_TURN_HI, 0.25])
    start, width = heading_arc(lo, hi, periodic=True)
    assert_arc_covers(start, width, lo, hi)
    assert width == pytest.approx(0.55, abs=1e-9)
    assert start == pytest.approx(TWO_PI - 0.3, abs=1e-9)
    # Covering the whole circle.
    start, width = heading_arc(np.array([0.0, 3.0]), np.array([3.5, 6.5]), periodic=True)
    assert width == pytest.approx(TWO_PI)
    # A single interval wider than a turn.
    _, width = heading_arc(np.array([1.0]), np.array([1.0 + 7.0]), periodic=True)
    assert width == pytest.approx(TWO_PI)


@settings(deadline=None, max_examples=50)
@given(heading_sets(one_turn=False))
def test_heading_arc_not_periodic_is_the_hull(h: tuple[np.ndarray, np.ndarray]) -> None:
    lo, hi = h
    start, width = heading_arc(lo, hi, periodic=False)
    assert start == lo.min()
    assert start + width == pytest.approx(hi.max(), abs=1e-12)


# --- circular_mean ----------------------------------------------------------------------------------


def brute_circular_mean(theta: np.ndarray, w: np.ndarray, n: int = 200_000) -> np.ndarray:
    """Arg-max over a grid of ``Σ w cos(θ − m)``."""
    m = np.linspace(0, TWO_PI, n, endpoint=False)
    score = (w[:, None] * np.cos(theta[:, None] - m[None, :])).sum(0)
    return m[int(np.argmax(score))]


def circ_dist(a: float, b: float) -> float:
    d = abs(float(np.mod(a - b, TWO_PI)))
    return min(d, TWO_PI - d)


@settings(deadline=None, max_examples=60)
@given(
    centre=st.floats(-20, 20),
    spread=st.floats(0, 1.2),
    n=st.integers(1, 10),
    seed=st.integers(0, 1000),
)
def test_circular_mean_matches_brute_force(centre: float, spread: float, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    theta = centre + rng.uniform(-spread, spread, n)
    w = rng.uniform(0.1, 2.0, n)
    got = circular_mean(theta, w)
    assert 0.0 <= got <= TWO_PI  # < 2π: see test_circular_mean_is_below_two_pi
    assert circ_dist(got, brute_circular_mean(theta, w)) <= 2 * TWO_PI / 200_000 + 1e-9


def test_circular_mean_across_the_seam_and_equivariance() -> None:
    theta = np.array([TWO_PI - 0.1, 0.1, 0.0])
    assert circ_dist(circular_mean(theta, np.ones(3)), 0.0) < 1e-12
    rng = np.random.default_rng(9)
    t = rng.uniform(0, 1, 7)
    w = rng.uniform(0.5, 1.5, 7)
    for shift in (0.5, 3.0, -7.0, 100.0):
        assert circ_dist(circular_mean(t + shift, w), circular_mean(t, w) + shift) < 1e-9
    # Weights matter: a heavy reading pulls the mean towards it.
    heavy = circular_mean(np.array([0.0, 1.0]), np.array([1.0, 9.0]))
    assert circ_dist(heavy, 1.0) < circ_dist(heavy, 0.0)


def test_circular_mean_is_below_two_pi() -> None:
    got = circular_mean(np.array([-1e-17]), np.array([1.0]))
    assert 0.0 <= got < TWO_PI


def arc_of_three_sorted_copies(lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """The arc as the plain construction gives it: the three copies sorted together (3n)."""
    from localizer.core.angles import wrap_turn, wrap_turn_float

    width = hi - lo
    if not len(lo) or (width >= TWO_PI).any():
        return 0.0, TWO_PI
    start = wrap_turn(lo)
    end = start + width
    a3 = np.concatenate([start - TWO_PI, start, start + TWO_PI])
    b3 = np.concatenate([end - TWO_PI, end, end + TWO_PI])
    order = np.argsort(a3, kind="stable")
    a3, b3 = a3[order], b3[order]
    reach = np.maximum.accumulate(b3)
    gaps = np.where((reach[:-1] >= 0.0) & (reach[:-1] < TWO_PI), a3[1:] - reach[:-1], -np.inf)
    k = int(np.argmax(gaps))
    if not gaps[k] > 0:
        return 0.0, TWO_PI
    return wrap_turn_float(a3[k + 1]), max(float(reach[k] + TWO_PI - a3[k + 1]), 0.0)


@pytest.mark.parametrize("kind", ["spread", "near-seam", "tiny", "clustered"])
def test_heading_arc_sorts_once_and_gives_the_same_arc(kind: str) -> None:
    # One sort of the starts instead of the three copies: the shifted copies can tie where the
    # starts do not (rounding near 0 and 2π); the arc must still be the same, to the bit.
    rng = np.random.default_rng(["spread", "near-seam", "tiny", "clustered"].index(kind))
    seam = np.array([0.0, 1e-17, 5e-17, np.nextafter(TWO_PI, 0), 3.0, math.pi])
    for _ in range(2000):
        n = int(rng.integers(1, 40))
        if kind == "spread":
            lo, w = rng.uniform(-7, 13, n), rng.uniform(0, 0.5, n)
        elif kind == "near-seam":
            lo = rng.choice(seam, n) + rng.choice([0.0, 1e-16, -1e-16], n)
            w = rng.choice([0.0, 1e-16, 0.1, 1.0], n)
        elif kind == "tiny":
            lo, w = rng.uniform(0, 1e-15, n), rng.uniform(0, 1e-15, n)
        else:
            lo = rng.uniform(0, TWO_PI) + rng.normal(0, 1e-14, n)
            w = np.abs(rng.normal(0, 1e-14, n))
        assert heading_arc(lo, lo + w, True) == arc_of_three_sorted_copies(lo, lo + w)


@pytest.mark.parametrize("seed", range(4))
def test_nearest_first_is_the_stable_sort_s_first(seed: int) -> None:
    from localizer.ranges.hypotheses import nearest_first

    rng = np.random.default_rng(seed)
    for _ in range(300):
        n = int(rng.integers(0, 400))
        special = np.array([0.0, -0.0, 1.0, 2.0, np.inf, np.nan])
        dist = rng.choice(special, n) if seed % 2 else rng.uniform(0, 3, n)
        dist = np.where(rng.uniform(size=n) < 0.3, np.round(dist, 1), dist)  # ties
        idx = np.flatnonzero(rng.uniform(size=n) < 0.7)
        k = int(rng.integers(0, 40))
        want = idx[np.argsort(dist[idx], kind="stable")[:k]]
        assert nearest_first(dist, idx, k).tolist() == want.tolist()


def test_candidates_of_a_large_component_are_the_full_sort_s() -> None:
    from localizer.ranges import hypotheses

    rng = np.random.default_rng(7)
    for n in (10, 300, 2000):
        for share_inside in (0.0, 0.01, 0.5):
            centres = np.round(rng.uniform(0, 3, (n, 3)), 1)  # many ties in distance
            inside = rng.uniform(size=n) < share_inside
            mean = np.array([1.5, 1.5, 1.0])
            d_theta = np.abs((centres[:, 2] - mean[2] + np.pi) % TWO_PI - np.pi)
            dist = np.hypot(centres[:, 0] - mean[0], centres[:, 1] - mean[1]) + d_theta
            want = centres[np.lexsort((dist, ~inside))[: hypotheses._TRIES]].copy()
            want[:, 2] = np.mod(want[:, 2], TWO_PI)
            np.testing.assert_array_equal(hypotheses._candidates(centres, inside, dist), want)


@pytest.mark.parametrize("periodic", [False, True])
def test_labels_do_not_depend_on_the_threads(periodic: bool) -> None:
    # Enough boxes (and registrations) for the compiled sweep to split its cells over threads,
    # each into a forest of its own, merged at the end: the same labels as one thread and as
    # the numpy path. Small random boxes on a lattice make many components of many sizes.
    rng = np.random.default_rng(11)
    n = 160_000
    lo = np.floor(rng.uniform(0, 60, (n, 3)) * 8) / 8
    lo[:, 2] = lo[:, 2] % TWO_PI
    size = rng.choice(np.array([0.0625, 0.125, 0.25]), (n, 3))
    boxes = np.empty((n, 6))
    boxes[:, 0::2], boxes[:, 1::2] = lo, lo + size * rng.uniform(0.3, 1.0, (n, 1))
    boxes = boxes[np.lexsort(boxes.T[::-1])]
    one = label_touching(boxes, periodic, jobs=1)
    assert 1 < one.max() + 1 < n  # neither one component nor none touching
    for jobs in (2, 3):
        assert np.array_equal(label_touching(boxes, periodic, jobs=jobs), one)
    assert np.array_equal(numpy_labels(boxes, periodic), one)
