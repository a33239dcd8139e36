"""Shared pieces of the SVG plots: figure set-up, the map, deterministic saving.

matplotlib is imported lazily here so that commands that do not plot start fast.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.io.outputs import write_text_atomic


def new_figure(ncols: int = 1, width: float = 7.0, height: float = 6.0) -> tuple[Any, Any]:
    """A matplotlib figure on the Agg/SVG backend and its axes."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width * ncols, height), squeeze=False)
    return fig, axes[0]


def draw_map(ax: Any, m: Map, color: str = "black") -> None:
    """Draw the facets of ``m`` (with a tick on the reflecting side) and its landmarks."""
    from matplotlib.collections import LineCollection

    if len(m.facets):
        segs = m.facets.reshape(-1, 2, 2)
        ax.add_collection(LineCollection(segs, colors=color, linewidths=1.2, zorder=2))
    if len(m.landmarks):
        ax.plot(m.landmarks[:, 0], m.landmarks[:, 1], "^", color="tab:green", ms=6, zorder=4)
        for lid, p in zip(m.landmark_ids, m.landmarks, strict=True):
            ax.annotate(lid, p, textcoords="offset points", xytext=(3, 3), fontsize=7)
    xmin, xmax, ymin, ymax = m.bounds
    pad = 0.05 * max(xmax - xmin, ymax - ymin, 1e-6)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_pose(ax: Any, pose: np.ndarray, color: str, size: float = 0.3, label: str | None = None) -> None:
    """A pose as a dot with a heading arrow."""
    x, y, t = (float(v) for v in pose)
    ax.plot([x], [y], "o", color=color, ms=4, zorder=6, label=label)
    ax.annotate(
        "",
        xy=(x + size * np.cos(t), y + size * np.sin(t)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5},
        zorder=6,
    )


def svg_text(fig: Any) -> str:
    """``fig`` as SVG text with fixed metadata and ids, so equal inputs give equal bytes; closes it."""
    import matplotlib
    import matplotlib.pyplot as plt

    buf = io.StringIO()
    try:
        with matplotlib.rc_context({"svg.hashsalt": "localize", "svg.fonttype": "none"}):
            fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": "localize"})
    finally:
        plt.close(fig)
    return buf.getvalue()


def save_svg(fig: Any, path: str | Path) -> None:
    """Save ``fig`` as deterministic SVG (see :func:`svg_text`), atomically."""
    write_text_atomic(path, svg_text(fig))
