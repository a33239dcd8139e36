"""Hypotheses: one per connected component of inside ∪ boundary (METHOD.md §1.7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.components import label_components, touching_pairs
from localizer.paving import Paving
from localizer.pointcheck import explain
from localizer.scans import Scan

TWO_PI = 2 * np.pi


@dataclass(frozen=True)
class Hypothesis:
    """One connected part of the paving: a matching hypothesis.

    Attributes
    ----------
    pose
        ``(3,)`` representative pose: volume-weighted centre, circular mean heading in ``[0, 2π)``.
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
        Whether ``pose`` itself satisfies the outlier bound (a centre of a
        curved component may not).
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


def heading_arc(lo: np.ndarray, hi: np.ndarray, periodic: bool) -> tuple[float, float]:
    """Smallest arc ``(start, width)`` covering the heading intervals.

    Examples
    --------
    >>> start, width = heading_arc(np.array([6.0, 0.0]), np.array([2 * np.pi, 0.5]), True)
    >>> round(start, 3), round(width, 3)
    (6.0, 0.783)
    """
    if not periodic:
        return float(lo.min()), float(hi.max() - lo.min())
    start = np.mod(lo, TWO_PI)
    end = start + np.minimum(hi - lo, TWO_PI)
    # Unroll the circle twice so that every gap shows between two sorted intervals.
    a2 = np.concatenate([start, start + TWO_PI])
    b2 = np.concatenate([end, end + TWO_PI])
    order = np.argsort(a2, kind="stable")
    a2, b2 = a2[order], b2[order]
    reach = np.maximum.accumulate(b2)
    gaps = a2[1:] - reach[:-1]
    window = (reach[:-1] >= a2[0]) & (reach[:-1] < a2[0] + TWO_PI)
    gaps = np.where(window, gaps, -np.inf)
    k = int(np.argmax(gaps))
    if not gaps[k] > 0:
        return 0.0, TWO_PI
    arc_start = a2[k + 1]
    return float(np.mod(arc_start, TWO_PI)), float(reach[k] + TWO_PI - arc_start)


def circular_mean(theta: np.ndarray, weights: np.ndarray) -> float:
    """Weighted circular mean in ``[0, 2π)``."""
    c = float(np.sum(weights * np.cos(theta)))
    s = float(np.sum(weights * np.sin(theta)))
    return float(np.mod(np.arctan2(s, c), TWO_PI))


def find_hypotheses(
    paving: Paving, facets: np.ndarray, scan: Scan, outliers: int
) -> tuple[list[Hypothesis], np.ndarray]:
    """Split the paving into hypotheses and explain the readings at each.

    Returns
    -------
    hypotheses, labels
        Hypotheses ordered by decreasing volume, and ``(k,)`` the hypothesis
        index of each box of the paving.
    """
    boxes = paving.boxes
    if len(boxes) == 0:
        return [], np.zeros(0, dtype=np.int64)
    p, q = touching_pairs(boxes, paving.periodic)
    labels = label_components(len(boxes), p, q)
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
        pose = np.array([x, y, th])
        facet_used, ok_used = explain(facets, used_scan, pose)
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
            )
        )
    return hyps, labels
