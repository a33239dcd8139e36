"""``localize bearings --guaranteed``: every pose consistent with the bearings, as a paving.

The command parses, calls :mod:`localizer.bearings.setpipeline` once per scan
and formats; exit status 0 when some scan has a feasible pose, 1 when none
has, 2 for bad input (nothing written).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from localize_cli import values
from localize_cli.values import Pose

from localizer.core.bounds import Domain, OutlierAllowance, RangeErrorModel
from localizer.errors import InconsistentDataError, InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.bearings.constraints import BearingConstraints
    from localizer.bearings.setpipeline import (
        BearingSet,
        PointEstimate,
    )
    from localizer.core.map import Map
    from localizer.io.bearingsfile import BearingScans

log = logging.getLogger("localizer")


@dataclass(frozen=True)
class SetRequest:
    """What the command line asked for, as library values."""

    bearing_error: float
    outliers: OutlierAllowance
    range_error: RangeErrorModel
    domain: Domain | None
    eps: float
    eps_theta: float
    max_boxes: int
    time_limit: float | None
    method: str
    timings: bool


def constraints_of(obs: BearingScans, m: Map, i: int, req: SetRequest, anonymous: bool) -> BearingConstraints:
    """The measurements of scan ``i`` (its padding left out)."""
    import numpy as np

    from localizer.bearings.constraints import BearingConstraints

    keep = obs.mask[i]
    ranges = None if obs.ranges is None else obs.ranges[i][keep]
    range_error = np.zeros(int(keep.sum()))
    if ranges is not None:
        given = obs.range_errors[i][keep] if obs.range_errors is not None else np.full(len(ranges), np.nan)
        default = np.array([req.range_error.bound(float(d)) if np.isfinite(d) else 0.0 for d in ranges])
        range_error = np.where(np.isfinite(given), given, default)
    return BearingConstraints.build(
        m.landmarks,
        obs.bearings[i][keep],
        req.bearing_error,
        None,
        ranges,
        range_error,
        None if anonymous else obs.candidate_sets(i),
    )


def run_guaranteed(
    m: Map,
    obs: BearingScans,
    req: SetRequest,
    anonymous: bool,
    inputs: dict[str, Any],
    output: str,
    output_format: str,
    boxes: str | None,
    plot: str | None,
    truth: Pose | None,
) -> None:
    """Solve every scan of ``obs``, write the outputs, raise when no scan has a feasible pose."""
    from localizer.bearings.guaranteed import SetOptions
    from localizer.bearings.setpipeline import (
        localize_bearing_set,
        point_estimates,
    )
    from localizer.bearings.setreport import boxes_csv, boxes_json, set_summary, set_summary_text
    from localizer.io.jsontext import to_json
    from localizer.io.outputs import OutputBatch
    from localizer.ranges.pipeline import search_domain

    if not len(m.landmarks):
        raise InputError("map has no landmarks to take bearings to", inputs.get("map_file"))
    box = search_domain(m, req.domain)
    results: list[tuple[BearingSet, list[PointEstimate], str | None, dict[str, Any]]] = []
    for i in range(len(obs)):
        c = constraints_of(obs, m, i, req, anonymous)
        opts = SetOptions(
            eps=req.eps,
            eps_theta=req.eps_theta,
            outliers=req.outliers.of(len(c)),
            max_boxes=req.max_boxes,
            time_limit=req.time_limit,
        )
        res = localize_bearing_set(c, box, opts)
        est = point_estimates(res, obs.sigmas[i][obs.mask[i]], req.method)
        scan = None if obs.scan_ids is None else obs.scan_ids[i]
        echo = {**inputs, "bearing_error": values.format_angle(req.bearing_error)}
        doc = set_summary(
            res, est, m.landmark_ids, obs.landmark_ids[i], echo, scan, truth, timings=req.timings
        )
        if not res.paving.complete:
            log.warning(
                "%sstopped early (%s): the set is a valid outer approximation, not refined to --eps",
                "" if scan is None else f"scan {scan}: ",
                res.paving.stats.stop_reason,
            )
        results.append((res, est, scan, doc))
    docs = [r[3] for r in results]
    if output_format == "text":
        text = "\n".join(set_summary_text(d) for d in docs)
    elif obs.scan_ids is not None:
        text = "".join(to_json(d, indent=None) for d in docs)
    else:
        text = to_json({"map": m.name, **docs[0]})
    with OutputBatch() as out:
        if boxes is not None:
            pavings = [(r[0], r[2]) for r in results]
            out.add(boxes, boxes_json(pavings) if boxes.endswith(".json") else boxes_csv(pavings))
        if plot is not None:
            from localizer.plot.bearing_sets import bearing_set_svg

            out.add(plot, bearing_set_svg(m, [(r[0], r[1]) for r in results], truth))
        out.add(output, text)
    empty = [r for r in results if not len(r[0].paving.boxes)]
    if len(empty) == len(results):
        raise InconsistentDataError(
            "no pose is consistent with the bearings: allow more --outliers or a wider --bearing-error"
        )
    if empty:
        log.warning("warning: %d of %d scans have no consistent pose", len(empty), len(results))
