"""The cell grid (ranges.cellgrid) and the heading contraction (sector.contract_theta), by brute force.

Every expected value is computed here independently of the code under test:
cell membership with exact rationals (:class:`fractions.Fraction`), beam counts
with plain bit arithmetic, and the beam-facet hits by intersecting rays with
the segment directly (checked again with mpmath before a violation is
reported).
"""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import mpmath as mp
import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from localizer.geometry.interval import Interval
from localizer.ranges import cellgrid
from localizer.ranges.sector import BeamTable, FacetTable, contract_theta, triple_frame

PROPS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FAST = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
G = 4
ALL64 = (1 << 64) - 1
TWO_PI = 2.0 * math.pi
# Heading tolerance of the contract_theta containment check (rad).
THETA_TOL = 1e-9
# A box as three sides [lo, hi] and a triple's enclosure as three intervals [a, b] (x, y, θ).
Side = tuple[float, float]
BoxCase = tuple[list[Side], list[Side]]


def cell_of(ix: int, iy: int, it: int) -> int:
    """The cell number of grid indices ``(ix, iy, iθ)``."""
    return ix + G * iy + G * G * it


def indices_of(c: int) -> tuple[int, int, int]:
    """The grid indices ``(ix, iy, iθ)`` of cell ``c``."""
    return c % G, (c // G) % G, c // (G * G)


def bits_of(mask: int) -> list[int]:
    """The cells whose bits are set in ``mask``."""
    return [c for c in range(G**3) if (mask >> c) & 1]


def closed_cells(lo: float, hi: float, p: Fraction) -> list[int]:
    """Indices ``k`` of the closed cells ``[lo + w k/4, lo + w (k+1)/4]`` (exact) that hold ``p``."""
    w = Fraction(hi) - Fraction(lo)
    if w == 0:
        return list(range(G))
    r = (p - Fraction(lo)) * G / w
    return [k for k in range(G) if k <= r <= k + 1]


# ---------------------------------------------------------------------------------------------------------
# Strategies


@st.composite
def box_side(draw: st.DrawFn) -> tuple[float, float]:
    """One side ``[lo, hi]`` of a box: near or far from the origin, wide, thin, a few ulps or degenerate."""
    lo = draw(
        st.one_of(
            st.floats(-100.0, 100.0),
            st.floats(24_990.0, 25_010.0),
            st.floats(-25_010.0, -24_990.0),
            st.sampled_from([0.0, 25_000.0, -1e-3, 1e-300]),
        )
    )
    kind = draw(st.sampled_from(["wide", "thin", "ulps", "turn"]))
    if kind == "wide":
        hi = lo + draw(st.floats(1e-3, 50.0))
    elif kind == "thin":
        hi = lo + draw(st.floats(1e-10, 1e-5))
    elif kind == "ulps":
        # A few ulps of a normal float (subnormal widths: see test_cells_hull_subnormal_width).
        lo = lo if abs(lo) >= 1e-300 else 1e-300
        hi = lo
        for _ in range(draw(st.integers(0, 12))):
            hi = float(np.nextafter(hi, math.inf))
    else:
        hi = lo + TWO_PI
    return lo, hi


@st.composite
def enclosure_side(draw: st.DrawFn, lo: float, hi: float) -> tuple[float, float]:
    """An enclosure ``[a, b]`` relative to a box side: inside, overlapping, outside, on cell
    boundaries, a point, empty (``a > b``) or unbounded."""
    w = hi - lo
    frac = st.one_of(
        st.floats(-0.5, 1.5),
        st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0]),
        st.floats(0.0, 1.0),
    )
    fa, fb = draw(frac), draw(frac)
    kind = draw(st.sampled_from(["sorted", "sorted", "sorted", "point", "empty", "inf_lo", "inf_hi", "abs"]))
    a, b = lo + fa * w, lo + fb * w
    if kind == "abs":  # absolute offsets, meaningful for degenerate or ulp-wide sides
        a = lo + draw(st.floats(-1e-9, 1e-9))
        b = a + draw(st.floats(0.0, 1e-9))
    elif kind == "point":
        b = a
    elif kind == "empty":
        a, b = max(a, b), min(a, b)
        if a == b:
            a = float(np.nextafter(b, math.inf))
    else:
        a, b = min(a, b), max(a, b)
        if kind == "inf_lo":
            a = -math.inf
        elif kind == "inf_hi":
            b = math.inf
    return a, b


@st.composite
def box_and_enclosure(draw: st.DrawFn) -> BoxCase:
    """A box (three sides) and an enclosure ``(x, y, θ)`` of a triple in it."""
    sides = [draw(box_side()) for _ in range(3)]
    enc = [draw(enclosure_side(lo, hi)) for lo, hi in sides]
    return sides, enc


def _as_arrays(cases: list[BoxCase]) -> tuple[np.ndarray, np.ndarray, tuple[Interval, Interval, Interval]]:
    """Boxes ``(N, 6)`` stored in reverse order (so that ``b`` is no identity), ``b`` and the enclosures."""
    n = len(cases)
    boxes = np.array([[v for side in sides for v in side] for sides, _ in cases[::-1]], dtype=float)
    b = np.arange(n)[::-1].copy()
    x, y, t = (
        Interval(np.array([c[1][d][0] for c in cases]), np.array([c[1][d][1] for c in cases]))
        for d in range(3)
    )
    return boxes, b, (x, y, t)


# ---------------------------------------------------------------------------------------------------------
# triple_cells


@PROPS
@given(
    st.lists(box_and_enclosure(), min_size=1, max_size=4),
    st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
)
def test_triple_cells_holds_every_point_of_the_enclosure(cases: list[BoxCase], ts: list[float]) -> None:
    """Each point of enclosure ∩ box sets the bit of every closed cell that holds it; empty enclosures: 0."""
    boxes, b, enc = _as_arrays(cases)
    masks = cellgrid.triple_cells(boxes, b, enc)
    assert masks.dtype == np.uint64 and masks.shape == (len(cases),)
    for k, (sides, enclosure) in enumerate(cases):
        mask = int(masks[k])
        if any(not (a <= c) for a, c in enclosure):
            assert mask == 0, f"empty enclosure {enclosure} gave mask {mask:#x}"
            continue
        # Exact sample points of enclosure ∩ box, per dimension: its ends and a few inside.
        per_dim: list[list[Fraction]] = []
        for (lo, hi), (a, c) in zip(sides, enclosure, strict=True):
            s_lo = max(Fraction(lo), Fraction(a)) if math.isfinite(a) else Fraction(lo)
            s_hi = min(Fraction(hi), Fraction(c)) if math.isfinite(c) else Fraction(hi)
            if s_lo > s_hi:
                break
            pts = {s_lo, s_hi, (s_lo + s_hi) / 2}
            pts.update(s_lo + (s_hi - s_lo) * Fraction(t) for t in ts)
            per_dim.append(sorted(pts))
        else:
            for p in itertools.product(*per_dim):
                ks = [closed_cells(lo, hi, pd) for (lo, hi), pd in zip(sides, p, strict=True)]
                for ix, iy, it in itertools.product(*ks):
                    c = cell_of(ix, iy, it)
                    assert (mask >> c) & 1, (
                        f"point {[float(v) for v in p]} in cell {c} (indices {ix, iy, it}) of box {sides}, "
                        f"enclosure {enclosure}: mask {mask:#018x} misses it"
                    )


@FAST
@given(
    st.lists(
        st.tuples(box_side(), st.integers(0, G - 1), st.floats(0.02, 0.98), st.floats(0.02, 0.98)),
        min_size=3,
        max_size=3,
    ),
)
def test_triple_cells_single_cell_interior_sets_one_bit(dims: list[tuple[Side, int, float, float]]) -> None:
    """An enclosure strictly inside one cell's interior (by a margin) sets exactly that cell's bit."""
    sides, enc_lo, enc_hi, ks = [], [], [], []
    for (lo, hi), k, f1, f2 in dims:
        fa, fb = min(f1, f2), max(f1, f2)
        w = hi - lo
        a, c = lo + w * (k + fa) / G, lo + w * (k + fb) / G
        # The float enclosure must stay well inside cell k (exactly, in cell widths).
        assume(w > 0 and a <= c)
        r_a = (Fraction(a) - Fraction(lo)) * G / (Fraction(hi) - Fraction(lo))
        r_c = (Fraction(c) - Fraction(lo)) * G / (Fraction(hi) - Fraction(lo))
        assume(k + Fraction(1, 100) <= r_a and r_c <= k + 1 - Fraction(1, 100))
        sides.append((lo, hi))
        enc_lo.append(a)
        enc_hi.append(c)
        ks.append(k)
    boxes = np.array([[v for s in sides for v in s]])
    x, y, t = (Interval(np.array([enc_lo[d]]), np.array([enc_hi[d]])) for d in range(3))
    mask = int(cellgrid.triple_cells(boxes, np.array([0]), (x, y, t))[0])
    assert mask == 1 << cell_of(*ks), f"{mask:#x} != cell {cell_of(*ks)}"


def test_triple_cells_whole_box_is_all_cells() -> None:
    """The box itself as enclosure reaches all 64 cells; one beyond its x_hi face at most the last x layer."""
    boxes = np.array([[24_999.5, 25_000.5, -3.0, 4.0, 0.0, TWO_PI]])
    x, y, t = (Interval(boxes[:, 2 * d], boxes[:, 2 * d + 1]) for d in range(3))
    assert int(cellgrid.triple_cells(boxes, np.array([0]), (x, y, t))[0]) == ALL64
    # A metre past the x_hi face: no point of the box, so any mask is safe, but none beyond x index 3.
    out = (Interval(np.array([25_001.5]), np.array([25_002.0])), y, t)
    mask = int(cellgrid.triple_cells(boxes, np.array([0]), out)[0])
    assert all(indices_of(c)[0] == G - 1 for c in bits_of(mask))


# ---------------------------------------------------------------------------------------------------------
# surviving_cells


def _brute_surviving(
    n_boxes: int, n_beams: int, b: np.ndarray, i: np.ndarray, masks: np.ndarray, full: np.ndarray, q: int
) -> list[int]:
    """Per box, the cells reached by at least ``q`` beams, counted one beam and one cell at a time."""
    reach = [[0] * n_beams for _ in range(n_boxes)]
    for bb, ii, m in zip(b.tolist(), i.tolist(), masks.tolist(), strict=True):
        reach[bb][ii] |= int(m)
    out = []
    for bb in range(n_boxes):
        pair = [ALL64 if full[bb, ii] else reach[bb][ii] for ii in range(n_beams)]
        result = 0
        for c in range(G**3):
            if sum((p >> c) & 1 for p in pair) >= q:
                result |= 1 << c
        out.append(result)
    return out


# n_boxes, n_beams, b, i, masks, full, q
CountCase = tuple[int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]


@st.composite
def count_instance(draw: st.DrawFn) -> CountCase:
    """A small random instance of surviving_cells: some boxes have no triples, some have many beams."""
    n_boxes = draw(st.integers(1, 4))
    n_beams = draw(st.one_of(st.integers(1, 6), st.integers(250, 300)))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    p_full = draw(st.sampled_from([0.0, 0.3, 0.9]))
    full = rng.random((n_boxes, n_beams)) < p_full
    # Boxes that get triples (the others only have full pairs or nothing).
    with_triples = rng.random(n_boxes) < 0.7
    n_tri = int(rng.integers(0, 3 * n_beams + 1)) if with_triples.any() else 0
    owners = np.flatnonzero(with_triples)
    b = rng.choice(owners, n_tri) if n_tri else np.zeros(0, dtype=np.int64)
    i = rng.integers(0, n_beams, n_tri)
    density = draw(st.sampled_from([0.05, 0.5, 0.95]))
    bits = rng.random((n_tri, 64)) < density
    masks = np.array([sum(1 << c for c in range(64) if row[c]) for row in bits], dtype=np.uint64)
    if n_tri:  # a few special masks
        masks[rng.random(n_tri) < 0.1] = np.uint64(ALL64)
        masks[rng.random(n_tri) < 0.1] = np.uint64(0)
    q = draw(st.one_of(st.integers(0, n_beams + 1), st.sampled_from([n_beams, n_beams - 1, 256, 255, 257])))
    return n_boxes, n_beams, b.astype(np.int64), i.astype(np.int64), masks, full, max(q, 0)


@PROPS
@given(count_instance())
def test_surviving_cells_matches_brute_force_count(inst: CountCase) -> None:
    """A cell survives iff at least q beams reach it (a triple's mask bit, or a full pair), per box."""
    n_boxes, n_beams, b, i, masks, full, q = inst
    got = cellgrid.surviving_cells(n_boxes, n_beams, b, i, masks, full, q)
    expected = _brute_surviving(n_boxes, n_beams, b, i, masks, full, q)
    assert [int(v) for v in got] == expected


def test_surviving_cells_many_beams_in_chunks() -> None:
    """Thousands of beams (counts past 255 and 65535 per cell) and enough boxes to need several chunks."""
    rng = np.random.default_rng(7)
    n_boxes, n_beams = 40, 70_000
    full = rng.random((n_boxes, n_beams)) < 0.95
    n_tri = 5_000
    b = rng.integers(0, n_boxes, n_tri)
    i = rng.integers(0, n_beams, n_tri)
    masks = rng.integers(0, 2**63, n_tri, dtype=np.int64).astype(np.uint64) << np.uint64(1)
    # Count per box per cell with plain bit tests: full pairs plus the pairs reached only by triples.
    reach = np.zeros((n_boxes, n_beams), dtype=object)
    for bb, ii, m in zip(b.tolist(), i.tolist(), masks.tolist(), strict=True):
        reach[bb, ii] |= int(m)
    counts = np.zeros((n_boxes, G**3), dtype=np.int64)
    n_full = full.sum(axis=1)
    for bb in range(n_boxes):
        partial = [int(reach[bb, ii]) for ii in np.flatnonzero(~full[bb]) if reach[bb, ii]]
        for c in range(G**3):
            counts[bb, c] = n_full[bb] + sum((p >> c) & 1 for p in partial)
    assert counts.max() > 65_535
    for q in (int(np.median(counts)), int(counts.min()), int(counts.max()), 256):
        got = cellgrid.surviving_cells(n_boxes, n_beams, b, i, masks, full, q)
        expected = [sum(1 << c for c in range(G**3) if counts[bb, c] >= q) for bb in range(n_boxes)]
        assert [int(v) for v in got] == expected, q


# ---------------------------------------------------------------------------------------------------------
# cells_hull


mask_strategy = st.one_of(
    st.integers(1, ALL64),
    st.lists(st.integers(0, G**3 - 1), min_size=1, max_size=5).map(lambda cs: sum({1 << c for c in cs})),
    st.tuples(*[st.tuples(st.integers(0, G - 1), st.integers(0, G - 1))] * 3).map(
        lambda r: sum(
            1 << cell_of(ix, iy, it)
            for ix in range(min(r[0]), max(r[0]) + 1)
            for iy in range(min(r[1]), max(r[1]) + 1)
            for it in range(min(r[2]), max(r[2]) + 1)
        )
    ),
)


@PROPS
@given(
    st.lists(st.tuples(st.tuples(box_side(), box_side(), box_side()), mask_strategy), min_size=1, max_size=4)
)
def test_cells_hull_contains_cells_inside_frame(cases: list[tuple[tuple[Side, Side, Side], int]]) -> None:
    """The hull holds every cell of the mask (exact corners), lies in the frame, reaches the frame where the
    cells do, and is not much wider than the cells' exact hull."""
    frames = np.array([[v for side in sides for v in side] for sides, _ in cases], dtype=float)
    cells = np.array([m for _, m in cases], dtype=np.uint64)
    out = cellgrid.cells_hull(frames, cells)
    assert out.shape == frames.shape
    for k, (sides, mask) in enumerate(cases):
        cs = bits_of(mask)
        for d, (lo, hi) in enumerate(sides):
            flo, fhi = Fraction(lo), Fraction(hi)
            w = fhi - flo
            o_lo, o_hi = Fraction(float(out[k, 2 * d])), Fraction(float(out[k, 2 * d + 1]))
            assert flo <= o_lo <= o_hi <= fhi, (sides, mask, out[k])
            idx = [indices_of(c)[d] for c in cs]
            ex_lo, ex_hi = flo + w * min(idx) / G, flo + w * (max(idx) + 1) / G
            assert o_lo <= ex_lo and ex_hi <= o_hi, (d, sides, mask, out[k])
            if min(idx) == 0:
                assert o_lo == flo
            if max(idx) == G - 1:
                assert o_hi == fhi
            # Outward rounding only: far below a millionth of the cell or a few ulps.
            slack = (
                w * Fraction(1, 10**6) + Fraction(abs(lo) + abs(hi)) * Fraction(2) ** -46 + Fraction(1e-300)
            )
            assert ex_lo - o_lo <= slack and o_hi - ex_hi <= slack, (d, sides, mask, out[k])


def test_cells_hull_subnormal_width() -> None:
    """A frame side of one subnormal ulp: the hull of its lowest cell still holds the real cell."""
    frame = np.array([[0.0, 1.0, 0.0, 1.0, 0.0, 5e-324]])
    out = cellgrid.cells_hull(frame, np.array([1], dtype=np.uint64))
    cell_hi = Fraction(5e-324) / G  # cell 0 of the θ side, exactly
    assert Fraction(float(out[0, 5])) >= cell_hi, out[0]


# ---------------------------------------------------------------------------------------------------------
# halves


@PROPS
@given(
    st.lists(
        st.tuples(
            st.one_of(mask_strategy, st.just(0), st.just(ALL64)),
            st.tuples(st.booleans(), st.booleans(), st.booleans()),
        ),
        min_size=1,
        max_size=6,
    )
)
def test_halves_partition_parent_cells(cases: list[tuple[int, tuple[bool, bool, bool]]]) -> None:
    """Children partition their parent's cells into non-empty halves of every splittable dimension, sorted."""
    p = len(cases)
    frames = np.tile(np.array([0.0, 1.0, 0.0, 1.0, 0.0, 1.0]), (p, 1))
    cells = np.array([m for m, _ in cases], dtype=np.uint64)
    splittable = np.array([s for _, s in cases], dtype=bool)
    parent, octant, child = cellgrid.halves(frames, cells, splittable)
    assert len(parent) == len(octant) == len(child)
    assert np.all(np.diff(parent) >= 0), "parents not sorted"
    for r, (mask, split) in enumerate(cases):
        rows = np.flatnonzero(parent == r)
        kids = [int(child[k]) for k in rows]
        octs = [int(octant[k]) for k in rows]
        assert len(kids) <= 2 ** sum(split)
        assert len(set(octs)) == len(octs), "one octant twice"
        union = 0
        for kid, o in zip(kids, octs, strict=True):
            assert kid != 0, "empty child"
            assert union & kid == 0, "children overlap"
            union |= kid
            for d in range(3):
                halves_used = {indices_of(c)[d] // 2 for c in bits_of(kid)}
                if split[d]:
                    assert halves_used == {(o >> d) & 1}, (r, d, o, f"{kid:#x}")
                else:
                    assert (o >> d) & 1 == 0
        assert union == mask, f"{union:#x} != {mask:#x}"


# ---------------------------------------------------------------------------------------------------------
# contract_theta


@st.composite
def sector_case(draw: st.DrawFn) -> dict:
    """One facet, a box of poses near it, one beam (mount at the origin) and a radius interval."""
    offset = draw(st.sampled_from([0.0, 0.0, 0.0, 25_000.0, -1_000.0]))
    ax = offset + draw(st.floats(-5.0, 5.0))
    ay = offset + draw(st.floats(-5.0, 5.0))
    length = draw(st.floats(0.05, 8.0))
    at = draw(st.floats(-math.pi, math.pi))
    bx, by = ax + length * math.cos(at), ay + length * math.sin(at)
    # Box centre in the facet frame: along it (possibly past its ends), in front of or (a bit) behind it.
    u = draw(st.floats(-1.0, 2.0)) * length
    v = draw(st.one_of(st.floats(-0.5, 4.0), st.floats(0.0, 0.05)))
    cx = ax + u * math.cos(at) - v * math.sin(at)
    cy = ay + u * math.sin(at) + v * math.cos(at)
    size = st.one_of(st.floats(1e-4, 1e-2), st.floats(1e-2, 1.0))
    hx, hy = draw(size), draw(size)
    th_w = draw(st.one_of(st.floats(0.01, 0.3), st.floats(0.3, 7.0)))
    alpha = draw(st.floats(-TWO_PI, TWO_PI))
    gamma = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.1)))
    # A range near the distance from the box centre to some point of the facet, and (mostly) headings that
    # aim the beam near it, so that hits are common; the heading interval starts anywhere in [0, 2π].
    s0 = draw(st.floats(0.0, 1.0))
    px, py = ax + s0 * (bx - ax), ay + s0 * (by - ay)
    dist = math.hypot(px - cx, py - cy)
    if draw(st.booleans()):
        aim = math.atan2(py - cy, px - cx) - alpha
        th_lo = (aim - draw(st.floats(-0.2, 1.2)) * th_w) % TWO_PI
    else:
        th_lo = draw(st.floats(0.0, TWO_PI))
    d = max(dist * draw(st.one_of(st.floats(0.97, 1.03), st.floats(0.7, 1.3))), draw(st.floats(0.0, 0.3)))
    # (A zero-width rho would leave no float hit to sample.)
    delta = draw(st.one_of(st.floats(1e-6, 1e-3), st.floats(1e-3, 0.3)))
    return {
        "facet": (ax, ay, bx, by),
        "box": (cx - hx, cx + hx, cy - hy, cy + hy, th_lo, th_lo + th_w),
        "alpha": alpha,
        "gamma": gamma,
        "rho": (max(d - delta, 0.0), d + delta),
        "seed": draw(st.integers(0, 2**32 - 1)),
    }


def _contract(case: dict) -> tuple[float, float]:
    """contract_theta's interval for the case's single triple."""
    facets = FacetTable.from_facets(np.array([case["facet"]]))
    beams = BeamTable.from_arrays(
        np.zeros((1, 2)),
        np.array([case["alpha"]]),
        np.array([case["gamma"]]),
        np.array([case["rho"][0]]),
        np.array([case["rho"][1]]),
    )
    box = np.array([case["box"]])
    idx = np.zeros(1, dtype=np.int64)
    frame = triple_frame(box, beams, facets, idx, idx, idx)
    t = contract_theta(frame, beams, facets, idx, idx, Interval(beams.rho_lo, beams.rho_hi))
    return float(t.lo[0]), float(t.hi[0])


def _ray_hits(case: dict, x: np.ndarray, y: np.ndarray, theta: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Mask of poses whose ray ``θ + α + e`` from ``(x, y)`` meets the facet from its left, radius in rho."""
    ax, ay, bx, by = case["facet"]
    ex, ey = bx - ax, by - ay
    phi = theta + case["alpha"] + e
    dx, dy = np.cos(phi), np.sin(phi)
    wx, wy = x - ax, y - ay
    side = ex * wy - ey * wx  # > 0: sensor left of A → B, the reflecting side
    denom = dx * ey - dy * ex  # cross(d, B − A)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((ax - x) * ey - (ay - y) * ex) / denom  # T + t d = A + s (B − A)
        s = (dx * wy - dy * wx) / denom
    rho_lo, rho_hi = case["rho"]
    return (side > 0) & (denom != 0) & (s >= 0) & (s <= 1) & (t >= rho_lo) & (t <= rho_hi)


def _exact_hit(case: dict, x: float, y: float, theta: float, e: float) -> bool:
    """The same hit test at 50 digits (the pose, the beam offset and the facet are exact floats)."""
    with mp.workdps(50):
        ax, ay, bx, by = (mp.mpf(v) for v in case["facet"])
        x_, y_ = mp.mpf(x), mp.mpf(y)
        phi = mp.mpf(theta) + mp.mpf(case["alpha"]) + mp.mpf(e)
        dx, dy = mp.cos(phi), mp.sin(phi)
        ex, ey = bx - ax, by - ay
        side = ex * (y_ - ay) - ey * (x_ - ax)
        denom = dx * ey - dy * ex
        if side <= 0 or denom == 0:
            return False
        t = ((ax - x_) * ey - (ay - y_) * ex) / denom
        s = (dx * (y_ - ay) - dy * (x_ - ax)) / denom
        return bool(0 <= s <= 1 and mp.mpf(case["rho"][0]) <= t <= mp.mpf(case["rho"][1]))


def _hit_samples(case: dict, n: int = 5000) -> tuple[np.ndarray, ...]:
    """Poses and beam offsets ``(x, y, θ, e)`` of the box whose ray hits the facet at a radius in rho.

    Half are drawn uniformly over the box; half are aimed: a sensor position, a radius in rho, the facet
    point at that radius (if any), the heading that points the beam there shifted by whole turns into the
    box. Both are kept only if the direct ray-segment intersection confirms the hit.
    """
    rng = np.random.default_rng(case["seed"])
    x_lo, x_hi, y_lo, y_hi, th_lo, th_hi = case["box"]
    gamma = case["gamma"]

    def between(lo: float, hi: float, k: int) -> np.ndarray:
        """Uniform in ``[lo, hi]``, each end taken a fifth of the time (the extreme hits are there)."""
        a = rng.uniform(lo, hi, k)
        a[rng.random(k) < 0.2] = lo
        a[rng.random(k) < 0.2] = hi
        return a

    def offsets(k: int) -> np.ndarray:
        return between(-gamma, gamma, k)

    # Uniform over the box (with its faces).
    x, y = between(x_lo, x_hi, n), between(y_lo, y_hi, n)
    theta = rng.uniform(th_lo, th_hi, n)
    theta[rng.random(n) < 0.05] = th_lo
    theta[rng.random(n) < 0.05] = th_hi
    e = offsets(n)
    # Aimed at the facet.
    ax, ay, bx, by = case["facet"]
    length = math.hypot(bx - ax, by - ay)
    cx, cy = (bx - ax) / length, (by - ay) / length
    x2, y2 = between(x_lo, x_hi, n), between(y_lo, y_hi, n)
    u = (x2 - ax) * cx + (y2 - ay) * cy
    v = (y2 - ay) * cx - (x2 - ax) * cy
    r = between(case["rho"][0], case["rho"][1], n)
    with np.errstate(invalid="ignore"):
        up = u + rng.choice([-1.0, 1.0], n) * np.sqrt(r * r - v * v)
    # Else an end point of the facet or any point of it (the hit test decides whether the radius fits).
    pick = rng.random(n)
    up = np.where(pick < 0.25, rng.choice([0.0, length], n), up)
    up = np.where(pick > 0.85, rng.uniform(0.0, length, n), up)
    up = np.clip(up, 0.0, length)  # clipped points still lie on the facet
    px, py = ax + up * cx, ay + up * cy
    e2 = offsets(n)
    t0 = np.arctan2(py - y2, px - x2) - case["alpha"] - e2
    theta2 = t0 + TWO_PI * np.ceil((th_lo - t0) / TWO_PI)
    keep = np.isfinite(theta2) & (theta2 >= th_lo) & (theta2 <= th_hi)
    x = np.concatenate([x, x2[keep]])
    y = np.concatenate([y, y2[keep]])
    theta = np.concatenate([theta, theta2[keep]])
    e = np.concatenate([e, e2[keep]])
    hit = _ray_hits(case, x, y, theta, e)
    return x[hit], y[hit], theta[hit], e[hit]


def _violations(case: dict) -> tuple[tuple[float, float], list[tuple[float, float, float, float]], int]:
    """The contracted interval, the confirmed hits whose heading lies outside it, and the number of hits."""
    lo, hi = _contract(case)
    x, y, theta, e = _hit_samples(case)
    out = (theta < lo - THETA_TOL) | (theta > hi + THETA_TOL)
    bad = [
        (float(a), float(b), float(c), float(d))
        for a, b, c, d in zip(x[out], y[out], theta[out], e[out], strict=True)
    ]
    bad = [p for p in bad[:20] if _exact_hit(case, *p)]
    return (lo, hi), bad, len(theta)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sector_case())
def test_contract_theta_keeps_every_hit_heading(case: dict) -> None:
    """Every heading of the box at which some pose's ray (offset |e| ≤ γ) meets the facet from its reflecting
    side at a radius in rho lies in contract_theta's interval (within 1e-9 rad)."""
    (lo, hi), bad, _ = _violations(case)
    assert not bad, f"interval [{lo!r}, {hi!r}] misses hits (x, y, θ, e) {bad[:3]} for case {case}"
    th_lo, th_hi = case["box"][4:]
    if lo <= hi:
        assert th_lo <= lo and hi <= th_hi, "not inside the box's headings"


def test_contract_theta_sweep_finds_hits() -> None:
    """The brute-force check above is not vacuous: random cases have hits, and none is missed."""
    with_hits = 0
    total = 0
    for case in _seeded_cases(60):
        (lo, hi), bad, n_hits = _violations(case)
        assert not bad, f"interval [{lo!r}, {hi!r}] misses hits {bad[:3]} for case {case}"
        total += 1
        with_hits += n_hits > 0
    assert with_hits >= total // 3, f"only {with_hits} of {total} cases had hits"


def _seeded_cases(n: int) -> list[dict]:
    """Cases of the same family as :func:`sector_case`, from a fixed numpy generator."""
    rng = np.random.default_rng(2024)
    cases = []
    for _ in range(n):
        ax, ay = rng.uniform(-5, 5, 2)
        length = rng.uniform(0.05, 8.0)
        at = rng.uniform(-math.pi, math.pi)
        bx, by = ax + length * math.cos(at), ay + length * math.sin(at)
        u, v = rng.uniform(-0.2, 1.2) * length, rng.uniform(0.0, 3.0)
        cx, cy = ax + u * math.cos(at) - v * math.sin(at), ay + u * math.sin(at) + v * math.cos(at)
        hx, hy = 10 ** rng.uniform(-4, 0, 2)
        th_lo, th_w = rng.uniform(0, TWO_PI), 10 ** rng.uniform(-2, math.log10(7.0))
        s0 = rng.uniform()
        px, py = ax + s0 * (bx - ax), ay + s0 * (by - ay)
        dist = math.hypot(px - cx, py - cy)
        d, delta = dist * rng.uniform(0.9, 1.1), rng.uniform(1e-6, 0.2)
        alpha = float(rng.uniform(-TWO_PI, TWO_PI))
        if rng.uniform() < 0.5:  # headings around the one that aims the beam at the facet
            th_lo = (math.atan2(py - cy, px - cx) - alpha - rng.uniform(0, th_w)) % TWO_PI
        cases.append(
            {
                "facet": (ax, ay, bx, by),
                "box": (cx - hx, cx + hx, cy - hy, cy + hy, th_lo, th_lo + th_w),
                "alpha": alpha,
                "gamma": float(rng.uniform(0, 0.1)),
                "rho": (max(d - delta, 0.0), d + delta),
                "seed": int(rng.integers(2**32)),
            }
        )
    return cases


def test_contract_theta_is_useful() -> None:
    """Where few headings see the facet at the measured range, the interval is much narrower than the box."""
    # The doctest's case: 1.6 rad of headings, the beam must point nearly straight down.
    doc = {
        "facet": (-1.0, 0.0, 1.0, 0.0),
        "box": (-0.01, 0.01, 0.99, 1.01, -math.pi / 2 - 0.8, -math.pi / 2 + 0.8),
        "alpha": 0.0,
        "gamma": 0.01,
        "rho": (0.99, 1.01),
        "seed": 1,
    }
    lo, hi = _contract(doc)
    assert lo <= -math.pi / 2 <= hi and hi - lo < 0.5
    # A full turn of headings, 2 m above a 1 m facet (far from the origin): under 0.8 rad is left.
    turn = {
        "facet": (25_000.0, 100.0, 25_001.0, 100.0),
        "box": (25_000.49, 25_000.51, 101.99, 102.01, 0.0, TWO_PI),
        "alpha": 0.3,
        "gamma": 0.05,
        "rho": (1.99, 2.01),
        "seed": 2,
    }
    lo, hi = _contract(turn)
    assert lo <= 1.5 * math.pi - 0.3 <= hi and hi - lo < 0.8
    # The heading range found by brute force is inside, and not far inside.
    _, _, theta, _ = _hit_samples(turn, 20_000)
    assert len(theta) > 100
    assert lo - THETA_TOL <= theta.min() and theta.max() <= hi + THETA_TOL
    assert (hi - lo) < 2.0 * (theta.max() - theta.min())
