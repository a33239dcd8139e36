"""SVG plot of a map alone: its facets (optionally with their reflecting side) and landmarks."""

from __future__ import annotations

from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.plot.common import draw_map, new_figure, svg_text


def facet_normal_ticks(facets: np.ndarray, length: float) -> np.ndarray:
    """Short segments ``(m, 2, 2)`` from each facet's midpoint towards its reflecting (left) side.

    Examples
    --------
    >>> facet_normal_ticks(np.array([[0.0, 0, 2, 0]]), 0.5).tolist()  # A→B along +x: left is +y
    [[[1.0, 0.0], [1.0, 0.5]]]
    """
    f = np.asarray(facets, dtype=float).reshape(-1, 4)
    mid = (f[:, :2] + f[:, 2:]) / 2
    d = f[:, 2:] - f[:, :2]
    norm = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)[:, None]
    left = np.stack([-d[:, 1], d[:, 0]], axis=1) / norm
    return np.stack([mid, mid + length * left], axis=1)


def map_figure(m: Map, title: str | None = None, normals: bool = False) -> Any:
    """The figure of ``m``, sized to its shape, with a light grid; with
    ``normals``, a tick on the reflecting side of each facet."""
    xmin, xmax, ymin, ymax = m.bounds
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    # Sized to the map so that a long corridor is not a line in a square of white.
    width = 6.5 if aspect <= 1 else max(6.5 / aspect, 3.5)
    fig, axes = new_figure(width=width, height=min(max(width * aspect, 2.5), 9.0) + 0.8)
    fig.set_layout_engine("constrained")
    ax = axes[0]
    ax.set_gid("map")
    draw_map(ax, m)
    if normals and len(m.facets):
        from matplotlib.collections import LineCollection

        ticks = facet_normal_ticks(m.facets, 0.006 * max(xmax - xmin, ymax - ymin, 1e-6))
        ax.add_collection(LineCollection(ticks, colors="tab:red", linewidths=0.6, zorder=3))
    ax.grid(True, color="0.9", lw=0.5, zorder=0)
    ax.set_axisbelow(True)
    text = f"{m.name}: {len(m.facets)} facets"
    if len(m.landmarks):
        text += f", {len(m.landmarks)} landmarks"
    text += f", {xmax - xmin:.3g} × {ymax - ymin:.3g} m"
    if normals:
        text += " (red ticks: reflecting side)"
    ax.set_title(title if title is not None else text, fontsize=10)
    return fig


def map_svg(m: Map, title: str | None = None, normals: bool = False) -> str:
    """An SVG of ``m`` (see :func:`map_figure`)."""
    return svg_text(map_figure(m, title, normals))
