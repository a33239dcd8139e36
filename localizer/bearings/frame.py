"""The bearings of the scans being solved, in a frame centred on their landmarks.

Coordinates are centred on the fitted landmarks and scaled to unit RMS spread
(:func:`normalised_rows`), so that frames far from the origin lose no
precision; :func:`residuals` and :func:`jacobian` give the angular residuals
and their derivatives in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from localizer.bearings.ops import Ops, PerScan


@dataclass
class Rows:
    """Bearings of the scans being solved, in the centred, scaled frame."""

    x: np.ndarray  # landmark coordinates, 0 where there is no bearing
    y: np.ndarray
    cb: np.ndarray  # cos β, sin β
    sb: np.ndarray
    valid: np.ndarray  # 1.0 where there is a bearing
    used: np.ndarray  # 1.0 where the bearing is fitted
    w0: np.ndarray  # fit weights: used / σ² (σ known) or used
    z: np.ndarray  # x + iy
    g: np.ndarray  # e^{−iβ}

    def take(self, index: Any) -> Rows:
        """The rows of the scans ``index`` (an index array, or ``None`` for a new leading axis)."""
        return Rows(*(getattr(self, f.name)[index] for f in fields(self)))


def normalised_rows(
    ops: Ops,
    lm: np.ndarray,
    beta: np.ndarray,
    valid: np.ndarray,
    used: np.ndarray,
    inv_var: np.ndarray | float,
) -> tuple[Rows, PerScan, PerScan, PerScan]:
    """Centre on the fitted landmarks, scale to unit RMS spread: the rows and the frame ``cx, cy, scale``."""
    vf, uf = valid.astype(float), used.astype(float)
    lx, ly = lm[..., 0], lm[..., 1]
    n, sx, sy = ops.wsum(uf, ops.features([vf, lx, ly]))
    n1 = ops.maximum(n, 1.0)
    cx, cy = sx / n1, sy / n1
    x0, y0 = (lx - ops.col(cx)) * vf, (ly - ops.col(cy)) * vf
    spread = ops.wsum(uf, ops.features([x0 * x0 + y0 * y0]))[0]
    scale = ops.sqrt(spread / n1)
    scale = ops.where(scale > 0, scale, 1.0)
    inv_scale = ops.col(1.0 / scale)
    x, y, cb, sb = x0 * inv_scale, y0 * inv_scale, np.cos(beta), np.sin(beta)
    rows = Rows(x, y, cb, sb, vf, uf, uf * inv_var, _complex(x, y), _complex(cb, -sb))
    return rows, cx, cy, scale


def _complex(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """``re + i·im`` without the temporaries of complex arithmetic."""
    out = np.empty(re.shape, dtype=complex)
    out.real, out.imag = re, im
    return out


def residuals(
    ops: Ops, r: Rows, x: PerScan, y: PerScan, theta: PerScan
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Wrapped residuals ``e_k``, ``cos e_k · r_k``, ``L_k − p`` and ``r_k²`` at the poses.

    ``(L_k − p) e^{−iθ} e^{−iβ_k} = r_k e^{i e_k}``.
    """
    d = r.z - ops.col(x + 1j * y)
    q = d * (r.g * ops.col(ops.cos(theta) - 1j * ops.sin(theta)))
    dx, dy = d.real, d.imag
    return np.angle(q), q.real, dx, dy, dx * dx + dy * dy


def jacobian(dx: np.ndarray, dy: np.ndarray, r2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``∂e_k/∂x = Δy/r²`` and ``∂e_k/∂y = −Δx/r²`` (and ``∂e_k/∂θ = −1``)."""
    inv = 1.0 / np.maximum(r2, 1e-24)
    return dy * inv, -dx * inv
