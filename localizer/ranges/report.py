"""Summaries and box lists of a range localization, as plain data and text.

The summary is the contract of SPEC.md: hypotheses with pose, bounds,
volumes, counts and matching; run figures; and an echo of the inputs so that a
result file explains itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from localizer.core.angles import wrap_turn_float
from localizer.core.map import Map
from localizer.core.scan import Scan
from localizer.io.jsontext import to_json
from localizer.ranges.pipeline import RangeLocalization

# The summary lists the first warnings only; ``readings_dropped`` counts them all.
_WARNINGS_LISTED = 20


def _pose(p: np.ndarray) -> dict[str, float]:
    return {"x": float(p[0]), "y": float(p[1]), "theta": wrap_turn_float(p[2])}


def summary(
    result: RangeLocalization,
    m: Map,
    scan: Scan,
    inputs: dict[str, Any],
    timings: bool = True,
    notes: Sequence[str] = (),
) -> dict[str, Any]:
    """The JSON-ready summary of a run.

    Parameters
    ----------
    result
        The localization.
    m, scan
        The map and scan it used.
    inputs
        Echo of the inputs (file names, options), put under ``"inputs"``.
    timings
        Include wall times (leave out for byte-identical outputs).
    notes
        Warnings about the run as a whole (options not used, the map, the scan),
        listed in ``inputs.warnings`` before the readings dropped.
    """
    pav = result.paving
    # The readings with a return, as Python numbers: the same values, read once for every hypothesis.
    returned = [i for i, finite in enumerate(np.isfinite(scan.ranges).tolist()) if finite]
    ranges, labels = scan.ranges.tolist(), m.facet_labels
    hyps = []
    for k, h in enumerate(result.hypotheses):
        if h.cut:
            # Left unrefined: exact bounds, volumes and counts; no checked pose, no matching.
            hyps.append(hypothesis_doc(k, h, [], None, cut=True))
            continue
        facet, consistent = h.facet.tolist(), h.consistent.tolist()
        matching = [
            {
                "beam": i,
                "sensor": scan.sensors[i],
                "range": ranges[i],
                "facet": facet[i] if facet[i] >= 0 else None,
                "facet_label": labels[facet[i]] if 0 <= facet[i] < len(labels) else None,
            }
            for i in returned
        ]
        outliers = [i for i in returned if not consistent[i]]
        hyps.append(hypothesis_doc(k, h, matching, outliers))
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
    if result.hypotheses_cut:
        stats["hypotheses_cut"] = result.hypotheses_cut
        notes = [*notes, cut_warning(result.hypotheses_cut, len(result.hypotheses))]
    if timings:
        stats["solver_time_s"] = round(pav.stats.time_s, 6)
        stats["postprocess_time_s"] = round(result.postprocess_s, 6)
    d = pav.domain
    return {
        "command": "sivia",
        "status": "feasible" if len(pav.boxes) else "empty",
        "hypotheses": hyps,
        "stats": stats,
        "inputs": {
            **inputs,
            "map": m.name,
            "facets": len(m.facets),
            "beams": len(scan),
            "beams_used": int(scan.has_return.sum()),
            "no_return": int((~scan.has_return).sum()),
            "readings_dropped": len(scan.warnings),
            "warnings": [*notes, *scan.warnings[:_WARNINGS_LISTED]],
            "domain": {"x": [d[0], d[1]], "y": [d[2], d[3]], "theta": [d[4], d[5]]},
            "eps": result.options.eps,
            "eps_theta": result.options.eps_theta,
            "outliers": result.options.outliers,
            "max_boxes": result.options.max_boxes,
            "time_limit": result.options.time_limit,
        },
    }


def cut_warning(cut: int, total: int) -> str:
    """The warning of a run whose time ran out before every hypothesis was refined.

    Examples
    --------
    >>> cut_warning(312, 1353)
    'hypotheses: 312 of 1,353 not refined (time limit): their pose is a centre, unchecked'
    """
    return f"hypotheses: {cut:,} of {total:,} not refined (time limit): their pose is a centre, unchecked"


def hypothesis_doc(
    k: int,
    h: Any,
    matching: list[dict[str, Any]],
    outliers: list[int] | None,
    pose_doc: Callable[[np.ndarray], dict[str, Any]] = _pose,
    cut: bool = False,
) -> dict[str, Any]:
    """The summary's object for hypothesis ``k``: poses, bounds (the heading as an arc), volumes,
    box counts, then the matching and outliers given; ``cut`` marks one left unrefined.

    ``h`` is any hypothesis with an extent (:class:`~localizer.ranges.extent.Extent`'s
    fields), a ``pose``, a ``centre`` and ``pose_feasible``.
    """
    doc: dict[str, Any] = {"id": k, "pose": pose_doc(h.pose), "pose_feasible": h.pose_feasible}
    if cut:
        doc["cut"] = True
    doc.update(
        {
            "centre": pose_doc(h.centre),
            "bounds": {
                "x": list(h.x),
                "y": list(h.y),
                "theta": {"from": h.theta_from, "width": h.theta_width},
            },
            "volume": h.volume,
            "inside_volume": h.inside_volume,
            "boxes": {"inside": h.inside_boxes, "boundary": h.boundary_boxes},
            "matching": matching,
            "outliers": outliers,
        }
    )
    return doc


def summary_json(doc: dict[str, Any]) -> str:
    """The summary as JSON text."""
    return to_json(doc)


def summary_text(doc: dict[str, Any]) -> str:
    """The summary as a table for people."""
    st, inp = doc["stats"], doc["inputs"]
    read = inp["beams"] + inp["readings_dropped"]
    used = f"{inp['beams_used']} of {_plural(read, 'reading')} used"
    if inp["no_return"]:
        used += f", {inp['no_return']} with no return"
    if inp["readings_dropped"]:
        first = [w for w in inp["warnings"] if "dropped" in w][:1]
        used += f", {inp['readings_dropped']} dropped" + (f": {first[0]}" if first else "")
    lines = [
        f"map {inp['map']} ({_plural(inp['facets'], 'facet')}), {used}; "
        f"{_plural(inp['outliers'], 'outlier')} allowed",
        f"paving: {'complete' if st['complete'] else 'INCOMPLETE (' + st['stop_reason'] + ')'}, "
        f"{st['boxes_processed']} boxes processed, {st['inside_boxes']} inside, "
        f"{st['boundary_boxes']} boundary"
        + (f", {st['solver_time_s']:.3f} s" if "solver_time_s" in st else ""),
        f"volume: outer {st['outer_volume']:.6g} m²·rad, inside {st['inside_volume']:.6g} m²·rad",
    ]
    lines += [f"warning: {w}" for w in inp["warnings"] if "dropped" not in w]
    if "truth" in doc:
        t = doc["truth"]
        p = t["pose"]
        verdict = "covered" if t["in_outer_approximation"] else "NOT COVERED: outside inside ∪ boundary"
        lines.append(f"truth ({p['x']:g}, {p['y']:g}, {math.degrees(p['theta']):.2f}°): {verdict}")
    lines.append("")
    if not doc["hypotheses"]:
        lines.append(
            "no feasible pose: the readings cannot be explained (allow more outliers or wider bounds)"
        )
    else:
        lines.append(
            f"{'hyp':>3}  {'x':>8} {'y':>8} {'theta°':>8}   {'x range':>17} {'y range':>17} "
            f"{'theta arc°':>15} {'volume':>10} {'inside':>6} {'bound.':>6} {'outl.':>5}"
        )
        for h in doc["hypotheses"]:
            p, b = h["pose"], h["bounds"]
            t0 = math.degrees(b["theta"]["from"])
            t1 = t0 + math.degrees(b["theta"]["width"])
            mark = "?" if h.get("cut") else " " if h["pose_feasible"] else "*"
            outl = "-" if h["outliers"] is None else str(len(h["outliers"]))
            lines.append(
                f"{h['id']:>3}{mark} {p['x']:8.3f} {p['y']:8.3f} {math.degrees(p['theta']):8.2f}   "
                f"{b['x'][0]:8.3f}:{b['x'][1]:<8.3f} {b['y'][0]:8.3f}:{b['y'][1]:<8.3f} "
                f"{t0:7.1f}:{t1:<7.1f} {h['volume']:10.3g} {h['boxes']['inside']:6d} "
                f"{h['boxes']['boundary']:6d} {outl:>5}"
            )
        n = sum(h["pose_feasible"] is False for h in doc["hypotheses"])
        if n:
            lines.append(
                f"* pose_feasible: false ({_plural(n, 'hypothesis', 'hypotheses')}): no point tried in the "
                "part explains enough readings; its pose is a centre, not a checked pose"
            )
        n = sum(bool(h.get("cut")) for h in doc["hypotheses"])
        if n:
            lines.append(
                f"? cut ({_plural(n, 'hypothesis', 'hypotheses')}): not refined before the time limit; "
                "its pose is a centre, unchecked, and its readings are not matched"
            )
    return "\n".join(lines) + "\n"


def _plural(n: int, one: str, many: str | None = None) -> str:
    """``1 reading``, ``2 readings``.

    Examples
    --------
    >>> _plural(1, "facet"), _plural(38, "facet"), _plural(2, "hypothesis", "hypotheses")
    ('1 facet', '38 facets', '2 hypotheses')
    """
    return f"{n} {one if n == 1 else (many or one + 's')}"


# Rows rendered at a time: the text of a few million boxes never sits in memory at once.
_ROWS_PER_CHUNK = 50_000


def _chunks(result: RangeLocalization, rows: int) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The paving's boxes, inside flags and hypothesis labels, ``rows`` boxes at a time."""
    pav = result.paving
    for start in range(0, len(pav.boxes), rows):
        sl = slice(start, start + rows)
        yield pav.boxes[sl], pav.inside[sl], result.labels[sl]


def boxes_csv_chunks(result: RangeLocalization, rows: int = _ROWS_PER_CHUNK) -> Iterator[str]:
    """The paving as CSV text, in chunks of ``rows`` boxes (floats in shortest round-trip form)."""
    from localizer.io.floattext import BOX_COLUMNS, csv_rows  # only a run that writes its boxes needs it

    yield ",".join(BOX_COLUMNS) + "\n"
    for boxes, inside, labels in _chunks(result, rows):
        yield csv_rows(boxes, inside, labels)


def boxes_csv(result: RangeLocalization) -> str:
    """The paving as CSV (floats in their shortest round-trip form)."""
    return "".join(boxes_csv_chunks(result))


def boxes_json_chunks(result: RangeLocalization, rows: int = _ROWS_PER_CHUNK) -> Iterator[str]:
    """The text of :func:`boxes_json`, in chunks of ``rows`` boxes."""
    from localizer.io.floattext import BOX_COLUMNS, json_document, json_rows

    yield from json_document(BOX_COLUMNS, (json_rows(*chunk) for chunk in _chunks(result, rows)))


def boxes_json(result: RangeLocalization) -> str:
    """The paving as JSON: ``{"columns": [...], "boxes": [[...], ...]}``."""
    return "".join(boxes_json_chunks(result))
