"""Where the components of a paving lie: bounds, heading arc, volumes, weighted centre.

One component at a time (:func:`extent`, :func:`weighted_centre`), or every
component of a paving at once (:func:`component_extents`). An ambiguous paving
has hundreds of components of a few boxes each, where a call per component
costs far more than its arithmetic; those go a size at a time, as rows of one
array, and get the same numbers to the last bit.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from localizer.core.angles import TWO_PI, wrap_turn, wrap_turn_float
from localizer.ranges.paving import Paving

#: Components of up to this many boxes are summarised as rows of one array, a size at a time.
#: numpy adds fewer than eight numbers left to right, so a row's sum, and a row's sum with zeros
#: where a mask leaves numbers out, is the one the component alone gets (from eight on it adds
#: in eight interleaved partial sums, which zeros would shift).
SMALL_COMPONENT = 7


@dataclass(frozen=True)
class Extent:
    """Where a component of a paving lies, and how much of it is proven: bounds, heading arc,
    volumes (m²·rad) and box counts."""

    x: tuple[float, float]
    y: tuple[float, float]
    theta_from: float
    theta_width: float
    volume: float
    inside_volume: float
    inside_boxes: int
    boundary_boxes: int


def box_centres(boxes: np.ndarray) -> np.ndarray:
    """The centres ``(..., 3)`` of boxes ``(..., 6)``.

    Examples
    --------
    >>> box_centres(np.array([[0.0, 1.0, 2.0, 4.0, 0.0, 0.5]])).tolist()
    [[0.5, 3.0, 0.25]]
    """
    return 0.5 * (boxes[..., 0::2] + boxes[..., 1::2])


def heading_arc(lo: np.ndarray, hi: np.ndarray, periodic: bool) -> tuple[float, float]:
    """Smallest arc ``(start, width)`` covering the heading intervals.

    With ``periodic``, headings are taken modulo ``2π`` and ``start`` lies in
    ``[0, 2π)``: the arc is the circle less its largest gap.

    Examples
    --------
    >>> start, width = heading_arc(np.array([6.0, 0.0]), np.array([2 * np.pi, 0.5]), True)
    >>> round(start, 3), round(width, 3)
    (6.0, 0.783)
    >>> start, width = heading_arc(np.array([-0.1, 0.05]), np.array([0.1, 0.08]), True)
    >>> round(start, 3), round(width, 3)  # across 0: from -0.1 (as 2π - 0.1) to 0.1
    (6.183, 0.2)
    """
    if periodic and not len(lo):
        return 0.0, TWO_PI
    return heading_arcs(lo[None, :], hi[None, :], periodic)[0]


def heading_arcs(lo: np.ndarray, hi: np.ndarray, periodic: bool) -> list[tuple[float, float]]:
    """:func:`heading_arc` of each row of ``(g, m)`` heading intervals (``m ≥ 1``, each ``lo ≤ hi``).

    Examples
    --------
    >>> arcs = heading_arcs(np.array([[0.0, 1.0], [3.0, 0.0]]), np.array([[0.5, 2.0], [4.0, 0.5]]), False)
    >>> [(float(a), float(w)) for a, w in arcs]
    [(0.0, 2.0), (0.0, 4.0)]
    """
    if not periodic:
        first, last = lo.min(axis=1), hi.max(axis=1)
        return [(float(a), float(b - a)) for a, b in zip(first, last, strict=True)]
    width = hi - lo
    full = (width >= TWO_PI).any(axis=1)
    start = wrap_turn(lo)
    end = start + width
    # Three copies of the circle on the line: on [0, 4π) their union is exactly the
    # periodic union, so every gap of the circle shows once with its left end in [0, 2π).
    # With start in [0, 2π) the copies of the starts lie apart (start - 2π < 0 <= start <
    # 2π <= start + 2π) and a shift keeps the order (rounding is monotone): one sort of
    # `start` orders all three. The ends are sorted on their own (each copy alone, then the
    # three merged: a stable sort merges sorted runs in linear time): a gap follows the m-th
    # smallest end exactly when the (m+1)-th smallest start lies past it, since every end is
    # at or after its own start, and it is the gap between them. Elsewhere that difference is
    # never positive. No sort carries the ends along with their starts (argsort and gathers
    # took three quarters of the time).
    s = np.sort(start, axis=1)
    e = np.sort(end, axis=1)
    a3 = np.concatenate([s - TWO_PI, s, s + TWO_PI], axis=1)
    b3 = np.sort(np.concatenate([e - TWO_PI, e, e + TWO_PI], axis=1), axis=1, kind="stable")
    gaps = a3[:, 1:] - b3[:, :-1]
    window = (b3[:, :-1] >= 0.0) & (b3[:, :-1] < TWO_PI)
    gaps = np.where(window, gaps, -np.inf)
    rows = np.arange(len(lo))
    k = np.argmax(gaps, axis=1)
    # The arc runs from the gap's right end round to its left end.
    gap, right, left = gaps[rows, k], a3[rows, k + 1], b3[rows, k]
    arcs = []
    for r in range(len(lo)):
        if full[r] or not gap[r] > 0:
            arcs.append((0.0, TWO_PI))
        else:
            arcs.append((wrap_turn_float(right[r]), max(float(left[r] + TWO_PI - right[r]), 0.0)))
    return arcs


def circular_mean(theta: np.ndarray, weights: np.ndarray) -> float:
    """Weighted circular mean in ``[0, 2π)``.

    Examples
    --------
    >>> circular_mean(np.array([-1e-17]), np.array([1.0]))  # np.mod alone gives 2π here
    0.0
    """
    c = float(np.sum(weights * np.cos(theta)))
    s = float(np.sum(weights * np.sin(theta)))
    return wrap_turn_float(np.arctan2(s, c))


def extent(paving: Paving, vol: np.ndarray, sel: np.ndarray) -> Extent:
    """The :class:`Extent` of the boxes ``sel`` of ``paving`` (``vol``: the volume of each box)."""
    return _extent_of(paving.boxes[sel], vol[sel], paving.inside[sel], paving.periodic)


def _extent_of(b: np.ndarray, w: np.ndarray, ins: np.ndarray, periodic: bool) -> Extent:
    """The :class:`Extent` of boxes ``b`` with volumes ``w``, inside where ``ins``."""
    start, width = heading_arc(b[:, 4], b[:, 5], periodic)
    return Extent(
        x=(float(b[:, 0].min()), float(b[:, 1].max())),
        y=(float(b[:, 2].min()), float(b[:, 3].max())),
        theta_from=start,
        theta_width=width,
        volume=float(w.sum()),
        inside_volume=float(w[ins].sum()),
        inside_boxes=int(ins.sum()),
        boundary_boxes=int((~ins).sum()),
    )


def weighted_centre(centre: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Volume-weighted centre of box centres (equal weights when every box is flat)."""
    w_safe = w if w.sum() > 0 else np.ones(len(w))
    x = float(np.average(centre[:, 0], weights=w_safe))
    y = float(np.average(centre[:, 1], weights=w_safe))
    return np.array([x, y, circular_mean(centre[:, 2], w_safe)])


def by_size(groups: list[np.ndarray], largest: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The groups of each size from 1 to ``largest``: their indices, and their members as rows.

    Examples
    --------
    >>> [(c.tolist(), m.tolist()) for c, m in by_size([np.array([4, 7]), np.array([5]), np.array([2, 3])], 2)]
    [([1], [[5]]), ([0, 2], [[4, 7], [2, 3]])]
    """
    sizes = np.array([len(g) for g in groups], dtype=np.int64)
    for size in range(1, largest + 1):
        comps = np.flatnonzero(sizes == size)
        if len(comps):
            yield comps, np.stack([groups[c] for c in comps])


def component_extents(
    paving: Paving, vol: np.ndarray, groups: list[np.ndarray]
) -> tuple[list[Extent], np.ndarray]:
    """:func:`extent` and :func:`weighted_centre` of every group of boxes, the same numbers.

    Parameters
    ----------
    paving, vol
        The paving and the volume of each of its boxes.
    groups
        The boxes of each component (indices into the paving, none empty).

    Returns
    -------
    extents, centres
        One :class:`Extent` per group and ``(len(groups), 3)`` weighted centres.
    """
    boxes = paving.boxes
    extents: list[Extent | None] = [None] * len(groups)
    centres = np.empty((len(groups), 3))
    small = np.zeros(len(groups), dtype=bool)
    for comps, sel in by_size(groups, SMALL_COMPONENT):
        small[comps] = True
        b, w, ins = boxes[sel], vol[sel], paving.inside[sel]
        arcs = heading_arcs(b[..., 4], b[..., 5], paving.periodic)
        x_lo, x_hi, y_lo, y_hi = b[..., 0].min(1), b[..., 1].max(1), b[..., 2].min(1), b[..., 3].max(1)
        volume, inside_volume = w.sum(axis=1), np.where(ins, w, 0.0).sum(axis=1)
        n_inside = ins.sum(axis=1)
        for r, c in enumerate(comps.tolist()):
            extents[c] = Extent(
                x=(float(x_lo[r]), float(x_hi[r])),
                y=(float(y_lo[r]), float(y_hi[r])),
                theta_from=arcs[r][0],
                theta_width=arcs[r][1],
                volume=float(volume[r]),
                inside_volume=float(inside_volume[r]),
                inside_boxes=int(n_inside[r]),
                boundary_boxes=int(sel.shape[1] - n_inside[r]),
            )
        centres[comps] = _weighted_centres(box_centres(b), w)
    for c in np.flatnonzero(~small).tolist():
        sel = groups[c]
        b, w = boxes[sel], vol[sel]  # gathered once for both
        extents[c] = _extent_of(b, w, paving.inside[sel], paving.periodic)
        centres[c] = weighted_centre(box_centres(b), w)
    return extents, centres  # type: ignore[return-value]


def _weighted_centres(centre: np.ndarray, w: np.ndarray) -> np.ndarray:
    """:func:`weighted_centre` of each row of ``(g, m, 3)`` centres with ``(g, m)`` weights."""
    w_safe = np.where((w.sum(axis=1) > 0)[:, None], w, 1.0)
    x = np.average(centre[..., 0], axis=1, weights=w_safe)
    y = np.average(centre[..., 1], axis=1, weights=w_safe)
    c = (w_safe * np.cos(centre[..., 2])).sum(axis=1)
    s = (w_safe * np.sin(centre[..., 2])).sum(axis=1)
    theta = [wrap_turn_float(np.arctan2(sr, cr)) for sr, cr in zip(s.tolist(), c.tolist(), strict=True)]
    return np.column_stack([x, y, theta])
