"""Plot of a tracking run: the trajectory with the sets on ``(x, y)`` at chosen steps, and the
hypothesis count over time."""

from __future__ import annotations

from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.plot.common import draw_map, svg_text
from localizer.tracking.observer import TrackRecord
from localizer.tracking.smooth import Smoothing

STATUS_COLORS = {
    "tracking": "#2ca02c",
    "ambiguous": "#ff7f0e",
    "skipped": "#9467bd",
    "lost": "#d62728",
    "relocalized": "#1f77b4",
}
# Past this many boxes the patches are rasterised inside the SVG to keep it small.
_RASTER_AFTER = 4000


def chosen_steps(records: list[TrackRecord], count: int = 8) -> list[int]:
    """Positions of the records whose sets are drawn: evenly spread, plus every change of status."""
    n = len(records)
    picks = set(np.linspace(0, n - 1, min(count, n)).round().astype(int).tolist()) if n else set()
    for k in range(1, n):
        if records[k].status != records[k - 1].status and records[k].status != "tracking":
            picks.add(k)
    return sorted(picks)


def _rects(ax: Any, boxes: np.ndarray, color: str, alpha: float) -> None:
    from matplotlib.collections import PolyCollection

    if len(boxes) == 0:
        return
    lx, hx, ly, hy = boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]
    verts = np.stack(
        [np.stack([lx, ly], 1), np.stack([hx, ly], 1), np.stack([hx, hy], 1), np.stack([lx, hy], 1)], axis=1
    )
    coll = PolyCollection(verts, facecolors=color, edgecolors=color, linewidths=0.2, alpha=alpha, zorder=5)
    coll.set_rasterized(len(boxes) > _RASTER_AFTER)
    ax.add_collection(coll)


def _area(boxes: np.ndarray) -> float:
    """Summed x–y area of boxes (an ordering key: overlaps count twice)."""
    return float(((boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2])).sum()) if len(boxes) else 0.0


def track_figure(m: Map, records: list[TrackRecord], smoothing: Smoothing | None = None) -> Any:
    """The figure: map, truth (when logged), largest hypothesis per step, sets, and the count strip."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, (ax, strip) = plt.subplots(
        2, 1, figsize=(8, 9), gridspec_kw={"height_ratios": [4, 1]}, constrained_layout=True
    )
    from matplotlib import patheffects

    draw_map(ax, m, color="0.35", zorder=6)  # over the sets
    # The path and the estimates go on top of the sets, with a white halo, so that large
    # sets (a global start, landmark bearings) do not hide them.
    halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]
    truth = np.array([r.step.truth for r in records if r.step.truth is not None])
    if len(truth):
        style = {"color": "black", "lw": 0.9, "zorder": 7, "path_effects": halo}
        ax.plot(truth[:, 0], truth[:, 1], "-", label="logged pose", **style)
    est = np.array([r.hypotheses[0].pose if r.hypotheses else [np.nan] * 3 for r in records])
    if len(est):
        ax.plot(est[:, 0], est[:, 1], ".", color="tab:blue", ms=2, label="largest hypothesis", zorder=8)
    chosen = chosen_steps(records)
    keep = {k: slice(None) if smoothing is None else smoothing.steps[k].keep for k in chosen}
    sets = {k: records[k].boxes[keep[k]] for k in chosen}
    # Largest sets first, so that the small ones stay visible on top of them.
    for k in sorted(chosen, key=lambda k: -_area(sets[k])):
        r, boxes = records[k], sets[k]
        _rects(ax, boxes, STATUS_COLORS.get(r.status, "gray"), 0.35)
        if len(boxes):
            ax.annotate(
                str(r.step.index),
                (float(boxes[:, 1].max()), float(boxes[:, 3].max())),
                fontsize=6,
                color=STATUS_COLORS.get(r.status, "gray"),
            )
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title("sets on (x, y) at chosen scans" + (" (smoothed)" if smoothing is not None else ""))
    idx = np.array([r.step.index for r in records])
    counts = np.array([len(r.hypotheses) for r in records])
    strip.step(idx, counts, where="mid", color="0.3", lw=0.8)
    for status, color in STATUS_COLORS.items():
        sel = np.array([r.status == status for r in records], dtype=bool)
        if sel.any():
            strip.plot(idx[sel], counts[sel], "o", ms=3, color=color, label=status)
    if smoothing is not None:
        strip.plot(
            idx, [s.components for s in smoothing.steps], "--", color="tab:blue", lw=0.8, label="smoothed"
        )
    strip.set_xlabel("scan")
    strip.set_ylabel("hypotheses")
    if counts.size and counts.max() > 10:
        strip.set_yscale("symlog", linthresh=2)
    else:
        strip.set_yticks(range(int(counts.max(initial=0)) + 2))
    strip.legend(fontsize=6, ncol=6, loc="upper right")
    return fig


def track_svg(m: Map, records: list[TrackRecord], smoothing: Smoothing | None = None) -> str:
    """The plot as deterministic SVG text."""
    return svg_text(track_figure(m, records, smoothing))
