"""The linear bearing solves (METHOD.md §2) and the symmetric 3×3 algebra of the solvers.

With ``c = cos θ``, ``s = sin θ`` and the robot position in its own frame
``(u, w) = R(−θ)(x, y)``, every bearing gives one linear homogeneous row in
``z = (c, s, u, w)``::

    (X sin β − Y cos β) c + (X cos β + Y sin β) s − sin β · u + cos β · w = 0

whose residual is ``r_k sin e_k`` (range times the sine of the angular error).
:func:`linear_solve` minimises the sum of squared rows under ``c² + s² = 1``
exactly, then reweights the rows by the predicted ranges (Shimshoni's
near-optimal estimator); :func:`oriented` fixes the heading's sign.
"""

from __future__ import annotations

import math

import numpy as np

from localizer.bearings.frame import Rows
from localizer.bearings.ops import Features, Ops, PerScan

_TINY = 1e-300

#: A symmetric 3×3 matrix per scan by its upper triangle ``h00, h01, h02, h11, h12, h22``.
Sym3 = tuple[PerScan, PerScan, PerScan, PerScan, PerScan, PerScan]


def sym3_inverse(ops: Ops, h: Sym3) -> tuple[Sym3, PerScan]:
    """Inverse (upper triangle) and determinant of symmetric 3×3 matrices."""
    h00, h01, h02, h11, h12, h22 = h
    c00 = h11 * h22 - h12 * h12
    c01 = h02 * h12 - h01 * h22
    c02 = h01 * h12 - h02 * h11
    c11 = h00 * h22 - h02 * h02
    c12 = h01 * h02 - h00 * h12
    c22 = h00 * h11 - h01 * h01
    det = h00 * c00 + h01 * c01 + h02 * c02
    inv = ops.div(1.0, det)
    return (c00 * inv, c01 * inv, c02 * inv, c11 * inv, c12 * inv, c22 * inv), det


def sym3_rcond(ops: Ops, h: Sym3, det: PerScan) -> PerScan:
    """Smallest over largest eigenvalue of symmetric positive semi-definite 3×3 matrices."""
    h00, h01, h02, h11, h12, h22 = h
    q = (h00 + h11 + h22) / 3.0
    p1 = h01 * h01 + h02 * h02 + h12 * h12
    p = ops.sqrt(((h00 - q) ** 2 + (h11 - q) ** 2 + (h22 - q) ** 2 + 2.0 * p1) / 6.0)
    ps = ops.where(p > 0, p, 1.0)
    b00, b11, b22 = (h00 - q) / ps, (h11 - q) / ps, (h22 - q) / ps
    b01, b02, b12 = h01 / ps, h02 / ps, h12 / ps
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    phi = ops.acos(r) / 3.0
    lam1 = q + 2.0 * p * ops.cos(phi)
    lam3 = q + 2.0 * p * ops.cos(phi + 2.0 * math.pi / 3.0)
    lam2 = 3.0 * q - lam1 - lam3
    # The smallest from the determinant keeps its relative precision when tiny.
    small = ops.where(lam1 * lam2 > 0, ops.div(det, lam1 * lam2), lam3)
    ratio = ops.div(small, lam1)
    ok = ops.isfinite(ratio) & (lam1 > 0)
    return ops.where(ok, ops.minimum(ops.maximum(ratio, 0.0), 1.0), 0.0)


def gram_features(ops: Ops, r: Rows) -> Features:
    """The linear rows, set up for their weighted Gram matrix ``Σ w_k a_k a_kᵀ``."""
    return ops.gram_setup([r.x * r.sb - r.y * r.cb, r.x * r.cb + r.y * r.sb, -r.sb, r.cb])


def constrained_minimum(
    ops: Ops, g: tuple[PerScan, ...]
) -> tuple[PerScan, PerScan, PerScan, PerScan, PerScan]:
    """``(c, s, u, w)`` minimising ``zᵀ G z`` under ``c² + s² = 1``, and a singular mask.

    ``G`` is the Gram matrix, given by its upper triangle ``g11 … g44``:
    ``(u, w)`` is eliminated by least squares, which leaves a 2×2 symmetric
    matrix whose smallest eigenvector is ``(c, s)`` up to sign.
    """
    g11, g12, g13, g14, g22, g23, g24, g33, g34, g44 = g
    det_q = g33 * g44 - g34 * g34
    singular_q = det_q <= 1e-12 * (g33 + g44) ** 2
    det_q = ops.where(singular_q, 1.0, det_q)
    iq33, iq34, iq44 = g44 / det_q, -g34 / det_q, g33 / det_q
    # T = S_PQ S_QQ⁻¹ and M = S_PP − T S_PQᵀ, with P = (c, s) and Q = (u, w).
    t00, t01 = g13 * iq33 + g14 * iq34, g13 * iq34 + g14 * iq44
    t10, t11 = g23 * iq33 + g24 * iq34, g23 * iq34 + g24 * iq44
    m00 = g11 - (t00 * g13 + t01 * g14)
    m01 = g12 - (t00 * g23 + t01 * g24)
    m11 = g22 - (t10 * g23 + t11 * g24)
    # Eigenvector of the smaller eigenvalue of [[m00, m01], [m01, m11]].
    phi = 0.5 * ops.atan2(2.0 * m01, m00 - m11) + 0.5 * math.pi
    c, s = ops.cos(phi), ops.sin(phi)
    v0, v1 = g13 * c + g23 * s, g14 * c + g24 * s
    u, w = -(iq33 * v0 + iq34 * v1), -(iq34 * v0 + iq44 * v1)
    gap = ops.hypot(m00 - m11, 2.0 * m01)
    singular = singular_q | (gap <= 1e-12 * (abs(m00) + abs(m11) + _TINY))
    return c, s, u, w, singular


def linear_solve(ops: Ops, r: Rows, passes: int) -> tuple[PerScan, PerScan, PerScan, PerScan]:
    """Linear solution and ``passes`` reweightings by the predicted ranges.

    Returns ``x, y, theta`` (normalised frame) and the singular mask. The
    heading is known up to ``π`` only: ``(c, s, u, w)`` and its opposite give
    the same position; :func:`oriented` picks the one with the landmarks in front.
    """
    feats = gram_features(ops, r)
    c, s, u, w, singular = constrained_minimum(ops, ops.gram(r.w0, feats))
    for _ in range(passes):
        dx, dy = r.x - ops.col(c * u - s * w), r.y - ops.col(s * u + c * w)
        weights = r.w0 / np.maximum(dx * dx + dy * dy, 1e-24)
        c, s, u, w, singular = constrained_minimum(ops, ops.gram(weights, feats))
    return c * u - s * w, s * u + c * w, ops.atan2(s, c), singular


def oriented(
    ops: Ops, r: Rows, t: PerScan, e: np.ndarray, re: np.ndarray
) -> tuple[PerScan, np.ndarray, np.ndarray]:
    """Heading, residuals and ``r_k cos e_k`` turned by ``π`` where most landmarks are behind."""
    front = ops.dot(r.used, np.sign(re))
    flip = front < 0
    if ops.scalar:
        if not flip:
            return t, e, re
        return t + math.pi, np.where(e > 0, e - math.pi, e + math.pi), -re
    if not flip.any():
        return t, e, re
    fc = flip[:, None]
    return (
        np.where(flip, t + math.pi, t),
        np.where(fc, np.where(e > 0, e - math.pi, e + math.pi), e),
        np.where(fc, -re, re),
    )
