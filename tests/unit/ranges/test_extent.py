"""Component extents: many small components at once give each one's numbers, to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from localizer.core.angles import TWO_PI, wrap_turn, wrap_turn_float
from localizer.ranges.extent import SMALL_COMPONENT, component_extents, extent, heading_arcs, weighted_centre
from localizer.ranges.paving import Paving, SolveStats


def _paving(rng: np.random.Generator, n: int, periodic: bool) -> Paving:
    """``n`` boxes of very different sizes, some flat, headings anywhere on the line and near the seam."""
    lo = rng.uniform(-5, 5, (n, 3)) * 10.0 ** rng.integers(-3, 2, (n, 1))
    lo[:, 2] = rng.choice([rng.uniform(-10, 10), -1e-17, TWO_PI - 1e-3, 0.0], n)
    width = rng.exponential(1.0, (n, 3)) * 10.0 ** rng.integers(-12, 1, (n, 3))
    width[rng.random((n, 3)) < 0.05] = 0.0  # flat boxes: zero volume
    width[rng.random(n) < 0.03, 2] = TWO_PI  # a whole turn
    boxes = np.empty((n, 6))
    boxes[:, 0::2], boxes[:, 1::2] = lo, lo + width
    domain = np.array([[-1e3, 1e3], [-1e3, 1e3], [0.0, TWO_PI]])
    return Paving(boxes, rng.random(n) < 0.4, domain, periodic, SolveStats())


def _groups(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """A random partition of ``range(n)`` into groups of 1 to 2 SMALL_COMPONENT + 2 boxes, ascending."""
    order = rng.permutation(n)
    groups, k = [], 0
    while k < n:
        size = int(rng.integers(1, 2 * SMALL_COMPONENT + 3))
        groups.append(np.sort(order[k : k + size]))
        k += size
    return groups


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("periodic", [True, False])
def test_component_extents_are_each_components_own(seed: int, periodic: bool) -> None:
    rng = np.random.default_rng(seed)
    paving = _paving(rng, int(rng.integers(1, 400)), periodic)
    vol = paving.volumes
    groups = _groups(rng, len(paving.boxes))
    extents, centres = component_extents(paving, vol, groups)
    assert len(extents) == len(groups) and centres.shape == (len(groups), 3)
    for sel, got, centre in zip(groups, extents, centres, strict=True):
        assert got == extent(paving, vol, sel)
        want = weighted_centre(0.5 * (paving.boxes[sel, 0::2] + paving.boxes[sel, 1::2]), vol[sel])
        assert centre.tobytes() == want.tobytes()


def test_component_extents_sum_a_mask_like_the_component() -> None:
    # Numbers whose sum depends on the order they are added in: a row sum with the
    # boundary boxes' volumes zeroed must still be the inside boxes' own sum.
    boxes = np.array([[0.0, 1.0, 0.0, 1.0, 0.0, w] for w in [1e-16, 1.0, 1e-16, 1e-16, 1e-16, 3.0, 1e-16]])
    inside = np.array([True, True, False, True, True, False, True])
    paving = Paving(boxes, inside, np.array([[0, 1], [0, 1], [0, TWO_PI]]), True, SolveStats())
    vol = paving.volumes
    for k in range(1, len(boxes) + 1):
        sel = np.arange(k)
        (got,), _ = component_extents(paving, vol, [sel])
        assert got.inside_volume == float(vol[sel][inside[sel]].sum())
        assert got.volume == float(vol[sel].sum())


@pytest.mark.parametrize("seed", range(20))
def test_heading_arcs_do_not_depend_on_the_order_of_the_intervals(seed: int) -> None:
    """The arcs of intervals with many equal starts (coarse decimals, across the seam) are the same
    whatever order the intervals come in: the sort of their starts need not be stable."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        m = int(rng.integers(1, 40))
        lo = np.round(rng.uniform(-7, 13, size=(3, m)), int(rng.integers(0, 3)))
        hi = lo + np.round(rng.uniform(0, 1.5, size=(3, m)), 1)
        shuffled = rng.permuted(np.tile(np.arange(m), (3, 1)), axis=1)
        arcs = heading_arcs(lo, hi, True)
        again = heading_arcs(np.take_along_axis(lo, shuffled, 1), np.take_along_axis(hi, shuffled, 1), True)
        assert [tuple(map(float, a)) for a in arcs] == [tuple(map(float, a)) for a in again]


def _arc_by_merging(lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """The arc by the definition, in plain Python: the intervals (three copies of the circle on
    the line) merged in order of their starts, the largest gap left with its left end in
    [0, 2π) (the first of equal ones along the line), the arc from its right end round to its left."""
    starts = [float(v) for v in wrap_turn(lo)]
    widths = [float(b - a) for a, b in zip(lo.tolist(), hi.tolist(), strict=True)]
    if any(w >= TWO_PI for w in widths):
        return 0.0, TWO_PI
    line = sorted((s + shift, s + w + shift) for s, w in zip(starts, widths, strict=True)
                  for shift in (-TWO_PI, 0.0, TWO_PI))
    best = None
    reach = line[0][1]
    for a, b in line[1:]:
        if a > reach and 0.0 <= reach < TWO_PI and (best is None or a - reach > best[0]):
            best = (a - reach, a, reach)
        reach = max(reach, b)
    if best is None:
        return 0.0, TWO_PI
    _, right, left = best
    return wrap_turn_float(right), max(left + TWO_PI - right, 0.0)


@pytest.mark.parametrize("seed", range(10))
def test_heading_arcs_are_the_merged_intervals_largest_gap_to_the_last_bit(seed: int) -> None:
    """Starts and ends sorted apart find the same gap as merging the intervals, the same floats:
    random decimals, coarse grids with many equal ends and starts, equal gaps half a turn apart."""
    rng = np.random.default_rng(seed)
    for trial in range(60):
        m = int(rng.integers(1, 50))
        if trial % 3 == 0:
            lo = rng.uniform(-7, 13, size=(2, m))
            hi = lo + rng.uniform(0, 0.9, size=(2, m))
        elif trial % 3 == 1:
            lo = rng.integers(-8, 40, size=(2, m)) * (TWO_PI / 32)
            hi = lo + rng.integers(0, 4, size=(2, m)) * (TWO_PI / 32)
        else:
            centre = rng.integers(0, 2, size=(2, m)) * np.pi
            lo, hi = centre - 0.25, centre + 0.25
        arcs = heading_arcs(lo, hi, True)
        assert [tuple(map(float, a)) for a in arcs] == [_arc_by_merging(lo[r], hi[r]) for r in range(2)]
