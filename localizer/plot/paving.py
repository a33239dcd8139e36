"""Plot of a range localization: an overview of the paving with every hypothesis numbered,
and per hypothesis (the largest few) a panel with the scan drawn at its pose over the map.

The overview shows where the hypotheses are; a panel shows whether the scan fits
there: its end points (outliers crossed out), the heading arc of the component,
its volume and outlier count, and a zoom on its boxes when they are too small to
see at the scan's scale.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.core.scan import Scan
from localizer.plot.common import (
    SERIES_COLORS,
    TRUTH_COLOR,
    draw_map,
    draw_pose,
    draw_scale_bar,
    svg_text,
)
from localizer.ranges.hypotheses import Hypothesis
from localizer.ranges.pipeline import RangeLocalization
from localizer.simulate.ranges import SensorLayout, world_beams

INSIDE_COLOR = "#2ca02c"
BOUNDARY_COLOR = "#ffb000"
OUTLIER_COLOR = "0.45"
#: Hypotheses given a panel of their own (the largest).
MAX_PANELS = 6
#: Hypotheses numbered on the overview (the largest); smaller ones are drawn, not numbered.
MAX_NUMBERED = 30
#: Up to this many beams a scan is drawn as rays (and wide beams as arcs); a laser, as end points.
MAX_RAYS = 64
#: Beams wider than this (half-aperture, rad) get the arc of their crown drawn at the range.
_ARC_FROM = math.radians(1.0)
#: A component whose boxes span more than this share of its panel is drawn there, not zoomed on.
_ZOOM_BELOW = 0.2
#: Labels of hypotheses closer than this share of the map's extent are merged ("0, 3").
_MERGE_LABELS = 0.03
# Past this many boxes the patches are rasterised inside the SVG to keep it small.
_RASTER_AFTER = 1000
_PANEL_SIZE = 3.4


def _rects(ax: Any, boxes: np.ndarray, color: str, zorder: float = 7, alpha: float = 1.0) -> None:
    """``boxes`` ``(k, >=4)`` as filled rectangles of their ``(x, y)`` projection."""
    from matplotlib.collections import PolyCollection

    if len(boxes) == 0:
        return
    lx, hx, ly, hy = boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]
    verts = np.stack(
        [np.stack([lx, ly], 1), np.stack([hx, ly], 1), np.stack([hx, hy], 1), np.stack([lx, hy], 1)], axis=1
    )
    coll = PolyCollection(
        verts, facecolors=color, edgecolors=color, linewidths=0.3, zorder=zorder, alpha=alpha
    )
    coll.set_rasterized(len(boxes) > _RASTER_AFTER)
    ax.add_collection(coll)


def _paving_rects(ax: Any, boxes: np.ndarray, inside: np.ndarray, zorder: float = 7) -> None:
    """Boundary boxes under inside ones, so that proven-feasible parts stay visible."""
    _rects(ax, boxes[~inside], BOUNDARY_COLOR, zorder)
    _rects(ax, boxes[inside], INSIDE_COLOR, zorder + 0.1)


def _square_limits(ax: Any, lo: np.ndarray, hi: np.ndarray, pad: float) -> float:
    """Square limits around ``[lo, hi]`` with ``pad`` (share) on each side; returns the side."""
    centre = (lo + hi) / 2
    side = max(float(np.max(hi - lo)) * (1 + 2 * pad), 1e-9)
    ax.set_xlim(centre[0] - side / 2, centre[0] + side / 2)
    ax.set_ylim(centre[1] - side / 2, centre[1] + side / 2)
    ax.set_aspect("equal", adjustable="box")
    return side


def label_groups(points: np.ndarray, radius: float) -> list[list[int]]:
    """Indices of ``points`` ``(k, 2)`` grouped greedily: each joins the first group whose
    first point is within ``radius``, in order, so that labels at one place merge.

    Examples
    --------
    >>> label_groups(np.array([[0.0, 0], [5, 5], [0.1, 0], [5, 5.05]]), 0.5)
    [[0, 2], [1, 3]]
    """
    groups: list[list[int]] = []
    for i, p in enumerate(points):
        for g in groups:
            if math.hypot(*(points[g[0]] - p)) <= radius:
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def beam_ends(scan: Scan, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensor positions ``(n, 2)``, beam directions ``(n,)`` and end points ``(n, 2)`` of
    ``scan`` taken at ``pose`` (``nan`` end points for readings with no return)."""
    layout = SensorLayout(scan.mounts, scan.angles, scan.half_widths, scan.sensors)
    origins, directions = world_beams(layout, (float(pose[0]), float(pose[1]), float(pose[2])))
    ranges = np.where(np.isfinite(scan.ranges), scan.ranges, np.nan)
    ends = origins + ranges[:, None] * np.stack([np.cos(directions), np.sin(directions)], 1)
    return origins, directions, ends


def _draw_scan(ax: Any, scan: Scan, h: Hypothesis, color: str) -> np.ndarray:
    """The scan at ``h.pose``: rays and crown arcs for a few beams, end points always; returns the
    end points of the readings consistent there."""
    from matplotlib.collections import LineCollection

    origins, directions, ends = beam_ends(scan, h.pose)
    finite = np.isfinite(scan.ranges)
    good = finite & h.consistent
    bad = finite & ~h.consistent
    if len(scan) <= MAX_RAYS:
        rays = np.stack([origins, ends], axis=1)
        ax.add_collection(LineCollection(rays[good], colors=color, linewidths=0.5, alpha=0.45, zorder=4))
        ax.add_collection(
            LineCollection(rays[bad], colors=OUTLIER_COLOR, linewidths=0.5, linestyles=":", zorder=4)
        )
        wide = good & (scan.half_widths > _ARC_FROM)
        if wide.any():
            # The crown a sector-model reading stands for: every direction of the beam at that range.
            u = np.linspace(-1.0, 1.0, 9)
            ang = directions[wide, None] + u[None, :] * scan.half_widths[wide, None]
            r = scan.ranges[wide, None]
            arcs = np.stack(
                [origins[wide, 0, None] + r * np.cos(ang), origins[wide, 1, None] + r * np.sin(ang)], -1
            )
            ax.add_collection(LineCollection(arcs, colors=color, linewidths=1.0, zorder=5))
    ax.plot(ends[good, 0], ends[good, 1], ".", color=color, ms=2.5, zorder=6)
    ax.plot(ends[bad, 0], ends[bad, 1], "x", color=OUTLIER_COLOR, ms=3.5, mew=0.8, zorder=6)
    return ends[good]


def _facets_in_view(ax: Any, m: Map, color: str) -> None:
    """The facets that cross the view (limits already set): a panel of a large map draws a few."""
    from matplotlib.collections import LineCollection

    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    f = m.facets.reshape(-1, 4)
    near = (
        (np.minimum(f[:, 0], f[:, 2]) <= x1)
        & (np.maximum(f[:, 0], f[:, 2]) >= x0)
        & (np.minimum(f[:, 1], f[:, 3]) <= y1)
        & (np.maximum(f[:, 1], f[:, 3]) >= y0)
    )
    ax.add_collection(LineCollection(f[near].reshape(-1, 2, 2), colors=color, linewidths=1.2, zorder=2))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)


def _heading_wedge(ax: Any, h: Hypothesis, radius: float, color: str) -> None:
    """The component's heading arc as a wedge at its pose."""
    from matplotlib.patches import Wedge

    start = math.degrees(h.theta_from)
    width = max(math.degrees(h.theta_width), 0.5)
    ax.add_patch(
        Wedge(
            (float(h.pose[0]), float(h.pose[1])),
            radius,
            start,
            start + width,
            facecolor=color,
            edgecolor=color,
            alpha=0.3,
            lw=0.8,
            zorder=7,
        )
    )


def _quietest_corner(ax: Any, points: np.ndarray) -> tuple[float, float]:
    """Lower-left corner (axes fraction) of the 0.42-wide corner square holding fewest ``points``."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    fx = (points[:, 0] - x0) / (x1 - x0) if len(points) else np.zeros(0)
    fy = (points[:, 1] - y0) / (y1 - y0) if len(points) else np.zeros(0)
    best, where = None, (0.56, 0.56)
    for cx, cy in ((0.56, 0.56), (0.02, 0.56), (0.56, 0.02), (0.02, 0.02)):
        count = int(np.sum((fx >= cx) & (fx <= cx + 0.42) & (fy >= cy) & (fy <= cy + 0.42)))
        if best is None or count < best:
            best, where = count, (cx, cy)
    return where


def _panel(
    ax: Any,
    k: int,
    result: RangeLocalization,
    m: Map,
    scan: Scan,
    truth: tuple[float, float, float] | None,
) -> None:
    """Hypothesis ``k``: the map, the scan at its pose, its heading arc, and its boxes."""
    h = result.hypotheses[k]
    color = SERIES_COLORS[k % len(SERIES_COLORS)]
    ax.set_gid(f"panel-{k}")
    fitted = _draw_scan(ax, scan, h, color)
    pose_xy = np.asarray(h.pose[:2], dtype=float)
    pts = np.vstack([fitted, pose_xy[None, :], [[h.x[0], h.y[0]], [h.x[1], h.y[1]]]])
    side = _square_limits(ax, pts.min(axis=0), pts.max(axis=0), 0.06)
    _facets_in_view(ax, m, "0.35")
    pav = result.paving
    mine = result.labels == k
    boxes, inside = pav.boxes[mine], pav.inside[mine]
    span = max(h.x[1] - h.x[0], h.y[1] - h.y[0])
    zoomed = span < _ZOOM_BELOW * side
    if not zoomed:
        _paving_rects(ax, boxes, inside, zorder=3)
    _heading_wedge(ax, h, 0.14 * side, color)
    draw_pose(ax, h.pose, color, size=0.12 * side, zorder=8)
    if truth is not None:
        ax.plot([truth[0]], [truth[1]], "*", color=TRUTH_COLOR, ms=8, mec="white", mew=0.5, zorder=8)
    n_out = int(np.sum(np.isfinite(scan.ranges) & ~h.consistent))
    lo, hi = math.degrees(h.theta_from), math.degrees(h.theta_from + h.theta_width) % 360.0
    ax.set_title(
        f"hypothesis {k}: {h.volume:.3g} m²·rad\n{n_out} outlier{'s' if n_out != 1 else ''} at its pose, "
        + (f"θ {lo:.1f}° to {hi:.1f}°" if h.theta_width < 2 * math.pi - 1e-9 else "any θ"),
        fontsize=7,
        color=color,
    )
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.tick_params(labelsize=6)
    for spine in ax.spines.values():
        spine.set_edgecolor(color)
    if zoomed:
        corner = _quietest_corner(ax, fitted)
        zoom = ax.inset_axes([corner[0], corner[1], 0.42, 0.42])
        zoom.set_gid(f"zoom-{k}")
        # Above the panel's own end points, which an inset's default z-order leaves on top.
        zoom.set_zorder(20)
        _paving_rects(zoom, boxes, inside)
        zoom.plot([pose_xy[0]], [pose_xy[1]], "o", color=color, ms=3, zorder=9)
        _square_limits(zoom, np.array([h.x[0], h.y[0]]), np.array([h.x[1], h.y[1]]), 0.12)
        if truth is not None:
            zoom.plot([truth[0]], [truth[1]], "*", color=TRUTH_COLOR, ms=8, mec="white", mew=0.5, zorder=10)
        zoom.set_xticks([])
        zoom.set_yticks([])
        zoom.set_facecolor("white")
        for spine in zoom.spines.values():
            spine.set_edgecolor(color)
        draw_scale_bar(zoom, gid=f"scale-{k}")
    else:
        draw_scale_bar(ax, gid=f"scale-{k}")


def _overview(
    ax: Any, result: RangeLocalization, m: Map, truth: tuple[float, float, float] | None, panels: int
) -> None:
    """The map, every box, the numbered hypotheses, the truth, and the legend below the axes."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax.set_gid("overview")
    ax.set_anchor("N")
    draw_map(ax, m, color="0.2")
    pav = result.paving
    _paving_rects(ax, pav.boxes, pav.inside)
    xmin, xmax, ymin, ymax = m.bounds
    extent = max(xmax - xmin, ymax - ymin, 1e-6)
    hyps = result.hypotheses
    for k in range(panels):
        draw_pose(ax, hyps[k].pose, SERIES_COLORS[k % len(SERIES_COLORS)], size=0.05 * extent, zorder=10)
    numbered = hyps[:MAX_NUMBERED]
    # At the representative pose, which lies in its component (a bounding box's corner may not).
    anchors = np.array([h.pose[:2] for h in numbered], dtype=float).reshape(-1, 2)
    for g, members in enumerate(label_groups(anchors, _MERGE_LABELS * extent)):
        first = members[0]
        edge = SERIES_COLORS[first % len(SERIES_COLORS)] if first < panels else "0.3"
        ax.annotate(
            ", ".join(str(i) for i in members),
            tuple(anchors[first]),
            textcoords="offset points",
            xytext=(4, 4),
            fontsize=7,
            color="black",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": edge, "lw": 0.8, "alpha": 0.9},
            zorder=13,
            gid=f"hyp-label-{g}",
        )
    handles: list[Any] = [
        Patch(color=INSIDE_COLOR, label="inside (every pose feasible)"),
        Patch(color=BOUNDARY_COLOR, label="boundary (undecided)"),
    ]
    for k in range(panels):
        col = SERIES_COLORS[k % len(SERIES_COLORS)]
        handles.append(Line2D([], [], marker="o", ls="-", color=col, ms=4, label=f"hypothesis {k} (panel)"))
    if panels:
        handles.append(
            Line2D(
                [], [], marker="x", ls="", color=OUTLIER_COLOR, ms=4, label="reading explained by no facet"
            )
        )
    if truth is not None:
        draw_pose(ax, np.array(truth), TRUTH_COLOR, size=0.05 * extent, zorder=12)
        ax.plot([truth[0]], [truth[1]], "*", color=TRUTH_COLOR, ms=10, mec="white", mew=0.5, zorder=12)
        handles.append(Line2D([], [], marker="*", ls="", color=TRUTH_COLOR, ms=8, label="truth"))
    if len(hyps) > MAX_NUMBERED:
        handles.append(
            Patch(color="none", label=f"{len(hyps) - MAX_NUMBERED} smaller hypotheses not numbered")
        )
    legend = ax.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, fontsize=7, frameon=False
    )
    legend.set_gid("legend")
    state = "" if pav.complete else f", stopped early ({pav.stats.stop_reason})"
    ax.set_title(
        f"{m.name}: {len(hyps)} hypothes{'is' if len(hyps) == 1 else 'es'}, numbered by volume, "
        f"outer volume {pav.outer_volume:.3g} m²·rad{state}",
        fontsize=9,
    )


def localization_figure(
    result: RangeLocalization,
    m: Map,
    scan: Scan,
    truth: tuple[float, float, float] | None = None,
    panels: int = MAX_PANELS,
) -> Any:
    """The figure: the overview on the left, one panel per hypothesis (largest first) on the right.

    Parameters
    ----------
    result
        The localization.
    m, scan
        Its map and readings.
    truth
        A known pose ``(x, y, theta)`` to draw, if any.
    panels
        At most this many hypotheses get a panel.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    shown = min(panels, len(result.hypotheses))
    xmin, xmax, ymin, ymax = m.bounds
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    over_w = 6.5
    over_h = min(max(over_w * aspect, 3.0), 8.0) + 1.6
    # As many rows of panels as fit beside the overview; the rest go into more columns.
    rows = max(1, min(shown, int(over_h // (_PANEL_SIZE + 0.2))))
    cols = math.ceil(shown / rows)
    fig = plt.figure(
        figsize=(over_w + cols * _PANEL_SIZE, max(over_h, rows * (_PANEL_SIZE + 0.2))), layout="constrained"
    )
    grid = fig.add_gridspec(rows, 1 + cols, width_ratios=[over_w] + [_PANEL_SIZE] * cols)
    _overview(fig.add_subplot(grid[:, 0]), result, m, truth, shown)
    for k in range(shown):
        _panel(fig.add_subplot(grid[k // cols, 1 + k % cols]), k, result, m, scan, truth)
    return fig


def localization_svg(
    result: RangeLocalization,
    m: Map,
    scan: Scan,
    truth: tuple[float, float, float] | None = None,
    panels: int = MAX_PANELS,
) -> str:
    """:func:`localization_figure` as deterministic SVG text."""
    return svg_text(localization_figure(result, m, scan, truth, panels))
