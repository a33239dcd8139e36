"""Shared pieces of the SVG plots: figure set-up, the map, deterministic saving.

matplotlib is imported lazily here so that commands that do not plot start fast.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.errors import OptionError

#: The true pose, in every plot.
TRUTH_COLOR = "#d62728"
#: One colour per numbered hypothesis or estimate, in order.
SERIES_COLORS = ("#1f77b4", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#ff7f0e")
#: Output suffixes :func:`render` knows.
RENDER_SUFFIXES = (".svg", ".png", ".pdf")


def new_figure(ncols: int = 1, width: float = 7.0, height: float = 6.0) -> tuple[Any, Any]:
    """A matplotlib figure on the Agg/SVG backend and its axes."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width * ncols, height), squeeze=False)
    return fig, axes[0]


def draw_map(ax: Any, m: Map, color: str = "black", zorder: float = 2) -> None:
    """Draw the facets of ``m`` (with a tick on the reflecting side) and its landmarks.

    ``zorder``: of the facets (the landmarks two above); raise it to draw the map over sets.
    """
    from matplotlib.collections import LineCollection

    if len(m.facets):
        segs = m.facets.reshape(-1, 2, 2)
        ax.add_collection(LineCollection(segs, colors=color, linewidths=1.2, zorder=zorder))
    if len(m.landmarks):
        ax.plot(m.landmarks[:, 0], m.landmarks[:, 1], "^", color="tab:green", ms=6, zorder=zorder + 2)
        for lid, p in zip(m.landmark_ids, m.landmarks, strict=True):
            ax.annotate(lid, p, textcoords="offset points", xytext=(3, 3), fontsize=7)
    xmin, xmax, ymin, ymax = m.bounds
    pad = 0.05 * max(xmax - xmin, ymax - ymin, 1e-6)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_pose(
    ax: Any, pose: np.ndarray, color: str, size: float = 0.3, label: str | None = None, zorder: float = 6
) -> None:
    """A pose as a dot with a heading arrow."""
    x, y, t = (float(v) for v in pose)
    ax.plot([x], [y], "o", color=color, ms=4, zorder=zorder, label=label)
    ax.annotate(
        "",
        xy=(x + size * np.cos(t), y + size * np.sin(t)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5},
        zorder=zorder,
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


def render(fig: Any, suffix: str) -> str | bytes:
    """``fig`` as SVG text, or PNG or PDF bytes, by the output name's suffix; closes it.

    Every format is written with fixed metadata, so equal inputs give equal output.

    Parameters
    ----------
    fig
        A matplotlib figure.
    suffix
        ``".svg"``, ``".png"`` or ``".pdf"`` (any case; the dot is optional).

    Raises
    ------
    OptionError
        For another suffix.
    """
    import matplotlib.pyplot as plt

    kind = suffix.lower().lstrip(".")
    if f".{kind}" not in RENDER_SUFFIXES:
        plt.close(fig)
        raise OptionError(f"{suffix!r}: a plot is written as {', '.join(RENDER_SUFFIXES)}", "suffix")
    if kind == "svg":
        return svg_text(fig)
    buf = io.BytesIO()
    # PDF: no creation date; PNG: no version string, so reruns give equal bytes.
    metadata = (
        {"Creator": "localize", "Producer": "localize", "CreationDate": None}
        if kind == "pdf"
        else {"Software": "localize"}
    )
    try:
        fig.savefig(buf, format=kind, metadata=metadata, dpi=150)
    finally:
        plt.close(fig)
    return buf.getvalue()


def nice_length(span: float) -> float:
    """The largest round length (1, 2 or 5 times a power of ten) up to a third of ``span``, for a scale bar.

    Examples
    --------
    >>> nice_length(0.12), nice_length(3.0), nice_length(70.0)
    (0.02, 1.0, 20.0)
    """
    target = max(span, 1e-12) / 3
    power = 10.0 ** np.floor(np.log10(target))
    for step in (5.0, 2.0, 1.0):
        if step * power <= target:
            return float(round(step * power, 12))
    return float(power)


def length_label(length: float) -> str:
    """A length with a unit people read: ``"5 cm"``, ``"2 mm"``, ``"20 m"``.

    Examples
    --------
    >>> length_label(0.05), length_label(0.002), length_label(20.0), length_label(0.5)
    ('5 cm', '2 mm', '20 m', '50 cm')
    """
    if length >= 1:
        return f"{length:g} m"
    if length >= 0.01:
        return f"{length * 100:g} cm"
    return f"{length * 1000:g} mm"


def draw_scale_bar(ax: Any, gid: str | None = None) -> float:
    """A scale bar in the lower left of ``ax`` (data limits already set); returns its length (m)."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    length = nice_length(x1 - x0)
    bx, by = x0 + 0.06 * (x1 - x0), y0 + 0.07 * (y1 - y0)
    (line,) = ax.plot([bx, bx + length], [by, by], "-", color="black", lw=2, solid_capstyle="butt", zorder=9)
    text = ax.text(
        bx + length / 2,
        by + 0.03 * (y1 - y0),
        length_label(length),
        ha="center",
        va="bottom",
        fontsize=6,
        zorder=9,
    )
    if gid is not None:
        line.set_gid(gid)
        text.set_gid(f"{gid}-label")
    return length
