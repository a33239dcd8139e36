"""An independent checker of bearing (and range) measurements at single poses.

It shares no code with the set inverter: no intervals, no boxes; plain
``math.atan2`` per pose and landmark. A measurement is explained at a pose when
some landmark allowed for it is seen within the bearing bound (and, with a
range, within the ring). ``slack`` widens (``> 0``) or narrows (``< 0``) every
bound, to keep float rounding at the edge from deciding a test.
"""

from __future__ import annotations

import math

import numpy as np


def explained(
    pose: np.ndarray,
    landmarks: np.ndarray,
    bearings: np.ndarray,
    bound: np.ndarray,
    allowed: np.ndarray,
    ranges: np.ndarray | None = None,
    range_bound: np.ndarray | None = None,
    slack: float = 0.0,
) -> np.ndarray:
    """``(N,)`` whether each measurement is explained at ``pose`` (see the module docstring)."""
    x, y, t = (float(v) for v in pose)
    out = np.zeros(len(bearings), dtype=bool)
    for i, beta in enumerate(bearings):
        for k, (lx, ly) in enumerate(landmarks):
            if not allowed[i, k]:
                continue
            if lx == x and ly == y:
                continue
            predicted = math.atan2(ly - y, lx - x) - t
            e = math.remainder(float(beta) - predicted, 2 * math.pi)
            if abs(e) > bound[i] + slack:
                continue
            if ranges is not None and math.isfinite(ranges[i]):
                d = math.hypot(lx - x, ly - y)
                if abs(d - ranges[i]) > range_bound[i] + slack:
                    continue
            out[i] = True
            break
    return out
