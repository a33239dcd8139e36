"""Plot of guaranteed bearing sets: the paving in ``(x, y)`` and ``(x, θ)``, the hypotheses,
and the point estimates (bearing rays, 95 % ellipse) drawn inside the set for comparison."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from localizer.bearings.setpipeline import BearingSet, PointEstimate
from localizer.core.map import Map
from localizer.plot.bearings import MAX_SCANS_WITH_RAYS, ellipse_axes
from localizer.plot.common import TRUTH_COLOR, draw_map, draw_pose, new_figure, svg_text

# Colours of the guaranteed set (those of the range paving plot), and the box
# count past which its patches are rasterised inside the SVG.
_SET_INSIDE = "#2ca02c"
_SET_BOUNDARY = "#ffb000"
_RASTER_AFTER = 4000


def _boxes(ax: Any, b: np.ndarray, cols: tuple[int, int], color: str, degrees: bool = False) -> None:
    """Rectangles of ``b``'s columns ``cols`` (x-range, then y- or θ-range)."""
    from matplotlib.collections import PolyCollection

    if not len(b):
        return
    x0, x1 = b[:, 2 * cols[0]], b[:, 2 * cols[0] + 1]
    y0, y1 = b[:, 2 * cols[1]], b[:, 2 * cols[1] + 1]
    if degrees:
        y0, y1 = np.degrees(y0), np.degrees(y1)
    verts = np.stack([np.stack(p, 1) for p in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))], axis=1)
    coll = PolyCollection(verts, facecolors=color, edgecolors=color, linewidths=0.3, zorder=3)
    coll.set_rasterized(len(b) > _RASTER_AFTER)
    ax.add_collection(coll)


def bearing_set_svg(
    m: Map,
    results: Sequence[tuple[BearingSet, Sequence[PointEstimate]]],
    truth: Sequence[float] | None = None,
    title: str | None = None,
) -> str:
    """SVG of guaranteed bearing sets: the paving in ``(x, y)`` and ``(x, θ)``, the hypotheses,
    the point estimates with their bearing rays and 95 % ellipses, and the truth when known.

    Parameters
    ----------
    m
        The map.
    results
        Per scan, the set and the point estimates beside it.
    truth
        True pose ``(x, y, theta)``.
    title
        Title of the left panel.
    """
    from matplotlib.patches import Ellipse

    fig, (ax, ax_t) = new_figure(ncols=2)
    draw_map(ax, m)
    xmin, xmax, ymin, ymax = m.bounds
    reach = max(xmax - xmin, ymax - ymin, 1.0)
    with_rays = len(results) <= MAX_SCANS_WITH_RAYS
    labelled: set[str] = set()

    def once(name: str) -> str | None:
        if name in labelled:
            return None
        labelled.add(name)
        return name

    for res, estimates in results:
        b, ins = res.paving.boxes, res.paving.inside
        for mask, color in ((~ins, _SET_BOUNDARY), (ins, _SET_INSIDE)):
            _boxes(ax, b[mask], (0, 1), color)
            _boxes(ax_t, b[mask], (0, 2), color, degrees=True)
        for h in res.hypotheses[:6]:
            ax.plot(
                [h.pose[0]], [h.pose[1]], "s", color="tab:brown", ms=3, zorder=6, label=once("hypothesis")
            )
        for e in estimates:
            sol = e.solution
            if not np.isfinite(sol.pose).all():
                continue
            x, y, t = (float(v) for v in sol.pose)
            if with_rays:
                for k, beta in enumerate(res.constraints.bearings[e.used]):
                    length = float(np.hypot(*(e.landmarks[k] - sol.pose[:2])))
                    d = t + float(beta)
                    ax.plot(
                        [x, x + length * math.cos(d)],
                        [y, y + length * math.sin(d)],
                        "-",
                        color="tab:blue",
                        lw=0.6,
                        alpha=0.7,
                        zorder=4,
                    )
            ell = ellipse_axes(sol.covariance)
            if ell is not None:
                w, hgt, angle = ell
                ax.add_patch(
                    Ellipse(
                        (x, y),
                        w,
                        hgt,
                        angle=angle,
                        fill=False,
                        color="tab:purple",
                        lw=1.0,
                        zorder=5,
                        label=once("estimate, 95 % ellipse"),
                    )
                )
            draw_pose(ax, sol.pose, "tab:blue", size=0.04 * reach, label=once("point estimate"))
            ax_t.plot([x], [math.degrees(t)], "o", color="tab:blue", ms=3, zorder=6)
    if truth is not None:
        tp = np.asarray(truth, dtype=float)
        draw_pose(ax, tp, TRUTH_COLOR, size=0.04 * reach, label="truth")
        ax_t.plot([tp[0]], [math.degrees(float(np.mod(tp[2], 2 * np.pi)))], "x", color="red", ms=7, zorder=7)
    n_h = sum(len(r.hypotheses) for r, _ in results)
    ax.set_title(title or f"{m.name}: guaranteed set in (x, y), {n_h} hypotheses", fontsize=9)
    ax_t.set_xlim(*ax.get_xlim())
    if results:
        d = results[0][0].paving.domain
        ax_t.set_ylim(math.degrees(d[4]), math.degrees(d[5]))
    ax_t.set_xlabel("x (m)")
    ax_t.set_ylabel("heading θ (deg)")
    ax_t.set_title("set in (x, θ): green inside, amber boundary", fontsize=9)
    if labelled or truth is not None:
        ax.legend(loc="upper right", fontsize=7)
    return svg_text(fig)
