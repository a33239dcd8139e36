"""An independent brute-force consistency checker for the guarantee tests.

It shares no code with the solver: no intervals, no boxes, no ray casting.
Each facet is sampled densely. Sector model (METHOD.md §1.3): a reading is
consistent at a pose when some sample lies in its crown sector, on the
facet's reflecting side. Cone model: also, no facet point (either side) lies
in the inner sector of radii ``[0, d − δ)`` (or ``[0, range_max)`` for a
reading with no return). Two modes bracket the exact answer:

- ``strict``: a "consistent" verdict is never wrong. Echo samples are real
  facet points in the exact sector; the inner sector counts as free only if
  no sample lies in it inflated by half the sample spacing (a facet point in
  the exact inner sector always has a sample within that distance).
- ``loose``: an "inconsistent" verdict is never wrong. The echo is looked for
  in the sector inflated by half the spacing; the inner sector is blocked
  only by a real sample inside it.
"""

from __future__ import annotations

import math

import numpy as np

SPACING = 2e-3  # metres between samples along a facet


def _samples(facets: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    pts, owner = [], []
    for j, (ax, ay, bx, by) in enumerate(facets):
        length = math.hypot(bx - ax, by - ay)
        k = max(2, math.ceil(length / spacing) + 1)
        s = np.linspace(0.0, 1.0, k)
        pts.append(np.stack([ax + s * (bx - ax), ay + s * (by - ay)], axis=1))
        owner.append(np.full(k, j))
    return np.concatenate(pts), np.concatenate(owner)


def _sensor(x: float, y: float, th: float, mount: np.ndarray) -> tuple[float, float]:
    """World position of a sensor mounted at ``mount`` on a robot at ``(x, y, th)``."""
    mx, my = mount
    return x + math.cos(th) * mx - math.sin(th) * my, y + math.sin(th) * mx + math.cos(th) * my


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
            tx, ty = _sensor(x, y, th, mounts[i])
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

    def blocked(
        self,
        pose: np.ndarray,
        mounts: np.ndarray,
        angles: np.ndarray,
        half_widths: np.ndarray,
        free_radius: np.ndarray,
        mode: str,
    ) -> np.ndarray:
        """Per reading, whether a facet (either side) lies nearer than ``free_radius`` in its cone."""
        x, y, th = (float(v) for v in pose)
        # strict (never wrongly free): inflate the inner sector; loose: the exact one.
        slack = 0.5 * self.spacing + 1e-9 if mode == "strict" else -1e-12
        out = np.zeros(len(angles), dtype=bool)
        for i in range(len(angles)):
            tx, ty = _sensor(x, y, th, mounts[i])
            rel = self.points - (tx, ty)
            dist = np.hypot(rel[:, 0], rel[:, 1])
            bearing = np.arctan2(rel[:, 1], rel[:, 0]) - (th + angles[i])
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            if slack > 0:
                ang_ok = np.abs(bearing) <= half_widths[i] + np.arcsin(
                    np.minimum(slack / np.maximum(dist, 1e-12), 1)
                )
                ang_ok |= dist <= slack
            else:
                ang_ok = np.abs(bearing) <= half_widths[i]
            out[i] = bool((ang_ok & (dist < free_radius[i] + slack)).any())
        return out

    def feasible(self, pose: np.ndarray, scan, outliers: int, mode: str, model: str = "sector") -> bool:
        """Whether at least ``n − outliers`` usable readings are consistent at ``pose``."""
        finite = np.isfinite(scan.ranges)
        # The cone model also uses readings with no return, when the maximum range is known.
        used = finite | np.isinf(scan.ranges) if model == "cone" and scan.range_max is not None else finite
        d = np.where(finite, scan.ranges, 0.0)[used]
        delta = np.where(finite, scan.range_errors, 0.0)[used]
        echo = finite[used]
        ok = np.ones(int(used.sum()), dtype=bool)
        ok[echo] = self.consistent(
            pose,
            scan.mounts[used][echo],
            scan.angles[used][echo],
            scan.half_widths[used][echo],
            (d - delta)[echo],
            (d + delta)[echo],
            mode,
        )
        if model == "cone":
            free = np.where(echo, np.maximum(d - delta, 0.0), scan.range_max or 0.0)
            ok &= ~self.blocked(
                pose, scan.mounts[used], scan.angles[used], scan.half_widths[used], free, mode
            )
        return int(ok.sum()) >= int(used.sum()) - outliers
