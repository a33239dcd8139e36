"""The totals of a batch, from its records."""

from __future__ import annotations

from typing import Any

import numpy as np

from localizer.batch.job import ERROR


def totals(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts, truth coverage and per-scan times of a batch's records.

    ``complete`` counts the scans whose paving was refined to the precision
    (not stopped by a time or box limit); ``times`` are the records' ``time_s``
    (absent with timings off).

    Examples
    --------
    >>> t = totals([{"scan": 0, "status": "feasible", "stats": {"complete": True}, "time_s": 2.0},
    ...             {"scan": 1, "status": "error", "error": "bad"}])
    >>> t["scans"], t["localized"], t["complete"], t["errors"], t["error_scans"], t["times"]["median_s"]
    (2, 1, 1, 1, [1], 2.0)
    """
    localized = [r for r in records if r.get("status") != ERROR]
    failed = [r for r in records if r.get("status") == ERROR]
    times = np.array([r["time_s"] for r in localized if isinstance(r.get("time_s"), (int, float))])
    doc: dict[str, Any] = {
        "scans": len(records),
        "localized": len(localized),
        "feasible": sum(1 for r in localized if r.get("status") == "feasible"),
        "empty": sum(1 for r in localized if r.get("status") == "empty"),
        "complete": sum(1 for r in localized if r.get("stats", {}).get("complete")),
        "errors": len(failed),
        "error_scans": [r["scan"] for r in failed],
        "times": {
            "median_s": float(np.median(times)) if len(times) else None,
            "p90_s": float(np.percentile(times, 90)) if len(times) else None,
            "total_s": float(times.sum()) if len(times) else None,
        },
    }
    checked = [r for r in localized if isinstance(r.get("truth"), dict)]
    if checked:
        doc["truth"] = {
            "checked": len(checked),
            "covered": sum(1 for r in checked if r["truth"].get("covered")),
            "missed_scans": [r["scan"] for r in checked if not r["truth"].get("covered")],
        }
    return doc
