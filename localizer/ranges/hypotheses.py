"""Hypotheses: one per connected component of inside ∪ boundary (METHOD.md §1.7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.core.angles import TWO_PI, wrap_turn, wrap_turn_float
from localizer.core.scan import Scan
from localizer.geometry.distfield import FacetGrid
from localizer.ranges.components import label_touching
from localizer.ranges.options import POINTCHECK_GRID_FROM_FACETS
from localizer.ranges.paving import Paving
from localizer.ranges.pointcheck import explain

# Cell size (m) of the facet grid of the point checks on large maps.
_GRID_CELL = 2.0



@dataclass(frozen=True)
class Hypothesis:
    """One connected part of the paving: a matching hypothesis.

    Attributes
    ----------
    pose
        ``(3,)`` representative pose: the centre of the component's box nearest to
        its volume-weighted centre (inside boxes first) at which the readings are
        consistent; the weighted centre itself when no such box centre is found.
    x, y
        Bounding intervals (m).
    theta_from, theta_width
        Heading arc: from ``theta_from`` (in ``[0, 2π)``) counter-clockwise over ``theta_width``.
    volume, inside_volume
        Volume of the component and of its inside boxes (m²·rad).
    inside_boxes, boundary_boxes
        Box counts.
    facet
        ``(n,)`` facet explaining each reading at ``pose`` (``-1``: outlier there, or no return).
    consistent
        ``(n,)`` whether each reading is consistent at ``pose``.
    pose_feasible
        Whether ``pose`` itself satisfies the outlier bound.
    centre
        ``(3,)`` volume-weighted centre, circular mean heading in ``[0, 2π)`` (it
        may lie outside a thin or curved component).
    """

    pose: np.ndarray
    x: tuple[float, float]
    y: tuple[float, float]
    theta_from: float
    theta_width: float
    volume: float
    inside_volume: float
    inside_boxes: int
    boundary_boxes: int
    facet: np.ndarray
    consistent: np.ndarray
    pose_feasible: bool
    centre: np.ndarray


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
    if not periodic:
        return float(lo.min()), float(hi.max() - lo.min())
    width = hi - lo
    if not len(lo) or (width >= TWO_PI).any():
        return 0.0, TWO_PI
    start = wrap_turn(lo)
    end = start + width
    # Three copies of the circle on the line: on [0, 4π) their union is exactly the
    # periodic union, so every gap of the circle shows once with its left end in [0, 2π).
    a3 = np.concatenate([start - TWO_PI, start, start + TWO_PI])
    b3 = np.concatenate([end - TWO_PI, end, end + TWO_PI])
    order = np.argsort(a3, kind="stable")
    a3, b3 = a3[order], b3[order]
    reach = np.maximum.accumulate(b3)
    gaps = a3[1:] - reach[:-1]
    window = (reach[:-1] >= 0.0) & (reach[:-1] < TWO_PI)
    gaps = np.where(window, gaps, -np.inf)
    k = int(np.argmax(gaps))
    if not gaps[k] > 0:
        return 0.0, TWO_PI
    # The arc runs from the gap's right end round to its left end.
    return wrap_turn_float(a3[k + 1]), max(float(reach[k] + TWO_PI - a3[k + 1]), 0.0)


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


def _representative(
    facets: np.ndarray,
    scan: Scan,
    mean_pose: np.ndarray,
    centres: np.ndarray,
    ins_first: np.ndarray,
    need: int,
    grid: FacetGrid | None = None,
    tries: int = 32,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A feasible pose near the weighted centre: box centres tried nearest first, inside boxes first.

    Returns the pose and its matching (facet per reading, consistency per reading).
    """
    facet, ok = explain(facets, scan, mean_pose, grid)
    if ok.sum() >= need:
        return mean_pose, facet, ok
    d_theta = np.abs((centres[:, 2] - mean_pose[2] + np.pi) % TWO_PI - np.pi)
    dist = np.hypot(centres[:, 0] - mean_pose[0], centres[:, 1] - mean_pose[1]) + d_theta
    order = np.lexsort((dist, ~ins_first))[:tries]
    for k in order:
        q = centres[k].copy()
        q[2] = np.mod(q[2], TWO_PI)
        f, o = explain(facets, scan, q, grid)
        if o.sum() >= need:
            return q, f, o
    return mean_pose, facet, ok


def find_hypotheses(
    paving: Paving, facets: np.ndarray, scan: Scan, outliers: int, labels: np.ndarray | None = None
) -> tuple[list[Hypothesis], np.ndarray]:
    """Split the paving into hypotheses and explain the readings at each.

    ``labels`` (``(k,)`` integers from 0) groups the boxes instead of their
    connected components (a tracker joins parts that lie within a cell).

    Returns
    -------
    hypotheses, labels
        Hypotheses ordered by decreasing volume, and ``(k,)`` the hypothesis
        index of each box of the paving.
    """
    boxes = paving.boxes
    if len(boxes) == 0:
        return [], np.zeros(0, dtype=np.int64)
    labels = label_touching(boxes, paving.periodic) if labels is None else np.asarray(labels, dtype=np.int64)
    vol = paving.volumes
    n_comp = int(labels.max()) + 1
    comp_vol = np.bincount(labels, weights=vol, minlength=n_comp)
    first_x = np.full(n_comp, np.inf)
    np.minimum.at(first_x, labels, boxes[:, 0])
    order = np.lexsort((first_x, -comp_vol))
    rank = np.empty(n_comp, dtype=np.int64)
    rank[order] = np.arange(n_comp)
    labels = rank[labels]
    used = scan.has_return
    used_scan = scan.subset(used)
    need = int(used.sum()) - outliers
    # On large maps each reading looks only at the facets near its sector.
    grid = FacetGrid.build(facets, _GRID_CELL) if len(facets) >= POINTCHECK_GRID_FROM_FACETS else None
    hyps = []
    by_label = np.argsort(labels, kind="stable")
    cuts = np.searchsorted(labels[by_label], np.arange(n_comp + 1))
    for c in range(n_comp):
        sel = by_label[cuts[c] : cuts[c + 1]]
        b, w = boxes[sel], vol[sel]
        w_safe = w if w.sum() > 0 else np.ones(len(w))
        centre = 0.5 * (b[:, 0::2] + b[:, 1::2])
        x = float(np.average(centre[:, 0], weights=w_safe))
        y = float(np.average(centre[:, 1], weights=w_safe))
        th = circular_mean(centre[:, 2], w_safe)
        mean_pose = np.array([x, y, th])
        pose, facet_used, ok_used = _representative(
            facets, used_scan, mean_pose, centre, ins_first=paving.inside[sel], need=need, grid=grid
        )
        facet = np.full(len(scan), -1)
        consistent = np.zeros(len(scan), dtype=bool)
        facet[used] = facet_used
        consistent[used] = ok_used
        start, width = heading_arc(b[:, 4], b[:, 5], paving.periodic)
        ins = paving.inside[sel]
        hyps.append(
            Hypothesis(
                pose=pose,
                x=(float(b[:, 0].min()), float(b[:, 1].max())),
                y=(float(b[:, 2].min()), float(b[:, 3].max())),
                theta_from=start,
                theta_width=width,
                volume=float(w.sum()),
                inside_volume=float(w[ins].sum()),
                inside_boxes=int(ins.sum()),
                boundary_boxes=int((~ins).sum()),
                facet=facet,
                consistent=consistent,
                pose_feasible=bool(ok_used.sum() >= need),
                centre=mean_pose,
            )
        )
    return hyps, labels
