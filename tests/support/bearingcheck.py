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


def assert_paving_sound(
    pav, pose: np.ndarray, explained_count, need: int, rng: np.random.Generator, samples: int = 40
) -> None:
    """The guarantee on one paving, by an independent count of the bearings a pose explains.

    ``explained_count(q, slack)`` counts the bearings pose ``q`` explains, with a
    ``slack`` (rad) on the bounds. Poses near ``pose`` that explain ``need`` with a
    margin must be in inside ∪ boundary; poses sampled in inside boxes (and their
    corners) must explain ``need`` up to a margin.
    """
    near = pose + rng.normal(0, [0.05, 0.05, 0.01], (60, 3))
    feasible = [q for q in near if explained_count(q, -1e-9) >= need]
    if feasible:
        assert pav.contains(np.array(feasible)).all()
    ins = pav.boxes[pav.inside]
    for b in ins[rng.permutation(len(ins))[:samples]]:
        lo, hi = b[0::2], b[1::2]
        for q in [*(lo + rng.random((4, 3)) * (hi - lo)), lo, hi]:
            assert explained_count(q, 1e-9) >= need, f"infeasible pose {q} in an inside box"
