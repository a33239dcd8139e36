"""The per-scan job of a batch: one scan in, one record out, never an exception.

:func:`localize_scan` is a plain top-level function of ``(context, item)`` so
that it pickles by name: a worker process or a Dask worker receives the
context (the map and the options) once and then items only.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from localizer.core.bounds import Domain, OutlierAllowance
from localizer.core.map import Map
from localizer.core.scan import Scan
from localizer.errors import LocalizeError
from localizer.io.jsontext import clean_json
from localizer.ranges.batch import used_mask
from localizer.ranges.budget import TooManyTestsError
from localizer.ranges.options import SiviaOptions
from localizer.ranges.paving import Paving
from localizer.ranges.pipeline import localize_ranges
from localizer.ranges.report import summary

Pose = tuple[float, float, float]

#: ``status`` of a record whose scan could not be localized.
ERROR = "error"


@dataclass(frozen=True)
class ScanItem:
    """One scan of a batch.

    Attributes
    ----------
    index
        The scan's index in its log or bag (0-based).
    t
        Its time stamp (s).
    scan
        The readings; ``None`` when ``error`` says why the record could not be read.
    error
        Why the record could not be read.
    truth
        The pose logged with the scan, when the source has one.
    inputs
        What the summary's ``inputs`` echo about this scan (a bag's topic, stamp, mount).
    """

    index: int
    t: float
    scan: Scan | None
    error: str | None = None
    truth: Pose | None = None
    inputs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BatchContext:
    """What every scan of a batch shares; sent once to each worker.

    Attributes
    ----------
    map
        The map.
    domain
        The search box; ``None`` for the map's bounds and a full turn.
    options
        Solver options; their ``outliers`` is replaced per scan by ``outliers``.
    outliers
        The outlier allowance, a count or a share of each scan's readings used.
    inputs
        The summary's echo of the inputs common to every scan (file names, defaults).
    source
        The log's name, for messages.
    timings
        Put wall times in the records (off: byte-identical reruns).
    truth
        Check each set against the scan's logged pose.
    """

    map: Map
    domain: Domain | None
    options: SiviaOptions
    outliers: OutlierAllowance
    inputs: dict[str, Any]
    source: str
    timings: bool = True
    truth: bool = False


def error_record(item: ScanItem, message: str) -> dict[str, Any]:
    """The record of a scan that could not be localized."""
    return {"scan": item.index, "t": item.t, "status": ERROR, "error": message}


def xy_distance(paving: Paving, pose: Pose) -> float:
    """Distance (m) from the position of ``pose`` to the paving projected on ``x, y`` (``inf`` if empty)."""
    b = paving.boxes
    if len(b) == 0:
        return math.inf
    dx = np.maximum(np.maximum(b[:, 0] - pose[0], pose[0] - b[:, 1]), 0.0)
    dy = np.maximum(np.maximum(b[:, 2] - pose[1], pose[1] - b[:, 3]), 0.0)
    return float(np.hypot(dx, dy).min())


def localize_scan(ctx: BatchContext, item: ScanItem) -> dict[str, Any]:
    """Localize one scan: ``scan``, ``t``, the summary of :func:`localizer.ranges.report.summary`.

    With ``ctx.truth`` and a logged pose, also ``truth: {covered, distance}``;
    and ``time_s``, the wall time of the scan (left out of the line by
    :func:`record_line` without timings). A record that
    could not be read, or a scan whose localization raises, gives an
    :func:`error_record` instead: a batch goes on past a bad scan.
    """
    if item.scan is None:
        return error_record(item, item.error or "the record could not be read")
    t0 = time.perf_counter()
    try:
        scan = item.scan
        opts = ctx.options
        opts = replace(opts, outliers=ctx.outliers.of(int(used_mask(scan, opts.model, opts.range_max).sum())))
        result = localize_ranges(ctx.map, scan, ctx.domain, opts)
        doc = summary(result, ctx.map, scan, {**ctx.inputs, **item.inputs}, timings=ctx.timings)
    except TooManyTestsError as exc:
        return error_record(item, str(exc.located(ctx.source, f"scan {item.index}")))
    except LocalizeError as exc:
        return error_record(item, str(exc))
    except Exception as exc:  # a scan that breaks the solver must not stop the batch
        return error_record(item, f"internal error: {type(exc).__name__}: {exc}")
    record: dict[str, Any] = {"scan": item.index, "t": item.t, **doc}
    if ctx.truth and item.truth is not None:
        d = xy_distance(result.paving, item.truth)
        record["truth"] = {
            "covered": bool(result.paving.contains(np.array([item.truth]))[0]),
            "distance": d if math.isfinite(d) else None,
        }
    # Measured whatever ``timings`` says, for a batch's totals; the line leaves it out without timings.
    record["time_s"] = round(time.perf_counter() - t0, 6)
    return record


def record_line(record: dict[str, Any], timings: bool = True) -> str:
    """A record as one line of JSON Lines (compact, newline-terminated); ``time_s`` only with ``timings``."""
    if not timings:
        record = {k: v for k, v in record.items() if k != "time_s"}
    return json.dumps(clean_json(record), separators=(",", ":"), allow_nan=False) + "\n"
