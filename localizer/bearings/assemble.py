"""From estimates in the normalised frame to the result: world frame, χ² test, status, fields.

One function, :func:`solution_fields`, builds the fields of
:class:`~localizer.bearings.results.BatchSolution` for both back ends: ``(B, …)``
arrays for a batch, one scan's padded values for the scalar path (which
:func:`~localizer.bearings.results.scan_solution` turns into a
:class:`~localizer.bearings.results.BearingSolution`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localizer.bearings.ops import Ops, PerScan
from localizer.bearings.results import CHI2_ALPHA, DEGENERATE_RCOND
from localizer.bearings.stats import chi2_sf, chi2_sf_float


def verdict(ops: Ops, out: dict[str, Any], known: PerScan, n_used: PerScan) -> dict[str, Any]:
    """World-frame pose, χ² test and status of solved scans (``n_used ≥ 3``).

    ``out`` is what :func:`localizer.bearings.diagnose.diagnose` returns, with
    the frame ``cx, cy, scale`` added.
    """
    scale = out["scale"]
    x = out["cx"] + scale * out["x"]
    y = out["cy"] + scale * out["y"]
    theta = out["theta"]
    solved = ops.isfinite(x) & ops.isfinite(y) & ops.isfinite(theta)
    rcond = ops.where(ops.isfinite(out["rcond"]), out["rcond"], 0.0)
    degenerate = ops.logical_not(solved) | out["singular"] | (rcond < DEGENERATE_RCOND)
    dof = n_used - 3
    tested = known & (dof > 0)
    chi2 = ops.where(tested, out["chi2"], math.nan)
    # The two back ends differ here: each has its own χ² survival function.
    p_value: PerScan
    status: PerScan
    if ops.scalar:
        p_value = chi2_sf_float(chi2, dof) if tested else math.nan
        inconsistent = out["behind"] or (tested and p_value < CHI2_ALPHA)
        status = "degenerate" if degenerate else ("inconsistent" if inconsistent else "ok")
    else:
        p_value = np.where(tested, chi2_sf(np.nan_to_num(chi2), np.maximum(dof, 1)), np.nan)
        inconsistent = out["behind"] | (tested & (np.nan_to_num(p_value, nan=1.0) < CHI2_ALPHA))
        status = np.where(degenerate, "degenerate", np.where(inconsistent, "inconsistent", "ok"))
    s_hat = ops.sqrt(ops.where(dof > 0, out["s2_hat"], math.nan))
    return {
        "x": x,
        "y": y,
        "theta": theta,
        "rcond": rcond,
        "degenerate": degenerate,
        "dof": dof,
        "chi2": chi2,
        "p_value": p_value,
        "status": status,
        "s_hat": s_hat,
        "gdop": out["gdop"] * scale,
        "flags": out["flags"],
    }


def world_covariance(c: tuple[PerScan, ...], scale: PerScan) -> tuple[PerScan, ...]:
    """Row-major 3×3 covariance in the world frame from the normalised upper triangle."""
    c00, c01, c02, c11, c12, c22 = c
    s2 = scale * scale
    return (c00 * s2, c01 * s2, c02 * scale, c01 * s2, c11 * s2, c12 * scale, c02 * scale, c12 * scale, c22)


def solution_fields(
    ops: Ops,
    out: dict[str, Any],
    mask: np.ndarray,
    used: np.ndarray,
    sg: np.ndarray,
    known: PerScan,
    n_used: PerScan,
) -> dict[str, Any]:
    """The :class:`~localizer.bearings.results.BatchSolution` fields of the scans solved in ``out``.

    Parameters
    ----------
    ops
        The back end ``out`` was computed by.
    out
        :func:`localizer.bearings.diagnose.diagnose`'s result with the frame
        ``cx, cy, scale`` and the ``method`` of each scan added.
    mask, used, sg
        Per bearing: which hold one, which are fitted, the given ``σ`` (NaN where none).
    known, n_used
        Per scan: whether every fitted bearing has its ``σ``, and how many are fitted.
        Scans with fewer than three get status ``too_few``.
    """
    v = verdict(ops, out, known, n_used)
    enough = n_used >= 3
    short = ops.logical_not(enough)
    poses = ops.blank(ops.stack([v["x"], v["y"], ops.wrap_turn(v["theta"])]), short)
    cov = ops.stack(world_covariance(out["cov"], out["scale"])).reshape(*poses.shape[:-1], 3, 3)
    cov = ops.blank(cov, short | v["degenerate"])
    s_hat = v["s_hat"]
    # σ given: their root mean square over the fitted bearings; else the estimate.
    mean_var = ops.rowsum(np.where(used, sg, 0.0) ** 2) / ops.maximum(n_used, 1)
    sigma = ops.where(known, ops.sqrt(mean_var), s_hat)
    return {
        "poses": poses,
        "covariances": cov,
        "residuals": np.where(mask, out["e"], np.nan),
        "inliers": used.copy(),
        "in_front": mask & out["in_front"],
        "sigmas": np.where(mask, np.where(ops.col(known), sg, ops.col(s_hat)), np.nan),
        "mask": mask.copy(),
        "method": ops.labels(ops.where(enough, out["method"], "none")),
        "status": ops.labels(ops.where(enough, v["status"], "too_few")),
        "sigma": ops.where(enough | known, sigma, math.nan),
        "sigma_estimated": ops.logical_not(known),
        "chi2": ops.where(enough, v["chi2"], math.nan),
        "dof": n_used - 3,
        "p_value": ops.where(enough, v["p_value"], math.nan),
        "rcond": ops.where(enough, v["rcond"], 0.0),
        "position_error_per_deg": ops.where(enough, v["gdop"], math.nan),
        "total_conditioning": out["total"],
        "flags": ops.where(enough, v["flags"], 0),
    }
