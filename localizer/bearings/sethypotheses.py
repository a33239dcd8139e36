"""Hypotheses of a bearing paving: one per connected component, with its matching.

Each connected part of inside ∪ boundary (``θ`` periodic over a full turn) is
one matching hypothesis (METHOD.md §1.7, §3): its bounding box, volumes, a
representative pose, and at that pose which landmark explains each
measurement; the measurements no landmark explains there are its outliers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.bearings.constraints import BearingConstraints
from localizer.core.angles import TWO_PI, wrap_angle
from localizer.ranges.components import label_touching
from localizer.ranges.extent import box_centres, component_extents
from localizer.ranges.hypotheses import ranked_components
from localizer.ranges.paving import Paving


@dataclass(frozen=True)
class SetHypothesis:
    """One connected part of a bearing paving.

    Attributes
    ----------
    pose
        ``(3,)`` representative pose: the component's box centre nearest to its
        volume-weighted centre (inside boxes first) at which at least ``n − n_o``
        measurements are explained; the weighted centre when none is found.
    x, y
        Bounding intervals (m).
    theta_from, theta_width
        Heading arc from ``theta_from`` in ``[0, 2π)`` counter-clockwise over ``theta_width``.
    volume, inside_volume
        Volume of the component and of its inside boxes (m²·rad).
    inside_boxes, boundary_boxes
        Box counts.
    landmark
        ``(N,)`` row of the landmark explaining each measurement at ``pose`` (``-1``: none).
    error
        ``(N,)`` bearing error at ``pose`` (measured minus predicted, rad) for that landmark; NaN for none.
    pose_feasible
        Whether ``pose`` satisfies the outlier bound.
    centre
        ``(3,)`` volume-weighted centre, circular mean heading.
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
    landmark: np.ndarray
    error: np.ndarray
    pose_feasible: bool
    centre: np.ndarray

    @property
    def outliers(self) -> np.ndarray:
        """Indices of the measurements that no landmark explains at :attr:`pose`."""
        return np.flatnonzero(self.landmark < 0)


def explain(c: BearingConstraints, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At one pose, the landmark explaining each measurement and its bearing error.

    Among the candidate landmarks within the bounds (bearing, and range when
    given) the one with the smallest bearing error relative to its bound is
    chosen. Returns ``(landmark (N,), error (N,))`` with ``-1``/NaN where none fits.

    Examples
    --------
    >>> c = BearingConstraints.build(np.array([[1.0, 0], [0, 1]]), np.array([0.0, 3.0]), 0.01)
    >>> lm, err = explain(c, np.array([0.0, 0.0, 0.0]))
    >>> lm.tolist(), err.round(6).tolist()[:1]
    ([0, -1], [0.0])
    """
    x, y, t = (float(v) for v in pose)
    dx = c.landmarks[:, 0] - x
    dy = c.landmarks[:, 1] - y
    pred = np.arctan2(dy, dx)[None, :] - t
    err = wrap_angle(c.bearings[:, None] - pred)
    ok = c.candidates & (np.abs(err) <= c.bearing_error[:, None])
    has = np.isfinite(c.ranges)
    if has.any():
        dist = np.hypot(dx, dy)[None, :]
        ring = np.abs(dist - np.where(has, c.ranges, 0.0)[:, None]) <= c.range_error[:, None]
        ok &= ~has[:, None] | ring
    landmark = np.full(len(c), -1)
    error = np.full(len(c), np.nan)
    if not len(c.landmarks):
        return landmark, error
    score = np.where(ok, np.abs(err) / c.bearing_error[:, None], np.inf)
    best = np.argmin(score, axis=1)
    found = np.flatnonzero(ok.any(axis=1))
    landmark[found] = best[found]
    error[found] = err[found, best[found]]
    return landmark, error


def _representative(
    c: BearingConstraints,
    mean_pose: np.ndarray,
    centres: np.ndarray,
    ins: np.ndarray,
    need: int,
    tries: int = 32,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """A pose near the weighted centre explaining enough measurements, with its matching."""
    lm, err = explain(c, mean_pose)
    if (lm >= 0).sum() >= need:
        return mean_pose, lm, err, True
    d_theta = np.abs((centres[:, 2] - mean_pose[2] + np.pi) % TWO_PI - np.pi)
    dist = np.hypot(centres[:, 0] - mean_pose[0], centres[:, 1] - mean_pose[1]) + d_theta
    for k in np.lexsort((dist, ~ins))[:tries]:
        q = centres[k].copy()
        q[2] = np.mod(q[2], TWO_PI)
        lq, eq = explain(c, q)
        if (lq >= 0).sum() >= need:
            return q, lq, eq, True
    return mean_pose, lm, err, False


def find_set_hypotheses(
    paving: Paving, c: BearingConstraints, outliers: int, labels: np.ndarray | None = None
) -> tuple[list[SetHypothesis], np.ndarray]:
    """Split the paving into hypotheses, largest first, and match the measurements at each.

    ``labels``: ``(k,)`` integers from 0 grouping the boxes instead of their
    connected components (a tracker joins parts that lie within a cell).

    Returns
    -------
    hypotheses, labels
        The hypotheses and ``(k,)`` the hypothesis index of each box.
    """
    boxes = paving.boxes
    if len(boxes) == 0:
        return [], np.zeros(0, dtype=np.int64)
    vol = paving.volumes
    given = label_touching(boxes, paving.periodic) if labels is None else labels
    labels, groups = ranked_components(boxes, vol, given)
    need = len(c) - outliers
    extents, means = component_extents(paving, vol, groups)
    hyps = []
    for sel, ext, mean_pose in zip(groups, extents, means, strict=True):
        centre = box_centres(boxes[sel])
        ins = paving.inside[sel]
        pose, lm, err, feasible = _representative(c, mean_pose, centre, ins, need)
        hyps.append(
            SetHypothesis(
                pose=pose,
                **vars(ext),
                landmark=lm,
                error=err,
                pose_feasible=feasible,
                centre=mean_pose,
            )
        )
    return hyps, labels
