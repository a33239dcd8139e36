"""The exact single-pose check (localizer.ranges.pointcheck) against the brute-force checker.

``sector_hits`` decides per reading whether some facet meets its crown sector
at one pose; the brute-force checker (tests/bruteforce.py, facets sampled every
2 mm) brackets that answer: a reading it calls consistent in strict mode must be
hit, and one it calls inconsistent in loose mode must not be. The facet-grid path
(used for hypotheses on large maps) must give exactly the answers of the full one.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from localizer.core.scan import Scan
from localizer.geometry.distfield import FacetGrid
from localizer.ranges import pointcheck
from localizer.ranges.pointcheck import GAP_TIE, explain, pairs_per_pose, sector_hits, sector_pairs
from tests.support.bruteforce import Checker
from tests.support.randmaps import random_pose, random_room


def _random_scan(rng: np.random.Generator, n: int, with_mounts: bool) -> Scan:
    """Readings at random directions, ranges (some with no return), apertures and bounds."""
    ranges = rng.uniform(0.2, 6.0, n)
    ranges[rng.uniform(size=n) < 0.1] = np.inf
    mounts = rng.uniform(-0.3, 0.3, (n, 2)) if with_mounts else np.zeros((n, 2))
    half = rng.choice([0.002, 0.01, 0.1, 0.4, 1.2], n)
    err = rng.uniform(0.005, 0.3, n)
    return Scan(
        ranges, rng.uniform(-math.pi, math.pi, n), mounts, half, np.where(np.isfinite(ranges), err, np.nan)
    )


def _bounds(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
    delta = np.nan_to_num(scan.range_errors, nan=0.0)
    return np.maximum(scan.ranges - delta, 0.0), scan.ranges + delta


@pytest.mark.parametrize("seed", range(12))
def test_sector_hits_is_bracketed_by_the_brute_force_checker(seed: int) -> None:
    """Strictly consistent readings are hit; loosely inconsistent ones are not."""
    rng = np.random.default_rng(seed)
    room, free = random_room(rng, offset=25_000.0 if seed % 4 == 3 else 0.0)
    checker = Checker(room.facets)
    decided = 0
    for _ in range(4):
        pose = random_pose(rng, free)
        assert pose is not None
        scan = _random_scan(rng, 16, with_mounts=seed % 2 == 1)
        hit, gap = sector_hits(room.facets, scan, np.array(pose))
        finite = np.isfinite(scan.ranges)
        lo, hi = _bounds(scan)
        args = (np.array(pose), scan.mounts, scan.angles, scan.half_widths, lo, hi)
        strict = checker.consistent(*args, mode="strict") & finite
        loose = checker.consistent(*args, mode="loose") & finite
        got = hit.any(axis=1)
        assert np.all(got[strict]), "a reading the checker proves consistent was missed"
        assert not np.any(got[~loose]), "a reading the checker proves inconsistent was hit"
        assert not np.any(hit[~finite]), "a reading with no return matched a facet"
        assert np.all(np.isfinite(gap[hit])) and np.all(np.isinf(gap[~hit]))
        decided += int(strict.sum() + (~loose & finite).sum())
    assert decided > 0


@pytest.mark.parametrize("seed", range(10))
def test_the_facet_grid_gives_the_same_answers(seed: int) -> None:
    """With the facets bucketed (narrow and wide sectors, small and large cells), nothing changes."""
    rng = np.random.default_rng(100 + seed)
    # Many small facets: several rooms side by side, split into short pieces.
    pieces = []
    for k in range(3):
        room, free = random_room(rng, offset=6.0 * k)
        for ax, ay, bx, by in room.facets:
            cuts = np.linspace(0.0, 1.0, int(rng.integers(1, 6)) + 1)
            for s0, s1 in itertools.pairwise(cuts):
                pieces.append(
                    [ax + s0 * (bx - ax), ay + s0 * (by - ay), ax + s1 * (bx - ax), ay + s1 * (by - ay)]
                )
    facets = np.array(pieces)
    grid = FacetGrid.build(facets, float(rng.choice([0.5, 2.0, 4.0])))
    for _ in range(5):
        pose = random_pose(rng, free) or (6.0 * 2, 0.0, 0.3)
        scan = _random_scan(rng, 24, with_mounts=seed % 2 == 0)
        full_hit, full_gap = sector_hits(facets, scan, np.array(pose))
        grid_hit, grid_gap = sector_hits(facets, scan, np.array(pose), grid)
        assert np.array_equal(full_hit, grid_hit)
        assert np.array_equal(full_gap, grid_gap)
        assert np.array_equal(
            explain(facets, scan, np.array(pose))[0], explain(facets, scan, np.array(pose), grid)[0]
        )


@pytest.mark.parametrize("seed", range(6))
def test_explain_takes_the_best_hit_and_the_pair_count_is_bounded(seed: int) -> None:
    """Per reading the hit of least gap, the first facet among equals (the dense table's argmin);
    the pairs one pose builds never exceed ``pairs_per_pose``, with the grid or without."""
    rng = np.random.default_rng(200 + seed)
    room, free = random_room(rng)
    cuts = rng.uniform(size=(len(room.facets), 1))
    a, b = room.facets[:, :2], room.facets[:, 2:]
    mid = a + cuts * (b - a)
    # Each wall in two pieces, and the walls repeated: ties between equal facets happen.
    facets = np.concatenate([np.hstack([a, mid]), np.hstack([mid, b])])
    facets = np.concatenate([facets, facets])
    explained = 0
    for grid in (None, FacetGrid.build(facets, float(rng.choice([0.5, 2.0])))):
        for _ in range(4):
            pose = np.array(random_pose(rng, free) or (0.0, 0.0, 0.0))
            scan = _random_scan(rng, 30, with_mounts=seed % 2 == 0)
            hit, gap = sector_hits(facets, scan, pose, grid)
            # The lowest index among the gaps within GAP_TIE of the least (a corner's two facets).
            tied = gap <= gap.min(axis=1, keepdims=True) + GAP_TIE
            want = np.where(hit.any(axis=1), np.argmax(tied & hit, axis=1), -1)
            facet, ok = explain(facets, scan, pose, grid)
            np.testing.assert_array_equal(facet, want)
            np.testing.assert_array_equal(ok, hit.any(axis=1))
            explained += int(ok.sum())
            assert len(sector_pairs(facets, scan, pose, grid).reading) <= pairs_per_pose(facets, scan, grid)
    assert explained > 0


def test_most_near_bounds_the_pairs_of_a_point() -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        f = rng.uniform(-10, 10, (int(rng.integers(1, 200)), 4))
        grid = FacetGrid.build(f, float(rng.uniform(0.5, 3)))
        px, py = rng.uniform(-12, 12, 500), rng.uniform(-12, 12, 500)
        q, _ = grid.near(px, py, np.full(500, grid.cell))
        assert np.bincount(q, minlength=500).max() <= grid.most_near()


def test_no_facet_in_reach_matches_nothing() -> None:
    """A reading far shorter than every facet's distance is an outlier, with the grid or without."""
    facets = np.array([[5.0, -1.0, 5.0, 1.0]])
    scan = Scan(np.array([1.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.05]), np.array([0.05]))
    for grid in (None, FacetGrid.build(facets, 2.0)):
        facet, ok = explain(facets, scan, np.zeros(3), grid)
        assert facet.tolist() == [-1] and ok.tolist() == [False]
    far = Scan(np.array([5.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.05]), np.array([0.05]))
    assert explain(facets, far, np.zeros(3), FacetGrid.build(facets, 2.0))[0].tolist() == [0]


def test_a_reading_at_a_corner_is_explained_by_the_lower_facet_whatever_the_last_bits(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two walls meet where a narrow beam points: both explain the reading, their gaps differ by
    rounding only. The lower index is reported, in either order of the walls and for poses a few
    ulps apart (another machine's libm); by the least gap alone the choice follows the rounding."""
    corner = np.array([[2.0, -1.0, 2.0, 1.0], [2.0, 1.0, 3.0, 2.5]])  # meeting at (2, 1)
    pose = np.array([0.0, 0.0, math.atan2(1.0, 2.0)])
    narrow, bound = np.array([1e-12]), np.array([0.05])
    scan = Scan(np.array([math.hypot(2.0, 1.0)]), np.zeros(1), np.zeros((1, 2)), narrow, bound)
    rng = np.random.default_rng(3)
    poses = [pose + rng.integers(-8, 9, 3) * np.spacing(np.abs(pose) + 1.0) for _ in range(100)]
    for facets in (corner, corner[::-1].copy()):
        assert {int(explain(facets, scan, q)[0][0]) for q in poses} == {0}
    monkeypatch.setattr(pointcheck, "GAP_TIE", 0.0)
    assert int(explain(corner, scan, pose)[0][0]) == 1, "the gaps are equal here: this test shows nothing"
