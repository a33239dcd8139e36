"""Summaries and box lists of a guaranteed bearing localization, as plain data and text.

The same contract as the range summary (SPEC.md): hypotheses with pose,
bounds, volumes, counts and matching; run figures; an echo of the inputs;
and here also the point solver's estimate, with whether it lies in the set.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from localizer.bearings.setpipeline import BearingSet, PointEstimate
from localizer.core.angles import wrap_turn_float
from localizer.io.floattext import BOX_COLUMNS, csv_rows, json_document, json_rows
from localizer.ranges.report import hypothesis_doc


def _pose(p: np.ndarray) -> dict[str, float | None]:
    if not np.isfinite(p).all():
        return {"x": None, "y": None, "theta": None}
    return {"x": float(p[0]), "y": float(p[1]), "theta": wrap_turn_float(float(p[2]))}


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _estimate(e: PointEstimate) -> dict[str, Any]:
    sol = e.solution
    cov = sol.covariance
    return {
        "hypothesis": e.hypothesis,
        "status": sol.status,
        "method": sol.method,
        "pose": _pose(sol.pose),
        "covariance": [_num(v) for v in np.asarray(cov, dtype=float).reshape(-1)],
        "bearings_used": [int(i) for i in e.used],
        "in_set": e.in_set,
    }


def set_summary(
    result: BearingSet,
    estimates: Sequence[PointEstimate],
    landmark_ids: Sequence[str],
    labels: Sequence[str],
    inputs: dict[str, Any],
    scan: str | None = None,
    truth: Sequence[float] | None = None,
    timings: bool = True,
) -> dict[str, Any]:
    """The JSON-ready summary of one scan.

    Parameters
    ----------
    result
        The set.
    estimates
        Point estimates beside it (:func:`~localizer.bearings.setpipeline.point_estimates`).
    landmark_ids
        The map's landmark ids (rows of ``result.constraints.landmarks``).
    labels
        The landmark each measurement was reported as (a label only without association).
    inputs
        Echo of the inputs, put under ``"inputs"``.
    scan
        The scan id, when the input has scans.
    truth
        A known pose: reported as covered or not.
    timings
        Include wall times.
    """
    c, pav = result.constraints, result.paving
    hyps = []
    for k, h in enumerate(result.hypotheses):
        matching = [
            {
                "bearing": i,
                "reported": labels[i],
                "bearing_rad": float(c.bearings[i]),
                "landmark": landmark_ids[int(h.landmark[i])] if h.landmark[i] >= 0 else None,
                "error_rad": _num(h.error[i]),
            }
            for i in range(len(c))
        ]
        hyps.append(hypothesis_doc(k, h, matching, [int(i) for i in h.outliers], pose_doc=_pose))
    stats: dict[str, Any] = {
        "complete": pav.complete,
        "stop_reason": pav.stats.stop_reason,
        "boxes_processed": pav.stats.boxes_processed,
        "max_depth": pav.stats.max_depth,
        "inside_boxes": int(pav.inside.sum()),
        "boundary_boxes": int((~pav.inside).sum()),
        "outer_volume": pav.outer_volume,
        "inside_volume": pav.inside_volume,
    }
    if timings:
        stats["solver_time_s"] = round(pav.stats.time_s, 6)
        stats["postprocess_time_s"] = round(result.postprocess_s, 6)
    d = pav.domain
    doc: dict[str, Any] = {} if scan is None else {"scan": scan}
    doc.update(
        {
            "command": "bearings",
            "mode": "guaranteed",
            "association": result.association,
            "status": "feasible" if len(pav.boxes) else "empty",
            "hypotheses": hyps,
            "estimates": [_estimate(e) for e in estimates],
            "stats": stats,
        }
    )
    if truth is not None:
        doc["truth"] = {
            "pose": _pose(np.asarray(truth, dtype=float)),
            "in_outer_approximation": bool(pav.contains(np.asarray(truth, dtype=float)[None])[0]),
        }
    doc["inputs"] = {
        **inputs,
        "bearings": len(c),
        "with_range": int(np.isfinite(c.ranges).sum()),
        "domain": {"x": [d[0], d[1]], "y": [d[2], d[3]], "theta": [d[4], d[5]]},
        "eps": result.options.eps,
        "eps_theta": result.options.eps_theta,
        "outliers": result.options.outliers,
        "max_boxes": result.options.max_boxes,
        "time_limit": result.options.time_limit,
    }
    return doc


def set_summary_text(doc: dict[str, Any]) -> str:
    """One scan's summary as a table for people."""
    st, inp = doc["stats"], doc["inputs"]
    head = f"scan {doc['scan']}: " if "scan" in doc else ""
    lines = [
        f"{head}{inp['bearings']} bearings ({inp['with_range']} with range), "
        f"association {doc['association']}, outliers allowed {inp['outliers']}",
        f"paving: {'complete' if st['complete'] else 'INCOMPLETE (' + st['stop_reason'] + ')'}, "
        f"{st['boxes_processed']} boxes processed, {st['inside_boxes']} inside, "
        f"{st['boundary_boxes']} boundary"
        + (f", {st['solver_time_s']:.3f} s" if "solver_time_s" in st else ""),
        f"volume: outer {st['outer_volume']:.6g} m²·rad, inside {st['inside_volume']:.6g} m²·rad",
    ]
    if not doc["hypotheses"]:
        lines.append("no feasible pose: allow more outliers or a wider bearing bound")
    else:
        lines.append(
            f"{'hyp':>3}  {'x':>8} {'y':>8} {'theta°':>8}   {'x range':>17} {'y range':>17} "
            f"{'theta arc°':>15} {'volume':>10} {'outl.':>5}  matching"
        )
        for h in doc["hypotheses"]:
            p, b = h["pose"], h["bounds"]
            t0 = math.degrees(b["theta"]["from"])
            t1 = t0 + math.degrees(b["theta"]["width"])
            match = " ".join(f"{m['bearing']}:{m['landmark'] or '-'}" for m in h["matching"])
            lines.append(
                f"{h['id']:>3}  {p['x']:8.3f} {p['y']:8.3f} {math.degrees(p['theta']):8.2f}   "
                f"{b['x'][0]:8.3f}:{b['x'][1]:<8.3f} {b['y'][0]:8.3f}:{b['y'][1]:<8.3f} "
                f"{t0:7.1f}:{t1:<7.1f} {h['volume']:10.3g} {len(h['outliers']):5d}  {match}"
            )
    for e in doc["estimates"]:
        p = e["pose"]
        where = "" if e["hypothesis"] is None else f" (matching of hypothesis {e['hypothesis']})"
        if p["x"] is None:
            lines.append(f"point estimate{where}: {e['status']}")
        else:
            lines.append(
                f"point estimate{where}: {p['x']:.3f} {p['y']:.3f} {math.degrees(p['theta']):.2f}°, "
                f"{e['status']}, {'in' if e['in_set'] else 'OUTSIDE'} the set"
            )
    if "truth" in doc:
        lines.append(
            f"truth {'covered' if doc['truth']['in_outer_approximation'] else 'NOT covered'} by the set"
        )
    return "\n".join(lines) + "\n"


def boxes_csv(results: Sequence[tuple[BearingSet, str | None]]) -> Iterator[str]:
    """The pavings as CSV text (a ``scan`` column when the scans have ids)."""
    with_scan = any(s is not None for _, s in results)
    yield ",".join(BOX_COLUMNS + (("scan",) if with_scan else ())) + "\n"
    for result, scan in results:
        pav = result.paving
        yield csv_rows(pav.boxes, pav.inside, result.labels, "" if scan is None else f",{scan}")


def boxes_json(results: Sequence[tuple[BearingSet, str | None]]) -> Iterator[str]:
    """The pavings as JSON: ``{"columns": [...], "boxes": [[...], ...]}``."""
    with_scan = any(s is not None for _, s in results)
    rows = (
        json_rows(r.paving.boxes, r.paving.inside, r.labels, "" if scan is None else ", " + json.dumps(scan))
        for r, scan in results
    )
    yield "".join(json_document(BOX_COLUMNS + (("scan",) if with_scan else ()), rows))
