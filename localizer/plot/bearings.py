"""SVG plot of bearing solutions: the map, the landmarks, each pose with its
bearing rays (inliers solid blue, outliers dashed red, each as long as the range
to its landmark) and 95 % position ellipse, and the true pose when known.
Scans without an acceptable pose are drawn in orange."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from localizer.bearings.solve import BearingSolution
from localizer.core.map import Map
from localizer.plot.common import draw_map, draw_pose, new_figure, save_svg

#: Radius of the 95 % confidence ellipse of a 2-D Gaussian, in standard deviations.
_CHI2_2D_95 = math.sqrt(5.991464547107979)
#: Beyond this many scans only the poses are drawn, not every ray.
MAX_SCANS_WITH_RAYS = 20


def _ellipse(cov: np.ndarray) -> tuple[float, float, float] | None:
    """Width, height and angle (deg) of the 95 % ellipse of a 2×2 covariance."""
    c = cov[:2, :2]
    if not np.isfinite(c).all():
        return None
    vals, vecs = np.linalg.eigh(c)
    vals = np.maximum(vals, 0.0)
    angle = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))
    return 2 * _CHI2_2D_95 * math.sqrt(vals[1]), 2 * _CHI2_2D_95 * math.sqrt(vals[0]), angle


def plot_bearings(
    m: Map,
    solutions: Sequence[tuple[BearingSolution, np.ndarray, np.ndarray]],
    path: str | Path,
    truth: Sequence[float] | None = None,
    title: str | None = None,
) -> None:
    """Write the plot to ``path`` (SVG).

    Parameters
    ----------
    m
        The map (facets and landmarks are drawn).
    solutions
        ``(solution, landmark positions (n, 2), bearings (n,) rad)`` per scan.
    path
        Output file; written atomically.
    truth
        True pose ``(x, y, theta)`` to draw, if known.
    title
        Figure title.
    """
    from matplotlib.patches import Ellipse

    fig, axes = new_figure()
    ax = axes[0]
    draw_map(ax, m)
    with_rays = len(solutions) <= MAX_SCANS_WITH_RAYS
    xmin, xmax, ymin, ymax = m.bounds
    reach = 1.5 * max(xmax - xmin, ymax - ymin, 1.0)
    labelled = False
    for sol, lm, beta in solutions:
        if not np.isfinite(sol.pose).all():
            continue
        x, y, t = (float(v) for v in sol.pose)
        if with_rays:
            dist = np.hypot(lm[:, 0] - x, lm[:, 1] - y)
            for k in range(len(beta)):
                length = dist[k] if np.isfinite(dist[k]) else reach
                d = t + float(beta[k])
                end = (x + length * math.cos(d), y + length * math.sin(d))
                inlier = bool(sol.inliers[k])
                ax.plot(
                    [x, end[0]],
                    [y, end[1]],
                    "-" if inlier else "--",
                    color="tab:blue" if inlier else "tab:red",
                    lw=0.8,
                    alpha=0.8,
                    zorder=3,
                )
        ell = _ellipse(sol.covariance)
        if ell is not None:
            w, h, angle = ell
            ax.add_patch(Ellipse((x, y), w, h, angle=angle, fill=False, color="tab:purple", lw=1.0, zorder=5))
        color = "tab:blue" if sol.solved else "tab:orange"
        draw_pose(ax, sol.pose, color, size=0.05 * reach, label=None if labelled else "estimate")
        labelled = True
    # Keep every pose in view, even one outside the map.
    points = [s.pose[:2] for s, _, _ in solutions if np.isfinite(s.pose).all()]
    if truth is not None:
        points.append(np.asarray(truth, dtype=float)[:2])
    if points:
        pts = np.array(points)
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        pad = 0.05 * reach
        ax.set_xlim(min(x0, pts[:, 0].min() - pad), max(x1, pts[:, 0].max() + pad))
        ax.set_ylim(min(y0, pts[:, 1].min() - pad), max(y1, pts[:, 1].max() + pad))
    if truth is not None:
        draw_pose(ax, np.asarray(truth, dtype=float), "tab:green", size=0.05 * reach, label="truth")
    if labelled or truth is not None:
        ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    save_svg(fig, path)
