"""SVG plot of a range localization: map, paving in (x, y) and (x, θ), hypotheses, beams."""

from __future__ import annotations

from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.core.scan import Scan
from localizer.plot.common import draw_map, draw_pose, new_figure, svg_text
from localizer.ranges.pipeline import RangeLocalization
from localizer.simulate.ranges import SensorLayout, world_beams

INSIDE_COLOR = "#2ca02c"
BOUNDARY_COLOR = "#ffb000"
# Past this many boxes the patches are rasterised inside the SVG to keep it small.
_RASTER_AFTER = 4000


def _rects(
    ax: Any, lo_x: np.ndarray, hi_x: np.ndarray, lo_y: np.ndarray, hi_y: np.ndarray, color: str
) -> None:
    from matplotlib.collections import PolyCollection

    if len(lo_x) == 0:
        return
    verts = np.stack(
        [
            np.stack([lo_x, lo_y], 1),
            np.stack([hi_x, lo_y], 1),
            np.stack([hi_x, hi_y], 1),
            np.stack([lo_x, hi_y], 1),
        ],
        axis=1,
    )
    coll = PolyCollection(verts, facecolors=color, edgecolors=color, linewidths=0.3, zorder=7)
    coll.set_rasterized(len(lo_x) > _RASTER_AFTER)
    ax.add_collection(coll)


def localization_svg(
    result: RangeLocalization,
    m: Map,
    scan: Scan,
    truth: tuple[float, float, float] | None = None,
) -> str:
    """The SVG text: left the (x, y) projection with beams, right the (x, θ) projection."""
    fig, (ax, ax_t) = new_figure(ncols=2)
    draw_map(ax, m)
    pav = result.paving
    b = pav.boxes
    for mask, color in ((~pav.inside, BOUNDARY_COLOR), (pav.inside, INSIDE_COLOR)):
        _rects(ax, b[mask, 0], b[mask, 1], b[mask, 2], b[mask, 3], color)
        _rects(ax_t, b[mask, 0], b[mask, 1], np.degrees(b[mask, 4]), np.degrees(b[mask, 5]), color)
    layout = SensorLayout(scan.mounts, scan.angles, scan.half_widths, scan.sensors)
    colors = ["tab:blue", "tab:purple", "tab:brown", "tab:pink", "tab:cyan", "tab:olive"]
    for k, h in enumerate(result.hypotheses[:6]):
        col = colors[k % len(colors)]
        origins, directions = world_beams(layout, tuple(h.pose))
        finite = np.isfinite(scan.ranges)
        ends = origins + scan.ranges[:, None] * np.stack([np.cos(directions), np.sin(directions)], 1)
        for i in np.flatnonzero(finite):
            style = "-" if h.consistent[i] else ":"
            ax.plot(
                [origins[i, 0], ends[i, 0]], [origins[i, 1], ends[i, 1]], style, color=col, lw=0.6, zorder=5
            )
        draw_pose(ax, h.pose, col, label=f"hypothesis {k}")
        ax_t.plot([h.pose[0]], [np.degrees(h.pose[2])], "o", color=col, ms=4, zorder=6)
    if truth is not None:
        draw_pose(ax, np.array(truth), "red", label="truth")
        ax_t.plot([truth[0]], [np.degrees(np.mod(truth[2], 2 * np.pi))], "x", color="red", ms=7, zorder=7)
    ax.set_title(f"{m.name}: paving in (x, y), {len(result.hypotheses)} hypotheses")
    ax_t.set_xlim(*ax.get_xlim())
    ax_t.set_ylim(np.degrees(pav.domain[4]), np.degrees(pav.domain[5]))
    ax_t.set_xlabel("x (m)")
    ax_t.set_ylabel("heading θ (deg)")
    ax_t.set_title("paving in (x, θ): green inside, amber boundary")
    if result.hypotheses or truth is not None:
        ax.legend(loc="upper right", fontsize=7)
    return svg_text(fig)
