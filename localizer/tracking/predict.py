"""Prediction: boxes of poses mapped through an odometry increment, guaranteed.

Each box ``[x] × [y] × [θ]`` maps, for every increment within the error bounds,
into ``x' = x + cos θ·Δx − sin θ·Δy``, ``y' = y + sin θ·Δx + cos θ·Δy``,
``θ' = θ + Δθ``, evaluated in outward-rounded interval arithmetic
(:mod:`localizer.interval`), so that the image box holds every such pose.
"""

from __future__ import annotations

import numpy as np

from localizer.geometry import interval as iv
from localizer.geometry.interval import Interval
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep


def _increment(step: OdometryStep, err: OdometryErrorModel) -> tuple[Interval, Interval, Interval]:
    et, eth = err.bounds(step)
    return (
        Interval.around(step.dx, et),
        Interval.around(step.dy, et),
        Interval.around(step.dtheta, eth),
    )


def predict_boxes(boxes: np.ndarray, step: OdometryStep, err: OdometryErrorModel) -> np.ndarray:
    """Images ``(k, 6)`` of pose boxes ``(k, 6)`` through one increment and its error bounds.

    Headings are not wrapped: ``θ'`` may leave ``[0, 2π)`` (the grid wraps them).

    Examples
    --------
    >>> box = np.array([[0.0, 0.1, 0.0, 0.1, 0.0, 0.0]])
    >>> out = predict_boxes(box, OdometryStep(1.0, 0.0, 0.0), OdometryErrorModel(0.0, 0.0, 0.0, 0.0))
    >>> bool(out[0, 0] <= 1.0 and out[0, 1] >= 1.1), bool(out[0, 4] <= 0.0 <= out[0, 5])
    (True, True)
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 6)
    dx, dy, dt = _increment(step, err)
    x, y, t = Interval(b[:, 0], b[:, 1]), Interval(b[:, 2], b[:, 3]), Interval(b[:, 4], b[:, 5])
    c, s = iv.cos_sin(t)
    xn = x + c * dx - s * dy
    yn = y + s * dx + c * dy
    tn = t + dt
    return np.stack([xn.lo, xn.hi, yn.lo, yn.hi, tn.lo, tn.hi], axis=1)


def retrodict_boxes(boxes: np.ndarray, step: OdometryStep, err: OdometryErrorModel) -> np.ndarray:
    """Poses ``(k, 6)`` from which one increment within bounds can lead into the boxes ``(k, 6)``.

    The inverse motion: ``θ = θ' − Δθ``, ``x = x' − cos θ·Δx + sin θ·Δy``,
    ``y = y' − sin θ·Δx − cos θ·Δy`` (for the smoothing pass).
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 6)
    dx, dy, dt = _increment(step, err)
    xn, yn, tn = Interval(b[:, 0], b[:, 1]), Interval(b[:, 2], b[:, 3]), Interval(b[:, 4], b[:, 5])
    t = tn - dt
    c, s = iv.cos_sin(t)
    x = xn - c * dx + s * dy
    y = yn - s * dx - c * dy
    return np.stack([x.lo, x.hi, y.lo, y.hi, t.lo, t.hi], axis=1)


def predict_through(
    boxes: np.ndarray, steps: tuple[OdometryStep, ...], err: OdometryErrorModel, backward: bool = False
) -> np.ndarray:
    """Boxes mapped through several increments in a row (forward, or backward in reverse order)."""
    out = np.asarray(boxes, dtype=float).reshape(-1, 6)
    for step in reversed(steps) if backward else steps:
        out = retrodict_boxes(out, step, err) if backward else predict_boxes(out, step, err)
    return out
