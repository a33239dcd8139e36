"""Per-scan records and run totals of a tracking run, as JSON-ready data."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localizer.core.angles import wrap_turn_float
from localizer.tracking.correct import AnyHypothesis
from localizer.tracking.observer import LOST, SKIPPED, TRACKING, TrackRecord, as_paving
from localizer.tracking.smooth import Smoothing


def _pose(p: np.ndarray | tuple[float, float, float]) -> dict[str, float]:
    return {"x": float(p[0]), "y": float(p[1]), "theta": wrap_turn_float(float(p[2]))}


def hypothesis_json(k: int, h: AnyHypothesis, outliers: tuple[int, ...]) -> dict[str, Any]:
    """A hypothesis as in ``sivia``'s summary, without the per-reading matching (listed by outliers)."""
    return {
        "id": k,
        "pose": _pose(h.pose),
        "pose_feasible": h.pose_feasible,
        "centre": _pose(h.centre),
        "bounds": {"x": list(h.x), "y": list(h.y), "theta": {"from": h.theta_from, "width": h.theta_width}},
        "volume": h.volume,
        "inside_volume": h.inside_volume,
        "boxes": {"inside": h.inside_boxes, "boundary": h.boundary_boxes},
        "outliers": [int(i) for i in outliers],
    }


def record_json(rec: TrackRecord, truth: bool, timings: bool = True) -> dict[str, Any]:
    """One line of the output: the scan, its status and its set."""
    doc: dict[str, Any] = {
        "scan": rec.step.index,
        **({} if rec.step.name is None else {"scan_id": rec.step.name}),
        "t": rec.step.t,
        "status": rec.status,
        "hypotheses": [hypothesis_json(k, h, rec.unexplained[k]) for k, h in enumerate(rec.hypotheses)],
        "volume": rec.volume,
        "boxes": {"inside": int(rec.inside.sum()), "boundary": int((~rec.inside).sum())},
        "predicted_cells": rec.predicted_cells,
        "outliers": rec.outliers,
        "complete": rec.complete,
    }
    if timings:
        doc["time_s"] = round(rec.time_s, 6)
    if truth and rec.step.truth is not None:
        d = rec.distance(rec.step.truth)
        doc["truth"] = {
            "pose": _pose(rec.step.truth),
            "covered": rec.covers(rec.step.truth),
            "distance": d if math.isfinite(d) else None,
        }
    return doc


def totals(
    records: list[TrackRecord], truth: bool, smoothing: Smoothing | None, duration_s: float | None
) -> dict[str, Any]:
    """Run totals: statuses, steps to a single hypothesis, truth coverage, times, smoothing."""
    statuses = [r.status for r in records]
    times = np.array([r.time_s for r in records]) if records else np.zeros(1)
    first_single = next((k for k, r in enumerate(records) if r.status == TRACKING), None)
    # Metres of odometry from the first scan to the first single hypothesis.
    dist = sum(s.distance for r in records[1 : (first_single or 0) + 1] for s in r.step.odometry)
    doc: dict[str, Any] = {
        "command": "track",
        "scans": len(records),
        "status_counts": {s: statuses.count(s) for s in dict.fromkeys(statuses)},
        "final_status": statuses[-1] if statuses else None,
        "lost_at_end": bool(statuses and statuses[-1] == LOST),
        "first_single_hypothesis": None
        if first_single is None
        else {"step": first_single, "scan": records[first_single].step.index, "odometry_m": dist},
        "time_s": {
            "total": float(times.sum()),
            "median": float(np.median(times)),
            "p90": float(np.quantile(times, 0.9)),
            "max": float(times.max()),
        },
    }
    if duration_s is not None and duration_s > 0:
        doc["log_duration_s"] = duration_s
        doc["real_time_factor"] = duration_s / max(float(times.sum()), 1e-9)
    if truth:
        checked = [r for r in records if r.step.truth is not None and r.status != LOST]
        covered = [r.covers(r.step.truth) for r in checked]
        doc["truth"] = {
            "checked": len(checked),
            "covered": int(sum(covered)),
            "missed_scans": [r.step.index for r, c in zip(checked, covered, strict=True) if not c],
            "skipped": statuses.count(SKIPPED),
        }
    if smoothing is not None:
        doc["smoothing"] = {
            "segments": [
                {
                    "first_scan": records[a].step.index,
                    "last_scan": records[b].step.index,
                    "initial_hypotheses": len(records[a].hypotheses),
                    "surviving_initial": ids,
                }
                for (a, b), ids in zip(smoothing.segments, smoothing.initial_surviving, strict=True)
            ],
            "per_scan": [
                {"scan": r.step.index, "components": s.components, "volume": s.volume}
                for r, s in zip(records, smoothing.steps, strict=True)
            ],
        }
        if truth:
            doc["smoothing"]["truth_covered"] = int(
                sum(
                    _covers(r, s.keep)
                    for r, s in zip(records, smoothing.steps, strict=True)
                    if r.step.truth is not None and r.status != LOST
                )
            )
    return doc


def _covers(rec: TrackRecord, keep: np.ndarray) -> bool:
    return bool(as_paving(rec.boxes[keep], rec.inside[keep]).contains(np.array([rec.step.truth]))[0])
