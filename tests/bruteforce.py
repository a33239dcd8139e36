"""An independent brute-force consistency checker for the guarantee tests.

It shares no code with the solver: no intervals, no boxes, no ray casting.
Each facet is sampled densely; a reading is consistent at a pose when some
sample lies in its crown sector, on the facet's reflecting side (sector
model, METHOD.md §1.3). Two modes bracket the exact answer:

- ``strict``: the sector as stated. Samples are real facet points, so a
  "consistent" verdict is never wrong (up to float rounding).
- ``loose``: the sector inflated by half the sample spacing, so that a facet
  point in the exact sector always has a sample in the inflated one: an
  "inconsistent" verdict is never wrong.
"""

from __future__ import annotations

import math

import numpy as np

SPACING = 2e-3  # metres between samples along a facet


def _samples(facets: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    pts, owner = [], []
    for j, (ax, ay, bx, by) in enumerate(facets):
        length = math.hypot(bx - ax, by - ay)
        k = max(2, int(math.ceil(length / spacing)) + 1)
        s = np.linspace(0.0, 1.0, k)
        pts.append(np.stack([ax + s * (bx - ax), ay + s * (by - ay)], axis=1))
        owner.append(np.full(k, j))
    return np.concatenate(pts), np.concatenate(owner)


class Checker:
    """Brute-force sector-model checker for one map.

    Parameters
    ----------
    facets
        ``(m, 4)`` oriented facets.
    spacing
        Sample spacing along facets (m).
    """

    def __init__(self, facets: np.ndarray, spacing: float = SPACING):
        self.facets = np.asarray(facets, dtype=float)
        self.points, self.owner = _samples(self.facets, spacing)
        self.spacing = spacing
        a = self.facets[self.owner, :2]
        b = self.facets[self.owner, 2:]
        self._a, self._ab = a, b - a

    def consistent(
        self,
        pose: np.ndarray,
        mounts: np.ndarray,
        angles: np.ndarray,
        half_widths: np.ndarray,
        rho_lo: np.ndarray,
        rho_hi: np.ndarray,
        mode: str,
    ) -> np.ndarray:
        """Per reading, whether it is consistent at ``pose`` (``mode``: strict or loose)."""
        x, y, th = (float(v) for v in pose)
        slack = 0.5 * self.spacing + 1e-9 if mode == "loose" else 0.0
        out = np.zeros(len(angles), dtype=bool)
        for i in range(len(angles)):
            mx, my = mounts[i]
            tx = x + math.cos(th) * mx - math.sin(th) * my
            ty = y + math.sin(th) * mx + math.cos(th) * my
            rel = self.points - (tx, ty)
            dist = np.hypot(rel[:, 0], rel[:, 1])
            # Reflecting side: det(A - T, B - T) >= 0, i.e. T on the left of A -> B.
            at = self._a - (tx, ty)
            side = at[:, 0] * self._ab[:, 1] - at[:, 1] * self._ab[:, 0]
            side_ok = side >= (-slack * np.hypot(self._ab[:, 0], self._ab[:, 1]) if slack else 0.0)
            bearing = np.arctan2(rel[:, 1], rel[:, 0]) - (th + angles[i])
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            ang_slack = slack / np.maximum(dist, 1e-12)
            ok = (
                side_ok
                & (dist >= rho_lo[i] - slack)
                & (dist <= rho_hi[i] + slack)
                & (np.abs(bearing) <= half_widths[i] + ang_slack)
            )
            out[i] = bool(ok.any())
        return out

    def feasible(self, pose: np.ndarray, scan, outliers: int, mode: str) -> bool:
        """Whether at least ``n − outliers`` readings with a return are consistent at ``pose``."""
        used = np.isfinite(scan.ranges)
        d, delta = scan.ranges[used], scan.range_errors[used]
        ok = self.consistent(
            pose, scan.mounts[used], scan.angles[used], scan.half_widths[used], d - delta, d + delta, mode
        )
        return int(ok.sum()) >= int(used.sum()) - outliers
