"""The examples of Meizel et al. (2002) shipped in maps/ and datasets/.

Each scan was made with `localize simulate` at a known pose (see the README);
the paving must contain that pose, and the number of hypotheses must be what
the geometry says: one for different corridor widths, two for equal widths
(the map is symmetric under a half turn about (2, 1.25)), and for the open
hall, tolerant of 16 outliers, a pose among many candidates.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localizer.core.bounds import Domain
from localizer.core.scan import BeamDefaults
from localizer.io.load import load_map, load_scan
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import localize_ranges

ROOT = Path(__file__).resolve().parents[1]
PAPER_DOMAIN = Domain((-0.5, 4.5), (-0.5, 3.0))
TRUTH = np.array([1.0, 1.2, math.radians(20)])


def _solve(stem: str, domain: Domain, outliers: int = 0):
    m = load_map(ROOT / "maps" / f"{stem}.yaml")
    scan = load_scan(str(ROOT / "datasets" / f"{stem}.csv"), BeamDefaults())
    return localize_ranges(m, scan, domain, SiviaOptions(outliers=outliers))


def _hypothesis_of(result, pose: np.ndarray) -> int:
    """Index of the hypothesis whose boxes contain ``pose`` (-1 if none)."""
    pav = result.paving
    theta = pav.domain[4] + (pose[2] - pav.domain[4]) % (2 * math.pi)
    b = pav.boxes
    hit = (
        (b[:, 0] <= pose[0])
        & (pose[0] <= b[:, 1])
        & (b[:, 2] <= pose[1])
        & (pose[1] <= b[:, 3])
        & (b[:, 4] <= theta)
        & (theta <= b[:, 5])
    )
    return int(result.labels[np.flatnonzero(hit)[0]]) if hit.any() else -1


def test_different_corridors_give_one_hypothesis_at_the_truth() -> None:
    result = _solve("two-corridors", PAPER_DOMAIN)
    assert result.paving.complete
    assert len(result.hypotheses) == 1
    assert _hypothesis_of(result, TRUTH) == 0
    h = result.hypotheses[0]
    assert abs(h.pose[0] - TRUTH[0]) < 0.05 and abs(h.pose[1] - TRUTH[1]) < 0.05


def test_equal_corridors_give_two_hypotheses_a_half_turn_apart() -> None:
    result = _solve("two-corridors-equal", PAPER_DOMAIN)
    assert result.paving.complete
    assert len(result.hypotheses) == 2
    mirror = np.array([4.0 - TRUTH[0], 2.5 - TRUTH[1], TRUTH[2] + math.pi])
    at_truth, at_mirror = _hypothesis_of(result, TRUTH), _hypothesis_of(result, mirror)
    assert at_truth >= 0 and at_mirror >= 0 and at_truth != at_mirror
    # The two hypotheses explain the readings with different facets (a different matching).
    a, b = result.hypotheses
    assert np.any(a.facet != b.facet)


def test_corridor_matching_explains_every_reading_at_the_truth() -> None:
    result = _solve("two-corridors", PAPER_DOMAIN)
    h = result.hypotheses[0]
    assert h.pose_feasible
    assert h.consistent.all()


@pytest.mark.slow
def test_open_hall_with_sixteen_outliers_keeps_the_truth() -> None:
    truth = np.array([1.8, 2.1, math.radians(30)])
    result = _solve("hall", Domain((-0.5, 5.0), (-0.5, 6.0)), outliers=16)
    assert result.paving.complete
    k = _hypothesis_of(result, truth)
    assert k >= 0
    # Far from the truth the readings do not fit: most of the domain is proven infeasible.
    domain_volume = 5.5 * 6.5 * 2 * math.pi
    assert result.paving.outer_volume < 0.05 * domain_volume
