"""What supports an estimate: residuals, covariance, conditioning and the layout warnings.

Everything here is computed at given poses, in the normalised frame of
:mod:`localizer.bearings.frame`, by either back end of :mod:`localizer.bearings.ops`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localizer.bearings.frame import Rows, jacobian, residuals
from localizer.bearings.linear import oriented, sym3_inverse, sym3_rcond
from localizer.bearings.ops import Ops, PerScan
from localizer.bearings.results import (
    COLLINEAR_RATIO,
    CONCYCLIC_RATIO,
    DANGER_CIRCLE_RATIO,
    FLAG_BITS,
    ILL_CONDITIONED_RCOND,
    NARROW_CONE_RAD,
)

_TINY = 1e-300


def layout_flags(ops: Ops, x: PerScan, y: PerScan, sums: tuple[PerScan, ...], narrow: PerScan) -> PerScan:
    """``collinear_landmarks``, ``narrow_cone`` and ``near_danger_circle`` bits.

    ``sums`` are ``n, Σ X², Σ XY, Σ Y², Σ Xρ, Σ Yρ, Σ ρ, Σ ρ²`` over the fitted
    landmarks (``ρ = X² + Y²``), already centred on their mean with unit RMS spread.
    """
    n, sxx, sxy, syy, sx_rho, sy_rho, s_rho, s_rho2 = sums
    half_tr = 0.5 * (sxx + syy)
    root = ops.hypot(0.5 * (sxx - syy), sxy)
    thin = ops.sqrt(ops.maximum(half_tr - root, 0.0)) < COLLINEAR_RATIO * ops.sqrt(half_tr + root)
    # Kåsa circle fit, ρ = 2 cx X + 2 cy Y + k: normal equations (Σ X = Σ Y = 0 here).
    det = 2.0 * (sxx * syy - sxy * sxy)
    cx = ops.div(syy * sx_rho - sxy * sy_rho, det)
    cy = ops.div(sxx * sy_rho - sxy * sx_rho, det)
    k = s_rho / ops.maximum(n, 1.0)
    radius = ops.sqrt(ops.maximum(k + cx * cx + cy * cy, 0.0))
    # Residual sum of squares of the algebraic fit; |L − c|² − R² ≈ 2R × distance.
    rss = ops.maximum(s_rho2 - (2.0 * cx * sx_rho + 2.0 * cy * sy_rho + k * s_rho), 0.0)
    rms_dist = ops.sqrt(rss / ops.maximum(n, 1.0)) / ops.maximum(2.0 * radius, _TINY)
    concyclic = ops.logical_not(thin) & ops.isfinite(radius) & (rms_dist < CONCYCLIC_RATIO * radius)
    off = abs(ops.hypot(x - cx, y - cy) - radius)
    near = concyclic & (off < DANGER_CIRCLE_RATIO * radius)
    return (
        ops.where(thin, FLAG_BITS["collinear_landmarks"], 0)
        | ops.where(narrow, FLAG_BITS["narrow_cone"], 0)
        | ops.where(near, FLAG_BITS["near_danger_circle"], 0)
    )


def diagnose(
    ops: Ops, r: Rows, n_used: PerScan, known: PerScan, estimate: tuple[PerScan, ...]
) -> dict[str, Any]:
    """Covariance, residuals and diagnostics at the estimates ``(x, y, theta, total, singular)``.

    Returns the normalised-frame pose (heading turned so that the landmarks
    are in front), the covariance's upper triangle ``cov``, the residuals
    ``e`` and ``in_front`` per bearing, and per scan ``chi2``, ``s2_hat``,
    ``dof``, ``rcond``, ``gdop`` (per unit of scale), ``flags``, ``behind``,
    ``singular`` and ToTal's figure ``total``.
    """
    x, y, t, tcond, singular = estimate
    e, re, dx, dy, r2 = residuals(ops, r, x, y, t)
    t, e, re = oriented(ops, r, t, e, re)
    jx, jy = jacobian(dx, dy, r2)
    dist = np.sqrt(np.maximum(r2, 1e-48))
    ux, uy = dx / dist, dy / dist
    rho = r.x * r.x + r.y * r.y
    # Gram of the rows (∂e/∂x, ∂e/∂y, ∂e/∂θ, e): information and Σ e², weighted and plain.
    setup = ops.gram_setup([jx, jy, -r.valid, e])
    g00, g01, g02, _, g11, g12, _, n, _, sum_e2 = ops.gram(r.used, setup)
    if ops.scalar and not known:  # equal weights: the same sums
        w00, w01, w02, w11, w12, w22, chi2 = g00, g01, g02, g11, g12, n, sum_e2
    else:
        w00, w01, w02, _, w11, w12, _, w22, _, chi2 = ops.gram(r.w0, setup)
    sum_r, mx, my = ops.wsum(r.used, ops.features([dist, ux, uy]))
    # Moments of the fitted landmarks: Gram of the rows (X, Y, ρ = X² + Y²).
    sxx, sxy, sxr, syy, syr, srr = ops.gram(r.used, ops.gram_setup([r.x, r.y, rho]))
    inv_w, _ = sym3_inverse(ops, (w00, w01, w02, w11, w12, w22))
    inv_g, _ = sym3_inverse(ops, (g00, g01, g02, g11, g12, n))
    dof = n_used - 3
    s2_hat = ops.div(sum_e2, ops.where(dof > 0, dof, 0.0))
    factor = ops.where(known, 1.0, s2_hat)
    cov = tuple(factor * c for c in inv_w)
    # Conditioning: unweighted information, positions scaled by the mean range.
    rbar = ops.div(sum_r, n_used)
    rb2 = rbar * rbar
    dimless = (g00 * rb2, g01 * rb2, g02 * rbar, g11 * rb2, g12 * rbar, n)
    _, det_d = sym3_inverse(ops, dimless)
    rcond = sym3_rcond(ops, dimless, det_d)
    gdop = ops.sqrt(abs(inv_g[0] + inv_g[3])) * (math.pi / 180.0)
    in_front = re > 0
    fitted = r.used > 0
    behind = ops.rowany(fitted & ~in_front)
    # Narrow cone: every fitted landmark within half the angle of their mean direction.
    norm = ops.hypot(mx, my)
    norm = ops.where(norm > 0, norm, 1.0)
    cos_dev = ux * ops.col(mx / norm) + uy * ops.col(my / norm)
    narrow = ops.rowmin(np.where(fitted, cos_dev, 1.0)) > math.cos(0.5 * NARROW_CONE_RAD)
    flags = layout_flags(ops, x, y, (n, sxx, sxy, syy, sxr, syr, sxx + syy, srr), narrow)
    flags = flags | ops.where(rcond < ILL_CONDITIONED_RCOND, FLAG_BITS["ill_conditioned"], 0)
    flags = flags | ops.where(behind, FLAG_BITS["landmark_behind"], 0)
    return {
        "x": x,
        "y": y,
        "theta": t,
        "cov": cov,
        "e": e,
        "in_front": in_front,
        "singular": singular,
        "chi2": chi2,
        "s2_hat": s2_hat,
        "dof": dof,
        "rcond": rcond,
        "gdop": gdop,
        "flags": flags,
        "behind": behind,
        "total": tcond,
    }
