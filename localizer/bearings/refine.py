"""Maximum likelihood for Gaussian bearing noise: Levenberg–Marquardt on the angular residuals.

The ``ml`` method starts from the near-optimal linear solution and accepts
only steps that lower ``Σ w_k e_k²``. Where that start puts a landmark behind
its bearing, Gauss–Newton would run away (METHOD.md §2.2), so
:func:`cheiral_start` offers a better one first.
"""

from __future__ import annotations

import numpy as np

from localizer.bearings.frame import Rows, jacobian, residuals
from localizer.bearings.linear import oriented, sym3_inverse
from localizer.bearings.ops import ARRAY_OPS, Ops, PerScan
from localizer.bearings.total import triple_poses
from localizer.core.angles import wrap_angle

#: Farthest the pose may go from the landmarks' centre, in landmark spreads.
LM_REACH = 100.0
#: Triples tried per scan, at most, for a start with every landmark in front.
MAX_START_TRIPLES = 300


def lm_iteration(
    ops: Ops, r: Rows, x: PerScan, y: PerScan, t: PerScan, lam: PerScan
) -> tuple[PerScan, PerScan, PerScan, PerScan, PerScan]:
    """One Levenberg–Marquardt iteration on every scan given: the new pose, damping and a done mask."""
    e, _, dx, dy, r2 = residuals(ops, r, x, y, t)
    e = e * r.used
    jx, jy = jacobian(dx, dy, r2)
    # Gram of the rows (∂e/∂x, ∂e/∂y, ∂e/∂θ, e): information, gradient and cost.
    h00, h01, h02, g0, h11, h12, g1, h22, g2, cost = ops.gram(r.w0, ops.gram_setup([jx, jy, -r.valid, e]))
    one = 1.0 + lam
    inv, _ = sym3_inverse(ops, (h00 * one, h01, h02, h11 * one, h12, h22 * one))
    i00, i01, i02, i11, i12, i22 = inv
    sx = -(i00 * g0 + i01 * g1 + i02 * g2)
    sy = -(i01 * g0 + i11 * g1 + i12 * g2)
    st = -(i02 * g0 + i12 * g1 + i22 * g2)
    xn, yn, tn = x + sx, y + sy, t + st
    en = residuals(ops, r, xn, yn, tn)[0] * r.used
    cost_new = ops.dot(r.w0, en * en)
    # Never leave the region where bearings still say something: a pose
    # hundreds of landmark spreads away sees them all in one direction.
    better = ops.isfinite(cost_new) & (cost_new < cost) & (xn * xn + yn * yn < LM_REACH**2)
    x, y, t = ops.where(better, xn, x), ops.where(better, yn, y), ops.where(better, tn, t)
    lam_next = ops.where(better, lam * 0.1, lam * 10.0)
    step = abs(sx) + abs(sy) + abs(st)
    # Converged when an almost undamped step is below 1e-9 of the landmark
    # spread: Gauss–Newton contracts the error by a large factor per step here,
    # so what such a step leaves is far smaller.
    done = (step < 1e-9) & (lam < 1e-2)
    done = done | (lam_next > 1e8) | (cost == 0) | ops.logical_not(ops.isfinite(step))
    return x, y, t, lam_next, done


def levenberg_marquardt(
    ops: Ops, r: Rows, x: PerScan, y: PerScan, t: PerScan, skip: PerScan = False, max_iter: int = 50
) -> tuple[PerScan, PerScan, PerScan]:
    """Minimise ``Σ w_k e_k²`` from ``(x, y, t)``, accepting only steps that lower the cost.

    Scans in ``skip`` keep their start.
    """
    if ops.scalar:
        if skip:
            return x, y, t
        lam: PerScan = 1e-6
        for _ in range(max_iter):
            x, y, t, lam, done = lm_iteration(ops, r, x, y, t, lam)
            if done:
                break
        return x, y, t
    x, y, t = x.copy(), y.copy(), t.copy()
    lam = np.full(len(x), 1e-6)
    active = np.flatnonzero(np.isfinite(x) & np.isfinite(y) & np.isfinite(t) & ~skip)
    for _ in range(max_iter):
        if active.size == 0:
            break
        sub = r.take(active)
        xa, ya, ta, la, done = lm_iteration(ops, sub, x[active], y[active], t[active], lam[active])
        x[active], y[active], t[active], lam[active] = xa, ya, ta, la
        active = active[~done]
    return x, y, t


def cheiral_start(
    r: Rows, x: np.ndarray, y: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Starts for ``ml`` where the linear solution puts a landmark behind its bearing.

    Gauss–Newton started there runs away (METHOD.md §2.2): the wrapped residual
    of π pulls the pose anywhere that turns the landmark round, infinity
    included. Such scans start instead from the three-bearing pose (ToTal, over
    the triples of their bearings) that puts every landmark in front at the
    lowest cost. Where none does, no pose explains the bearings: the scans are
    returned in the last mask, for Levenberg–Marquardt to leave alone.
    """
    e, re, *_ = residuals(ARRAY_OPS, r, x, y, t)
    t, e, re = oriented(ARRAY_OPS, r, t, e, re)
    fitted = r.used > 0
    stuck = np.any(fitted & (re <= 0), axis=1)
    bad = np.flatnonzero(stuck)
    if bad.size == 0:
        return x, y, t, stuck
    x, y, t = x.copy(), y.copy(), t.copy()
    counts = fitted[bad].sum(axis=1)
    beta = np.arctan2(r.sb, r.cb)
    for n in np.unique(counts):
        rows = bad[counts == n]
        cols = np.argsort(~fitted[rows], axis=1, kind="stable")[:, :n]
        lm = np.stack([np.take_along_axis(r.x[rows], cols, 1), np.take_along_axis(r.y[rows], cols, 1)], -1)
        b = np.take_along_axis(beta[rows], cols, 1)
        w = np.take_along_axis(r.w0[rows], cols, 1)
        trip = np.array(_combinations3(n), dtype=int)
        if len(trip) > MAX_START_TRIPLES:
            trip = trip[np.random.default_rng(n).choice(len(trip), MAX_START_TRIPLES, replace=False)]
        poses, ok = triple_poses(lm, b, trip)
        dx = lm[:, None, :, 0] - poses[..., 0, None]
        dy = lm[:, None, :, 1] - poses[..., 1, None]
        err = wrap_angle(np.arctan2(dy, dx) - poses[..., 2, None] - b[:, None, :])
        in_front = np.cos(err) > 0
        cost = np.where(ok & in_front.all(axis=-1), (w[:, None, :] * err * err).sum(axis=-1), np.inf)
        k = np.argmin(cost, axis=1)
        found = np.isfinite(cost[np.arange(len(rows)), k])
        best = poses[np.arange(len(rows)), k]
        take = rows[found]
        x[take], y[take], t[take] = best[found, 0], best[found, 1], best[found, 2]
        stuck[take] = False
    return x, y, t, stuck


def _combinations3(n: int) -> list[tuple[int, int, int]]:
    return [(i, j, k) for i in range(n) for j in range(i + 1, n) for k in range(j + 1, n)]
