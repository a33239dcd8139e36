"""Plot of bearing solutions: the map, the landmarks, each pose with its bearing rays (inliers
solid, outliers dashed and labelled with the landmark they claimed, each as long as the range
to that landmark), the 95 % position ellipse, and the true pose when known.

One scan gets a zoom on its estimate, where the ellipse is drawn at its true size with a
scale bar; several scans get their ellipses enlarged by a stated factor. The legend stands
beside the map, off the landmarks. Scans without an acceptable pose are drawn in grey.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from localizer.bearings.results import BearingSolution
from localizer.core.map import Map
from localizer.plot.common import TRUTH_COLOR, draw_map, draw_pose, draw_scale_bar, nice_length, svg_text

#: Radius of the 95 % confidence ellipse of a 2-D Gaussian, in standard deviations.
_CHI2_2D_95 = math.sqrt(5.991464547107979)
#: Two-sided 95 % quantile of a Gaussian, for the heading.
_Z_95 = 1.959963984540054
#: Beyond this many scans only the poses are drawn, not every ray.
MAX_SCANS_WITH_RAYS = 20
#: Up to this many scans the outlier rays are labelled.
MAX_SCANS_LABELLED = 3
#: With several scans, ellipses smaller than this share of the map are enlarged to it.
_ELLIPSE_SHARE = 0.03
ESTIMATE_COLOR = "#1f77b4"
INLIER_COLOR = "#1f77b4"
OUTLIER_COLOR = "#ff7f0e"
ELLIPSE_COLOR = "#9467bd"
UNSOLVED_COLOR = "0.5"


def ellipse_axes(cov: np.ndarray) -> tuple[float, float, float] | None:
    """Width, height and angle (deg) of the 95 % ellipse of the position block of ``cov``.

    Examples
    --------
    >>> w, h, a = ellipse_axes(np.diag([4.0, 1.0, 0.1]))
    >>> round(w, 3), round(h, 3), round(a, 1)  # 2 · 2.448 · (2, 1), major axis along x
    (9.791, 4.895, 0.0)
    """
    c = np.asarray(cov, dtype=float)[:2, :2]
    if not np.isfinite(c).all():
        return None
    vals, vecs = np.linalg.eigh(c)
    vals = np.maximum(vals, 0.0)
    angle = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1])) % 180.0
    return 2 * _CHI2_2D_95 * math.sqrt(vals[1]), 2 * _CHI2_2D_95 * math.sqrt(vals[0]), angle


def ellipse_scale(sizes: Sequence[float], extent: float) -> float:
    """The enlargement (1, 2 or 5 times a power of ten, at least 1) that brings the largest
    ellipse size in ``sizes`` to about ``_ELLIPSE_SHARE`` of ``extent``.

    Examples
    --------
    >>> ellipse_scale([0.01, 0.02], 10.0), ellipse_scale([1.0], 10.0), ellipse_scale([], 10.0)
    (10.0, 1.0, 1.0)
    """
    largest = max((s for s in sizes if s > 0 and math.isfinite(s)), default=0.0)
    if largest == 0.0 or largest >= _ELLIPSE_SHARE * extent:
        return 1.0
    return max(1.0, nice_length(3 * _ELLIPSE_SHARE * extent / largest))


def landmark_names(m: Map, positions: np.ndarray) -> list[str]:
    """The map's id of each landmark position (``"?"`` where none is at that place)."""
    names = []
    for p in np.asarray(positions, dtype=float).reshape(-1, 2):
        if len(m.landmarks):
            d = np.hypot(m.landmarks[:, 0] - p[0], m.landmarks[:, 1] - p[1])
            k = int(np.argmin(d))
            names.append(m.landmark_ids[k] if d[k] <= 1e-9 * max(1.0, float(np.abs(p).max())) else "?")
        else:
            names.append("?")
    return names


def _exit_distance(x: float, y: float, direction: float, view: tuple[float, float, float, float]) -> float:
    """Distance along ``direction`` from ``(x, y)`` to the edge of ``view`` (xmin, xmax, ymin, ymax),
    less a margin; ``0`` from outside it.

    Examples
    --------
    >>> round(_exit_distance(1.0, 1.0, 0.0, (0.0, 4.0, 0.0, 2.0)), 6)  # 3 m to x = 4, less 8 %
    2.76
    """
    x0, x1, y0, y1 = view
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        return 0.0
    c, s = math.cos(direction), math.sin(direction)
    reach = math.inf
    if c > 1e-12:
        reach = min(reach, (x1 - x) / c)
    elif c < -1e-12:
        reach = min(reach, (x0 - x) / c)
    if s > 1e-12:
        reach = min(reach, (y1 - y) / s)
    elif s < -1e-12:
        reach = min(reach, (y0 - y) / s)
    return 0.92 * reach


def _rays(
    ax: Any,
    m: Map,
    sol: BearingSolution,
    lm: np.ndarray,
    beta: np.ndarray,
    reach: float,
    labelled: bool,
    view: tuple[float, float, float, float],
) -> None:
    """The bearing rays of one solution; outliers labelled with the landmark they claimed."""
    x, y, t = (float(v) for v in sol.pose)
    dist = np.hypot(lm[:, 0] - x, lm[:, 1] - y)
    names = landmark_names(m, lm) if labelled else []
    for k in range(len(beta)):
        length = dist[k] if np.isfinite(dist[k]) else reach
        d = t + float(beta[k])
        end = (x + length * math.cos(d), y + length * math.sin(d))
        inlier = bool(sol.inliers[k])
        ax.plot(
            [x, end[0]],
            [y, end[1]],
            "-" if inlier else "--",
            color=INLIER_COLOR if inlier else OUTLIER_COLOR,
            lw=0.8 if inlier else 1.1,
            alpha=0.8,
            zorder=3,
        )
        if labelled and not inlier:
            # Where the ray leaves the map's frame the label would be cut off: put it inside.
            at = min(length, _exit_distance(x, y, d, view))
            ax.annotate(
                f"claimed {names[k]}",
                (x + at * math.cos(d), y + at * math.sin(d)),
                textcoords="offset points",
                xytext=(3, -9),
                fontsize=7,
                color=OUTLIER_COLOR,
                zorder=8,
                gid=f"outlier-label-{names[k]}",
            )


def _zoom(ax: Any, sol: BearingSolution, truth: np.ndarray | None, size: tuple[float, float, float]) -> None:
    """The estimate at the scale of its ellipse: the ellipse, the heading's 95 % arc, the truth."""
    from matplotlib.patches import Ellipse, Wedge

    ax.set_gid("zoom")
    x, y, t = (float(v) for v in sol.pose)
    w, h, angle = size
    side = max(1.4 * max(w, h), 1e-6)
    note = ""
    if truth is not None:
        off = math.hypot(truth[0] - x, truth[1] - y)
        if off <= 2.5 * max(w, h, 1e-9):
            side = max(side, 2.4 * off)
        else:
            note = f"truth {off:.3g} m away, off this view"
    ax.add_patch(Ellipse((x, y), w, h, angle=angle, fill=False, color=ELLIPSE_COLOR, lw=1.2, zorder=5))
    std_t = (
        math.sqrt(max(float(sol.covariance[2, 2]), 0.0)) if np.isfinite(sol.covariance[2, 2]) else math.nan
    )
    if math.isfinite(std_t):
        half = math.degrees(min(_Z_95 * std_t, math.pi))
        ax.add_patch(
            Wedge(
                (x, y),
                0.4 * side,
                math.degrees(t) - half,
                math.degrees(t) + half,
                color=ESTIMATE_COLOR,
                alpha=0.15,
                lw=0,
                zorder=3,
            )
        )
    draw_pose(ax, sol.pose, ESTIMATE_COLOR, size=0.35 * side, zorder=7)
    if truth is not None and not note:
        draw_pose(ax, truth, TRUTH_COLOR, size=0.35 * side, zorder=8)
        ax.plot([truth[0]], [truth[1]], "*", color=TRUTH_COLOR, ms=9, mec="white", mew=0.5, zorder=9)
    ax.set_xlim(x - side / 2, x + side / 2)
    ax.set_ylim(y - side / 2, y + side / 2)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    draw_scale_bar(ax, gid="zoom-scale")
    heading = f", heading ±{half:.2g}°" if math.isfinite(std_t) else ""
    ax.set_title(f"zoom on the estimate: 95 % ellipse{heading}", fontsize=7)
    if note:
        ax.text(0.5, 0.95, note, transform=ax.transAxes, ha="center", va="top", fontsize=6, color=TRUTH_COLOR)


def bearings_figure(
    m: Map,
    solutions: Sequence[tuple[BearingSolution, np.ndarray, np.ndarray]],
    truth: Sequence[float] | None = None,
    title: str | None = None,
) -> Any:
    """The figure: the map with every estimate on the left; the legend, and for one scan a zoom
    on its estimate, on the right.

    Parameters
    ----------
    m
        The map (facets and landmarks are drawn).
    solutions
        ``(solution, landmark positions (n, 2), bearings (n,) rad)`` per scan.
    truth
        True pose ``(x, y, theta)`` to draw, if known.
    title
        Figure title.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Ellipse

    true_pose = None if truth is None else np.asarray(truth, dtype=float)
    fig = plt.figure(figsize=(10.0, 6.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[3.0, 1.35], height_ratios=[1.0, 1.3])
    ax = fig.add_subplot(grid[:, 0])
    ax.set_gid("map")
    draw_map(ax, m)
    xmin, xmax, ymin, ymax = m.bounds
    extent = max(xmax - xmin, ymax - ymin, 1.0)
    reach = 1.5 * extent
    solved = [(s, lm, b) for s, lm, b in solutions if np.isfinite(s.pose).all()]
    with_rays = len(solutions) <= MAX_SCANS_WITH_RAYS
    sizes = {id(s): ellipse_axes(s.covariance) for s, _, _ in solved}
    scale = (
        1.0 if len(solutions) == 1 else ellipse_scale([max(v[0], v[1]) for v in sizes.values() if v], extent)
    )
    for sol, lm, beta in solved:
        if with_rays:
            _rays(ax, m, sol, lm, beta, reach, len(solutions) <= MAX_SCANS_LABELLED, m.bounds)
        ell = sizes[id(sol)]
        if ell is not None:
            w, h, angle = ell
            ax.add_patch(
                Ellipse(
                    (sol.pose[0], sol.pose[1]),
                    scale * w,
                    scale * h,
                    angle=angle,
                    fill=False,
                    color=ELLIPSE_COLOR,
                    lw=1.0,
                    zorder=5,
                )
            )
        draw_pose(ax, sol.pose, ESTIMATE_COLOR if sol.solved else UNSOLVED_COLOR, size=0.05 * reach)
    # Keep every pose in view, even one outside the map.
    points = [s.pose[:2] for s, _, _ in solved] + ([true_pose[:2]] if true_pose is not None else [])
    if points:
        pts = np.array(points)
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        pad = 0.05 * reach
        ax.set_xlim(min(x0, pts[:, 0].min() - pad), max(x1, pts[:, 0].max() + pad))
        ax.set_ylim(min(y0, pts[:, 1].min() - pad), max(y1, pts[:, 1].max() + pad))
    if true_pose is not None:
        draw_pose(ax, true_pose, TRUTH_COLOR, size=0.05 * reach, zorder=7)
        ax.plot([true_pose[0]], [true_pose[1]], "*", color=TRUTH_COLOR, ms=10, mec="white", mew=0.5, zorder=8)
    handles: list[Any] = [
        Line2D([], [], marker="^", ls="", color="tab:green", ms=6, label="landmark"),
        Line2D([], [], marker="o", ls="-", color=ESTIMATE_COLOR, ms=4, label="estimate"),
    ]
    if any(not s.solved for s, _, _ in solved):
        handles.append(
            Line2D([], [], marker="o", ls="-", color=UNSOLVED_COLOR, ms=4, label="no acceptable pose")
        )
    if with_rays and solved:
        handles.append(Line2D([], [], ls="-", color=INLIER_COLOR, label="bearing, inlier"))
        if any(not np.all(s.inliers) for s, _, _ in solved):
            handles.append(Line2D([], [], ls="--", color=OUTLIER_COLOR, label="bearing, outlier"))
    if any(v is not None for v in sizes.values()):
        label = "95 % position ellipse" + ("" if scale == 1.0 else f", drawn ×{scale:g}")
        handles.append(Line2D([], [], ls="-", color=ELLIPSE_COLOR, label=label))
    if true_pose is not None:
        handles.append(Line2D([], [], marker="*", ls="", color=TRUTH_COLOR, ms=8, label="truth"))
    side = fig.add_subplot(grid[0, 1])
    side.set_axis_off()
    legend = side.legend(handles=handles, loc="upper left", fontsize=8, frameon=False)
    legend.set_gid("legend")
    if len(solved) == 1 and sizes[id(solved[0][0])] is not None:
        _zoom(fig.add_subplot(grid[1, 1]), solved[0][0], true_pose, sizes[id(solved[0][0])])
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def bearings_svg(
    m: Map,
    solutions: Sequence[tuple[BearingSolution, np.ndarray, np.ndarray]],
    truth: Sequence[float] | None = None,
    title: str | None = None,
) -> str:
    """:func:`bearings_figure` as deterministic SVG text."""
    return svg_text(bearings_figure(m, solutions, truth, title))
