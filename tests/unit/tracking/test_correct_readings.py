"""A range correction on fewer readings: the set still holds the pose, outliers name the scan's readings."""

from __future__ import annotations

import math

import numpy as np

from localizer.core.bounds import OutlierAllowance, RangeErrorModel
from localizer.io.mapfile import map_from_dict
from localizer.ranges.options import SiviaOptions
from localizer.simulate.ranges import SensorLayout, simulate_scan
from localizer.tracking.correct import RangeCorrector
from localizer.tracking.observer import as_paving

ROOM = {"free_space": [{"exterior": [[0, 0], [7, 0], [7, 2.5], [5.5, 2.5], [5.5, 5], [0, 5]]}]}


def test_outliers_are_indices_of_the_whole_scan() -> None:
    m = map_from_dict(ROOM)
    k = 24
    angles = 2 * math.pi / k * np.arange(k)
    names = tuple(f"b{i}" for i in range(k))
    layout = SensorLayout(np.zeros((k, 2)), angles, np.full(k, math.radians(2)), names)
    pose = (2.0, 1.5, 0.3)
    rng = np.random.default_rng(5)
    scan, _ = simulate_scan(m.facets, layout, pose, RangeErrorModel(0.02, 0.01), rng, max_range=6.0)
    ranges = scan.ranges.copy()
    ranges[9] = 0.25  # a gross outlier on a reading the subset keeps (every third)
    scan = type(scan)(ranges, scan.angles, scan.mounts, scan.half_widths, scan.range_errors)
    x, y, t = pose
    start = np.array([[x - 0.2, x + 0.2, y - 0.2, y + 0.2, t - 0.1, t + 0.1]])
    domain = np.array([0, 7, 0, 5, 0, 2 * math.pi])
    fix = RangeCorrector(
        m,
        SiviaOptions(eps=0.05, eps_theta=math.radians(2)),
        OutlierAllowance(count=1),
        domain,
        lambda b: np.zeros(len(b), dtype=np.int64),
        max_readings=8,
    ).correct(scan, start)
    assert as_paving(fix.paving.boxes, fix.paving.inside).contains(np.array([pose]))[0]
    assert fix.hypotheses and all(i % 3 == 0 and 0 <= i < k for u in fix.unexplained for i in u)
    assert any(9 in u for u in fix.unexplained)
