"""Pose from bearings to known landmarks (Shimshoni 2002), vectorised over scans: the entry points.

Notation of METHOD.md §2: landmark ``L_k = (X_k, Y_k)``, bearing ``β_k`` in the
robot frame, pose ``(x, y, θ)``.

- ``linear`` minimises the sum of squared linear rows under ``c² + s² = 1``
  exactly; the sign of the heading is the one that puts the landmarks in
  front of their bearings (:mod:`localizer.bearings.linear`).
- ``shimshoni`` divides each row by the range predicted from the previous
  solution and solves again (``passes`` times, once by default): the
  residuals become angular errors, the maximum-likelihood criterion for
  Gaussian bearing noise.
- ``ml`` runs Levenberg–Marquardt on the wrapped angular residuals from the
  ``shimshoni`` solution, accepting only steps that lower the cost
  (:mod:`localizer.bearings.refine`).
- Exactly three bearings are solved in closed form (:mod:`localizer.bearings.total`).

Everything works on a batch: ``(B, N)`` arrays padded with a mask, solved in a
few dozen numpy operations whatever ``B``. A batch of one takes a scalar path
for the per-scan algebra (2×2 and 3×3 closed forms in Python floats), where
numpy's per-call cost would dominate (:mod:`localizer.bearings.ops`); both
paths build their result with :func:`localizer.bearings.assemble.solution_fields`.
Coordinates are centred on the landmarks and scaled to unit spread inside, so
that frames far from the origin lose no precision. Poses come back in the
world frame, ``theta`` in ``[0, 2π)``.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

from localizer.bearings.assemble import solution_fields
from localizer.bearings.diagnose import diagnose
from localizer.bearings.frame import Rows, normalised_rows
from localizer.bearings.linear import linear_solve
from localizer.bearings.ops import ARRAY_OPS, SCALAR_OPS, Ops, PerScan
from localizer.bearings.refine import cheiral_start, levenberg_marquardt
from localizer.bearings.results import (
    METHODS,
    BatchSolution,
    BearingSolution,
    batch_of_one,
    scan_solution,
)
from localizer.bearings.total import total_pose

#: Bearings per block of a large batch (about 320 kB per array).
_CHUNK_ELEMENTS = 40_000


def solve_batch(
    landmarks: np.ndarray,
    bearings: np.ndarray,
    mask: np.ndarray | None = None,
    sigmas: np.ndarray | None = None,
    method: str = "shimshoni",
    use: np.ndarray | None = None,
    passes: int = 1,
    closed_form: bool = True,
) -> BatchSolution:
    """Solve a batch of scans.

    Parameters
    ----------
    landmarks
        ``(B, N, 2)`` positions of the landmark each bearing refers to.
    bearings
        ``(B, N)`` bearings in the robot frame (rad, counter-clockwise).
    mask
        ``(B, N)`` which entries hold a bearing (default: all finite ones).
    sigmas
        ``(B, N)`` standard deviations (rad), NaN where unknown. A scan whose
        fitted bearings all have one is weighted by them and χ²-tested;
        otherwise its bearings weigh alike and ``σ`` is estimated from the
        residuals (``σ̂² = Σ e² / (n − 3)``).
    method
        ``"linear"``, ``"shimshoni"`` (default) or ``"ml"``.
    use
        ``(B, N)`` subset of ``mask`` to fit (the inliers); residuals are still
        reported for every bearing.
    passes
        Reweighting passes of ``shimshoni`` (and of the start of ``ml``). One
        is enough: a second changed the RMS error by less than 0.1 % in the
        benchmark, as the paper says.
    closed_form
        Solve scans of exactly three bearings by ToTal (method ``"total"``);
        ``False`` uses ``method`` for them too.

    Returns
    -------
    BatchSolution
        Scans with fewer than three usable bearings get status ``too_few``.

    Examples
    --------
    >>> lm = np.array([[[0.0, 0], [5, 0], [5, 5], [0, 5]]])
    >>> b = np.arctan2(lm[..., 1] - 2, lm[..., 0] - 1) - 0.5
    >>> sol = solve_batch(lm, b, sigmas=np.full((1, 4), 0.01))
    >>> sol.poses.round(9).tolist(), sol.status.tolist()
    ([[1.0, 2.0, 0.5]], ['ok'])
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}")
    lm, beta, mask, sg = _as_batch(landmarks, bearings, mask, sigmas)
    used = mask if use is None else (mask & np.asarray(use, dtype=bool))
    chunk = max(64, _CHUNK_ELEMENTS // max(beta.shape[1], 1))
    if len(beta) > chunk:
        # Blocks whose arrays stay in cache run several times faster than one pass.
        parts = [
            solve_batch(
                lm[i : i + chunk],
                beta[i : i + chunk],
                mask[i : i + chunk],
                sg[i : i + chunk],
                method,
                used[i : i + chunk],
                passes,
                closed_form,
            )
            for i in range(0, len(beta), chunk)
        ]
        return BatchSolution(
            *(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(BatchSolution))
        )
    if len(beta) == 1 and used[0].sum() >= 3:
        return batch_of_one(_solve_one(lm[0], beta[0], mask[0], used[0], sg[0], method, passes, closed_form))
    n_used = used.sum(axis=1)
    has_sigma = np.isfinite(sg) & (sg > 0)
    known = np.all(has_sigma | ~used, axis=1)
    inv_var = np.where(known[:, None] & has_sigma, 1.0 / np.where(has_sigma, sg, 1.0) ** 2, 1.0)
    with np.errstate(all="ignore"):
        out = _solve_many(lm, beta, mask, used, inv_var, known, n_used, method, passes, closed_form)
        return BatchSolution(**solution_fields(ARRAY_OPS, out, mask, used, sg, known, n_used))


def solve_bearings(
    landmarks: np.ndarray,
    bearings: np.ndarray,
    sigmas: np.ndarray | float | None = None,
    method: str = "shimshoni",
    use: np.ndarray | None = None,
    passes: int = 1,
    closed_form: bool = True,
) -> BearingSolution:
    """Solve one scan: ``(n, 2)`` landmarks, ``(n,)`` bearings (rad), optional ``σ`` (rad).

    The same estimate as :func:`solve_batch` on a batch of one, by its scalar path.

    Examples
    --------
    >>> lm = np.array([[0.0, 0], [5, 0], [5, 5], [0, 5], [2, 7]])
    >>> b = np.arctan2(lm[:, 1] - 2, lm[:, 0] - 1) - 0.5
    >>> sol = solve_bearings(lm, b, method="ml")
    >>> sol.pose.round(9).tolist(), sol.method, sol.cheirality_ok
    ([1.0, 2.0, 0.5], 'ml', True)
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}")
    lm = np.asarray(landmarks, dtype=float)
    beta = np.asarray(bearings, dtype=float)
    if lm.ndim != 2 or lm.shape[1] != 2 or beta.shape != lm.shape[:1]:
        raise ValueError("landmarks must be (n, 2) and bearings (n,)")
    valid = np.isfinite(beta) & np.isfinite(lm).all(axis=1)
    all_valid = bool(valid.all())
    if not all_valid:
        lm, beta = np.where(valid[:, None], lm, 0.0), np.where(valid, beta, 0.0)
    used = valid if use is None else (valid & np.asarray(use, dtype=bool))
    sg = None if sigmas is None else np.broadcast_to(np.asarray(sigmas, dtype=float), beta.shape)
    if (len(beta) if all_valid and use is None else used.sum()) < 3:
        s = None if sg is None else sg[None]
        return solve_batch(
            lm[None], beta[None], valid[None], s, method, used[None], passes, closed_form
        ).scan(0)
    return scan_solution(_solve_one(lm, beta, valid, used, sg, method, passes, closed_form))


def _solve_one(
    lm: np.ndarray,
    beta: np.ndarray,
    valid: np.ndarray,
    used: np.ndarray,
    sg: np.ndarray | None,
    method: str,
    passes: int,
    closed_form: bool,
) -> dict[str, Any]:
    """One scan with at least three fitted bearings, per-scan algebra in Python floats.

    Returns the scan's padded result fields (:func:`localizer.bearings.assemble.solution_fields`).
    """
    ops = SCALAR_OPS
    n_used = int(used.sum())
    inv_var: np.ndarray | float
    if sg is None:
        known, inv_var = False, 1.0
        sg = np.full(len(beta), np.nan)
    else:
        has_sigma = np.isfinite(sg) & (sg > 0)
        known = bool(np.all(has_sigma | ~used))
        inv_var = np.where(has_sigma, 1.0 / np.where(has_sigma, sg, 1.0) ** 2, 1.0) if known else 1.0
    with np.errstate(all="ignore"):
        rows, cx, cy, scale = normalised_rows(ops, lm, beta, valid, used, inv_var)
        three = closed_form and n_used == 3
        if three:
            idx = np.flatnonzero(used)
            pose3, cond3, ok3 = total_pose(np.column_stack([rows.x[idx], rows.y[idx]]), beta[idx])
            estimate = (float(pose3[0]), float(pose3[1]), float(pose3[2]), float(cond3), not bool(ok3))
        else:
            x, y, t, singular = _estimate(ops, rows, method, passes)
            estimate = (x, y, t, math.nan, singular)
        out = diagnose(ops, rows, n_used, known, estimate)
        out.update(cx=cx, cy=cy, scale=scale, method="total" if three else method)
        return solution_fields(ops, out, valid, used, sg, known, n_used)


def _solve_many(
    lm: np.ndarray,
    beta: np.ndarray,
    mask: np.ndarray,
    used: np.ndarray,
    inv_var: np.ndarray,
    known: np.ndarray,
    n_used: np.ndarray,
    method: str,
    passes: int,
    closed_form: bool,
) -> dict[str, Any]:
    """A batch, per-scan algebra on arrays: the diagnosis at the estimates, and the frame."""
    ops = ARRAY_OPS
    rows, cx, cy, scale = normalised_rows(ops, lm, beta, mask, used, inv_var)
    nb = len(beta)
    x, y, t = np.full(nb, np.nan), np.full(nb, np.nan), np.full(nb, np.nan)
    singular = np.ones(nb, dtype=bool)
    tcond = np.full(nb, np.nan)
    method_out = np.full(nb, "none", dtype=object)
    general = np.flatnonzero(n_used >= (4 if closed_form else 3))
    if general.size:
        sub = rows if general.size == nb else rows.take(general)
        gx, gy, gt, gs = _estimate(ops, sub, method, passes)
        x[general], y[general], t[general], singular[general] = gx, gy, gt, gs
        method_out[general] = method
    three = np.flatnonzero(n_used == 3) if closed_form else np.zeros(0, dtype=int)
    if three.size:
        tx, ty, tt, tc, ts = _total_for(rows, three, beta, used)
        x[three], y[three], t[three], tcond[three], singular[three] = tx, ty, tt, tc, ts
        method_out[three] = "total"
    out = diagnose(ops, rows, n_used, known, (x, y, t, tcond, singular))
    out.update(cx=cx, cy=cy, scale=scale, method=method_out)
    return out


def _estimate(ops: Ops, r: Rows, method: str, passes: int) -> tuple[PerScan, PerScan, PerScan, PerScan]:
    """``x, y, theta`` (normalised frame) and the singular mask, by the general solver."""
    x, y, t, singular = linear_solve(ops, r, 0 if method == "linear" else passes)
    skip: PerScan
    if method == "ml":
        if ops.scalar:
            one = r.take(None)
            xs, ys, ts, stuck = cheiral_start(one, np.array([x]), np.array([y]), np.array([t]))
            x, y, t, skip = float(xs[0]), float(ys[0]), float(ts[0]), bool(stuck[0])
        else:
            x, y, t, skip = cheiral_start(r, x, y, t)
        x, y, t = levenberg_marquardt(ops, r, x, y, t, skip)
    return x, y, t, singular


def _total_for(rows: Rows, three: np.ndarray, beta: np.ndarray, used: np.ndarray) -> tuple[np.ndarray, ...]:
    """ToTal on the scans ``three`` (exactly three used bearings each), normalised frame."""
    order = np.argsort(~used[three], axis=1, kind="stable")[:, :3]
    xs = np.take_along_axis(rows.x[three], order, axis=1)
    ys = np.take_along_axis(rows.y[three], order, axis=1)
    bs = np.take_along_axis(beta[three], order, axis=1)
    pose, cond, ok = total_pose(np.stack([xs, ys], axis=-1), bs)
    return pose[:, 0], pose[:, 1], pose[:, 2], cond, ~ok


def _as_batch(
    landmarks: np.ndarray, bearings: np.ndarray, mask: np.ndarray | None, sigmas: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    lm = np.asarray(landmarks, dtype=float)
    beta = np.asarray(bearings, dtype=float)
    if lm.ndim != 3 or lm.shape[-1] != 2 or beta.shape != lm.shape[:2]:
        raise ValueError("landmarks must be (B, N, 2) and bearings (B, N)")
    finite = np.isfinite(beta) & np.isfinite(lm[..., 0]) & np.isfinite(lm[..., 1])
    mk = finite if mask is None else (np.asarray(mask, dtype=bool) & finite)
    if not mk.all():
        lm = np.where(mk[..., None], lm, 0.0)
        beta = np.where(mk, beta, 0.0)
    if sigmas is None:
        sg = np.full(beta.shape, np.nan)
    else:
        sg = np.broadcast_to(np.asarray(sigmas, dtype=float), beta.shape)
    return lm, beta, mk, sg


def crb(landmarks: np.ndarray, pose: np.ndarray, sigma: float | np.ndarray) -> np.ndarray:
    """Cramér–Rao bound ``σ² (JᵀJ)⁻¹`` on ``x, y, theta`` at the true pose.

    ``landmarks`` ``(..., N, 2)``, ``pose`` ``(..., 3)``, ``sigma`` per bearing or scalar;
    returns ``(..., 3, 3)``.

    Examples
    --------
    >>> ang = np.arange(4) * np.pi / 2
    >>> lm = 2.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    >>> crb(lm, np.zeros(3), 0.01).diagonal().round(8).tolist()  # σ² r²/(N/2), σ²/N
    [0.0002, 0.0002, 2.5e-05]
    """
    lm = np.asarray(landmarks, dtype=float)
    q = np.asarray(pose, dtype=float)
    dx = lm[..., 0] - q[..., None, 0]
    dy = lm[..., 1] - q[..., None, 1]
    r2 = dx * dx + dy * dy
    j = np.stack([dy / r2, -dx / r2, -np.ones_like(r2)], axis=-1)
    w = 1.0 / np.broadcast_to(np.asarray(sigma, dtype=float), r2.shape) ** 2
    info = np.einsum("...n,...ni,...nj->...ij", w, j, j)
    return np.linalg.inv(info)
