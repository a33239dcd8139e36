"""Offline backward smoothing: cut each set to the poses that can lead to the later sets.

Within a run segment (from an initialization to the last scan, or to the
step before the robot was lost), going backwards from the last set
``S_N = X_N``: ``S_k`` keeps the boxes of ``X_k`` that meet the retrodiction
of ``S_{k+1}`` through the increments of step ``k + 1`` (:func:`retrodict_boxes`),
snapped onto grid cells. A box that meets no such cell holds no pose from
which the robot, within the bounds, could have reached ``S_{k+1}``: cutting
it keeps the guarantee. The first set's surviving components say which
initial hypothesis was the true one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.ranges.components import label_touching
from localizer.tracking.observer import LOST, RELOCALIZED, TrackRecord
from localizer.tracking.odometry import OdometryErrorModel
from localizer.tracking.predict import predict_through
from localizer.tracking.regrid import Grid, box_keys, regrid


@dataclass(frozen=True)
class SmoothedStep:
    """One step after smoothing.

    Attributes
    ----------
    keep
        ``(k,)`` which boxes of the step's set survive.
    components
        Connected components left.
    volume
        Volume left (m²·rad).
    """

    keep: np.ndarray
    components: int
    volume: float


@dataclass(frozen=True)
class Smoothing:
    """Result of the backward pass.

    Attributes
    ----------
    steps
        One per record, in order.
    segments
        ``(first, last)`` record positions of each run segment.
    initial_surviving
        Per segment, the hypothesis ids of its first record that survive.
    """

    steps: list[SmoothedStep]
    segments: list[tuple[int, int]]
    initial_surviving: list[list[int]]


def _segments(records: list[TrackRecord]) -> list[tuple[int, int]]:
    out, begin = [], None
    for k, r in enumerate(records):
        if r.status == LOST or len(r.boxes) == 0:
            if begin is not None:
                out.append((begin, k - 1))
            begin = None
            continue
        if begin is None or r.status == RELOCALIZED:
            if begin is not None:
                out.append((begin, k - 1))
            begin = k
    if begin is not None:
        out.append((begin, len(records) - 1))
    return out


def _summary(boxes: np.ndarray, keep: np.ndarray) -> SmoothedStep:
    b = boxes[keep]
    vol = float(((b[:, 1] - b[:, 0]) * (b[:, 3] - b[:, 2]) * (b[:, 5] - b[:, 4])).sum())
    comps = int(label_touching(b, True).max()) + 1 if len(b) else 0
    return SmoothedStep(keep, comps, vol)


def smooth(records: list[TrackRecord], err: OdometryErrorModel, grid: Grid, max_cells: int) -> Smoothing:
    """Backward pass over the records of a run (see the module notes)."""
    keeps = [np.ones(len(r.boxes), dtype=bool) for r in records]
    segments = _segments(records)
    surviving = []
    for first, last in segments:
        for k in range(last - 1, first - 1, -1):
            later = records[k + 1].boxes[keeps[k + 1]]
            back = predict_through(later, records[k + 1].step.odometry, err, backward=True)
            keys, g = regrid(back, grid, max_cells)
            owner, box_cells = box_keys(records[k].boxes, g)
            hit = np.isin(box_cells, keys)
            keep = np.zeros(len(records[k].boxes), dtype=bool)
            keep[owner[hit]] = True
            keeps[k] = keeps[k] & keep
        r0 = records[first]
        ids = sorted({int(v) for v in r0.labels[keeps[first]]}) if len(r0.labels) else []
        surviving.append(ids)
    steps = [_summary(r.boxes, keep) for r, keep in zip(records, keeps, strict=True)]
    return Smoothing(steps, segments, surviving)
