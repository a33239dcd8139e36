"""Tracking steps from landmark sightings: a bearings log, or frames built by a caller.

Each scan of a :class:`~localizer.io.bearinglog.BearingLog` becomes one
:class:`~localizer.tracking.source.TrackStep` whose observation is its
:class:`~localizer.tracking.sightings.LandmarkSightings` (bearings with the bound
``δβ``, ranges with ``δr``, the landmarks that may explain each), and whose
odometry is the increment from the previous scan's odometry pose (one per pair
of consecutive scans, chained over the scans a selection leaves out, as for a
CARMEN log).
"""

from __future__ import annotations

import numpy as np

from localizer.bearings.constraints import BearingConstraints
from localizer.core.bounds import RangeErrorModel
from localizer.core.map import Map
from localizer.core.selection import ScanSelection
from localizer.errors import InputError
from localizer.io.bearinglog import BearingLog
from localizer.io.bearingsfile import BearingScans
from localizer.tracking.odometry import relative_pose
from localizer.tracking.sightings import LandmarkSightings
from localizer.tracking.source import Pose, TrackStep


def sightings_of(
    obs: BearingScans,
    m: Map,
    i: int,
    bearing_error: float,
    anonymous: bool = False,
    range_error: RangeErrorModel | None = None,
) -> LandmarkSightings:
    """The sightings of scan ``i`` (its padding left out).

    A row with a ``range`` but no ``range_error`` takes its bound from ``range_error``.
    """
    keep = obs.mask[i]
    ranges = None if obs.ranges is None else obs.ranges[i][keep]
    bounds = np.zeros(int(keep.sum()))
    if ranges is not None:
        given = obs.range_errors[i][keep] if obs.range_errors is not None else np.full(len(ranges), np.nan)
        model = range_error or RangeErrorModel()
        default = np.array([model.bound(float(d)) if np.isfinite(d) else 0.0 for d in ranges])
        bounds = np.where(np.isfinite(given), given, default)
    c = BearingConstraints.build(
        m.landmarks,
        obs.bearings[i][keep],
        bearing_error,
        None,
        ranges,
        bounds,
        None if anonymous else obs.candidate_sets(i),
    )
    return LandmarkSightings(c, obs.landmark_ids[i])


def _pose(row: np.ndarray) -> Pose:
    return float(row[0]), float(row[1]), float(row[2])


def bearing_steps(
    log: BearingLog,
    m: Map,
    bearing_error: float,
    anonymous: bool = False,
    range_error: RangeErrorModel | None = None,
    selection: ScanSelection | None = None,
) -> list[TrackStep]:
    """The selected scans of a bearings log as tracking steps (``name``: the scan id).

    Raises
    ------
    InputError
        For a map without landmarks or an empty selection.
    """
    if not len(m.landmarks):
        raise InputError("map has no landmarks to take bearings to", f"map {m.name!r}")
    n = len(log.scans)
    chosen = list((selection or ScanSelection()).indices(n))
    if not chosen:
        raise InputError(f"the scan selection is empty: the file has {n} scans", log.scans.source)
    ids = log.scans.scan_ids
    steps, prev = [], None
    at = [_pose(p) for p in log.odometry]
    for k in chosen:
        odometry = () if prev is None else tuple(relative_pose(at[i], at[i + 1]) for i in range(prev, k))
        seen = sightings_of(log.scans, m, k, bearing_error, anonymous, range_error)
        truth = None if log.truth is None else _pose(log.truth[k])
        name = None if ids is None else ids[k]
        steps.append(TrackStep(k, float(log.t[k]), seen, odometry, truth, name))
        prev = k
    return steps
