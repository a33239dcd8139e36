"""Pose from bearings to known landmarks (Shimshoni 2002), vectorised over scans.

Notation of METHOD.md §2: landmark ``L_k = (X_k, Y_k)``, bearing ``β_k`` in the
robot frame, pose ``(x, y, θ)``. With ``c = cos θ``, ``s = sin θ`` and the robot
position in its own frame ``(u, w) = R(−θ)(x, y)``, every bearing gives one
linear homogeneous row in ``z = (c, s, u, w)``::

    (X sin β − Y cos β) c + (X cos β + Y sin β) s − sin β · u + cos β · w = 0

whose residual is ``r_k sin e_k`` (range times the sine of the angular error).

- ``linear`` minimises the sum of squared rows under ``c² + s² = 1`` exactly:
  ``(u, w)`` is eliminated by least squares, which leaves a 2×2 symmetric
  matrix whose smallest eigenvector is ``(c, s)`` up to sign; the sign is the
  one that puts the landmarks in front of their bearings.
- ``shimshoni`` divides each row by the range predicted from the previous
  solution and solves again (``passes`` times, once by default): the
  residuals become angular errors, the maximum-likelihood criterion for
  Gaussian bearing noise.
- ``ml`` runs Levenberg–Marquardt on the wrapped angular residuals from the
  ``shimshoni`` solution, accepting only steps that lower the cost.
- Exactly three bearings are solved in closed form (:mod:`localizer.bearings.total`).

Everything works on a batch: ``(B, N)`` arrays padded with a mask, solved in a
few dozen numpy operations whatever ``B``. A batch of one takes a scalar path
for the per-scan algebra (2×2 and 3×3 closed forms in Python floats), where
numpy's per-call cost would dominate. Coordinates are centred on the landmarks
and scaled to unit spread inside, so that frames far from the origin lose no
precision. Poses come back in the world frame, ``theta`` in ``[0, 2π)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from operator import itemgetter
from typing import Any

import numpy as np

from localizer.bearings.total import total_pose, triple_poses
from localizer.core.angles import TWO_PI, wrap_angle, wrap_turn

METHODS = ("linear", "shimshoni", "ml")
STATUSES = ("ok", "inconsistent", "degenerate", "too_few")

#: p-value below which the χ² test says the bearings do not fit (σ known).
CHI2_ALPHA = 1e-3
#: Reciprocal condition number of the dimensionless information below which
#: the pose is not determined at all (status ``degenerate``).
DEGENERATE_RCOND = 1e-12
#: ... and below which it is flagged ``ill_conditioned``.
ILL_CONDITIONED_RCOND = 1e-4
#: Landmarks all within half this angle of their mean direction from the robot
#: are flagged ``narrow_cone``.
NARROW_CONE_RAD = math.radians(30.0)
#: Landmarks whose spread across their main axis is below this fraction of the
#: spread along it are flagged ``collinear_landmarks``.
COLLINEAR_RATIO = 0.02
#: Landmarks within this fraction of the radius of one circle are concyclic;
#: a robot that close to that circle is flagged ``near_danger_circle``.
CONCYCLIC_RATIO = 0.05
DANGER_CIRCLE_RATIO = 0.1

FLAG_NAMES = (
    "ill_conditioned",
    "near_danger_circle",
    "collinear_landmarks",
    "narrow_cone",
    "landmark_behind",
)
_BIT = {name: 1 << k for k, name in enumerate(FLAG_NAMES)}

#: Bearings per block of a large batch (about 320 kB per array).
_CHUNK_ELEMENTS = 40_000
#: Picks the upper triangle, row-major, out of a flattened k×k matrix (the Gram sums).
_UPPER = {k: itemgetter(*(i * k + j for i in range(k) for j in range(i, k))) for k in (3, 4)}
_TINY = 1e-300


def flag_names(bits: int) -> tuple[str, ...]:
    """The names of the conditioning flags set in ``bits``.

    Examples
    --------
    >>> flag_names(0b1001)
    ('ill_conditioned', 'narrow_cone')
    """
    return tuple(name for name in FLAG_NAMES if int(bits) & _BIT[name])


# --------------------------------------------------------------------------- χ²


def chi2_sf(x: np.ndarray, dof: np.ndarray) -> np.ndarray:
    """Survival function ``P(χ²_dof > x)`` for integer ``dof ≥ 1`` (NaN for ``dof < 1``).

    Closed forms of the regularised upper incomplete gamma function for
    integer and half-integer order, summed in log space.

    Examples
    --------
    >>> x = np.array([3.841459, 5.991465, 7.814728, 18.307038])
    >>> chi2_sf(x, np.array([1, 2, 3, 10])).round(5).tolist()
    [0.05, 0.05, 0.05, 0.05]
    >>> bool(np.isnan(chi2_sf(np.array([1.0]), np.array([0]))[0]))
    True
    """
    x = np.maximum(np.asarray(x, dtype=float), 0.0)
    k = np.asarray(dof)
    x, k = np.broadcast_arrays(x, k.astype(int))
    half = 0.5 * x
    odd = (k % 2) == 1
    # Odd dof: erfc(√(x/2)) + Σ_{j<m} (x/2)^(j+½) e^(−x/2) / Γ(j + 3/2), m = (k−1)/2.
    # Even dof: Σ_{j<m} (x/2)^j e^(−x/2) / j!, m = k/2.
    m = np.where(odd, (k - 1) // 2, k // 2)
    shift = np.where(odd, 0.5, 0.0)
    total = np.where(odd, _erfc(np.sqrt(half)), 0.0)
    with np.errstate(divide="ignore"):
        log_half = np.log(half)
    for j in range(int(m.max(initial=0))):
        lg = np.where(odd, math.lgamma(j + 1.5), math.lgamma(j + 1.0))
        power = j + shift
        with np.errstate(invalid="ignore"):
            term = np.where(half > 0, np.exp(power * log_half - half - lg), np.where(power == 0, 1.0, 0.0))
        total = total + np.where(j < m, term, 0.0)
    return np.where(k >= 1, np.clip(total, 0.0, 1.0), np.nan)


def _chi2_sf_scalar(x: float, k: int) -> float:
    """:func:`chi2_sf` for one value, in Python floats."""
    if k < 1 or math.isnan(x):
        return math.nan
    half = 0.5 * max(x, 0.0)
    odd = k % 2 == 1
    m = (k - 1) // 2 if odd else k // 2
    total = math.erfc(math.sqrt(half)) if odd else 0.0
    for j in range(m):
        power = j + (0.5 if odd else 0.0)
        lg = math.lgamma(j + 1.5) if odd else math.lgamma(j + 1.0)
        if half > 0:
            total += math.exp(power * math.log(half) - half - lg)
        elif power == 0:
            total += 1.0
    return min(max(total, 0.0), 1.0)


def _erfc(z: np.ndarray) -> np.ndarray:
    """Complementary error function for ``z ≥ 0`` (relative error < 1.2e-7, Numerical Recipes)."""
    t = 1.0 / (1.0 + 0.5 * z)
    c = (-0.82215223, 1.48851587, -1.13520398, 0.27886807, -0.18628806, 0.09678418, 0.37409196, 1.00002368)
    poly = 0.17087277
    for coef in c:
        poly = coef + t * poly
    return t * np.exp(-z * z - 1.26551223 + t * poly)


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Conditioning:
    """How well the bearings determine the pose.

    Attributes
    ----------
    rcond
        Reciprocal condition number of the Fisher information of the bearings
        (positions scaled by the mean range, so the figure has no unit): 0.5 for
        landmarks evenly all round the robot, 0 when the pose is not determined.
    position_error_per_deg
        Root-mean-square position error (m) that one degree of bearing noise
        causes, from the same information: a geometric dilution of precision.
    total
        ToTal's own figure ``span² / |D|`` when exactly three bearings were
        used, else ``None``.
    flags
        Names of the warnings raised (see :data:`FLAG_NAMES`).
    """

    rcond: float
    position_error_per_deg: float
    total: float | None
    flags: tuple[str, ...]


@dataclass(frozen=True)
class BearingSolution:
    """The pose of one scan and what supports it.

    Attributes
    ----------
    pose
        ``(3,)`` ``x, y, theta`` (m, m, rad with ``theta`` in ``[0, 2π)``); NaN when not solved.
    covariance
        ``(3, 3)`` covariance ``σ² (JᵀJ)⁻¹`` over ``x, y, theta`` at the estimate;
        NaN where ``σ`` is unknown and cannot be estimated (three bearings).
    residuals
        ``(n,)`` wrapped angular residuals ``e_k`` (rad) of every bearing at the pose.
    inliers
        ``(n,)`` which bearings the estimate uses.
    in_front
        ``(n,)`` whether each landmark is in front of its bearing (``cos e_k > 0``).
    sigmas
        ``(n,)`` bearing standard deviations used (rad): given, or the estimate.
    method
        ``"linear"``, ``"shimshoni"``, ``"ml"``, ``"total"`` (three bearings) or ``"none"``.
    status
        One of :data:`STATUSES`.
    sigma
        Root mean square of the inliers' ``sigmas`` (rad); NaN if unknown.
    sigma_estimated
        ``True`` when ``sigma`` comes from the residuals, not the input.
    chi2, dof, p_value
        ``Σ (e_k/σ_k)²`` over the inliers, its degrees of freedom ``n − 3`` and
        ``P(χ²_dof > chi2)``; NaN when ``σ`` was estimated or ``dof = 0``.
    conditioning
        See :class:`Conditioning`.
    """

    pose: np.ndarray
    covariance: np.ndarray
    residuals: np.ndarray
    inliers: np.ndarray
    in_front: np.ndarray
    sigmas: np.ndarray
    method: str
    status: str
    sigma: float
    sigma_estimated: bool
    chi2: float
    dof: int
    p_value: float
    conditioning: Conditioning

    @property
    def cheirality_ok(self) -> bool:
        """No inlier landmark lies behind its bearing."""
        return bool(np.all(self.in_front | ~self.inliers))

    @property
    def solved(self) -> bool:
        """The scan has an acceptable pose (status ``ok``)."""
        return self.status == "ok"


@dataclass(frozen=True)
class BatchSolution:
    """Poses of a batch of ``B`` scans padded to ``N`` bearings (see :class:`BearingSolution`).

    Arrays over bearings are ``(B, N)``; ``mask`` says which entries hold a bearing.
    """

    poses: np.ndarray
    covariances: np.ndarray
    residuals: np.ndarray
    inliers: np.ndarray
    in_front: np.ndarray
    sigmas: np.ndarray
    mask: np.ndarray
    method: np.ndarray
    status: np.ndarray
    sigma: np.ndarray
    sigma_estimated: np.ndarray
    chi2: np.ndarray
    dof: np.ndarray
    p_value: np.ndarray
    rcond: np.ndarray
    position_error_per_deg: np.ndarray
    total_conditioning: np.ndarray
    flags: np.ndarray

    def __len__(self) -> int:
        return len(self.poses)

    def scan(self, i: int) -> BearingSolution:
        """The solution of scan ``i``, its bearings in input order."""
        m = self.mask[i]
        total = float(self.total_conditioning[i])
        return BearingSolution(
            pose=self.poses[i].copy(),
            covariance=self.covariances[i].copy(),
            residuals=self.residuals[i][m],
            inliers=self.inliers[i][m],
            in_front=self.in_front[i][m],
            sigmas=self.sigmas[i][m],
            method=str(self.method[i]),
            status=str(self.status[i]),
            sigma=float(self.sigma[i]),
            sigma_estimated=bool(self.sigma_estimated[i]),
            chi2=float(self.chi2[i]),
            dof=int(self.dof[i]),
            p_value=float(self.p_value[i]),
            conditioning=Conditioning(
                rcond=float(self.rcond[i]),
                position_error_per_deg=float(self.position_error_per_deg[i]),
                total=None if math.isnan(total) else total,
                flags=flag_names(int(self.flags[i])),
            ),
        )


# --------------------------------------------------------------------------- two back ends
# The per-scan algebra below is written once, against a small set of
# operations: on (B,) arrays for a batch, on Python floats for a single scan.


class _ArrayOps:
    """Per-scan values are ``(B,)`` arrays, per-bearing values ``(B, N)``."""

    scalar = False
    sqrt = staticmethod(np.sqrt)
    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    atan2 = staticmethod(np.arctan2)
    hypot = staticmethod(np.hypot)
    where = staticmethod(np.where)
    isfinite = staticmethod(np.isfinite)
    logical_not = staticmethod(np.logical_not)
    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)

    @staticmethod
    def acos(x: Any) -> Any:
        return np.arccos(np.clip(x, -1.0, 1.0))

    @staticmethod
    def col(v: Any) -> Any:
        return v[:, None]

    @staticmethod
    def features(arrays: list[np.ndarray]) -> list[np.ndarray]:
        return arrays

    @staticmethod
    def wsum(w: np.ndarray, feats: list[np.ndarray]) -> tuple[Any, ...]:
        return tuple(np.einsum("bn,bn->b", w, a) for a in feats)

    @staticmethod
    def gram_setup(rows: list[Any]) -> list[np.ndarray]:
        k = len(rows)
        return [rows[i] * rows[j] for i in range(k) for j in range(i, k)]

    @staticmethod
    def gram(w: np.ndarray, products: list[np.ndarray]) -> tuple[Any, ...]:
        return tuple(np.einsum("bn,bn->b", w, p) for p in products)

    @staticmethod
    def dot(w: np.ndarray, a: np.ndarray) -> Any:
        return np.einsum("bn,bn->b", w, a)

    @staticmethod
    def rowmin(a: np.ndarray) -> Any:
        return a.min(axis=-1)

    @staticmethod
    def rowany(a: np.ndarray) -> Any:
        return a.any(axis=-1)


def _safe(fn: Any) -> Any:
    def wrapped(x: float) -> float:
        try:
            return fn(x)
        except (ValueError, OverflowError):
            return math.nan

    return staticmethod(wrapped)


class _ScalarOps:
    """Per-scan values are Python floats, per-bearing values ``(N,)`` arrays."""

    scalar = True
    sqrt = _safe(math.sqrt)
    cos = _safe(math.cos)
    sin = _safe(math.sin)
    atan2 = staticmethod(math.atan2)
    hypot = staticmethod(math.hypot)
    isfinite = staticmethod(math.isfinite)
    minimum = staticmethod(min)
    maximum = staticmethod(max)

    @staticmethod
    def where(c: Any, a: Any, b: Any) -> Any:
        return a if c else b

    @staticmethod
    def logical_not(c: Any) -> bool:
        return not c

    @staticmethod
    def acos(x: float) -> float:
        return math.acos(min(max(x, -1.0), 1.0)) if x == x else math.nan

    @staticmethod
    def col(v: Any) -> Any:
        return v

    @staticmethod
    def features(arrays: list[np.ndarray]) -> np.ndarray:
        return np.array(arrays)

    @staticmethod
    def wsum(w: np.ndarray, feats: np.ndarray) -> tuple[Any, ...]:
        return tuple((feats @ w).tolist())

    @staticmethod
    def gram_setup(rows: list[Any]) -> np.ndarray:
        return np.array(rows)

    @staticmethod
    def gram(w: np.ndarray, a: np.ndarray) -> tuple[Any, ...]:
        return _UPPER[len(a)](((a * w) @ a.T).ravel().tolist())

    @staticmethod
    def dot(w: np.ndarray, a: np.ndarray) -> float:
        return float(np.dot(w, a))

    @staticmethod
    def rowmin(a: np.ndarray) -> float:
        return float(a.min())

    @staticmethod
    def rowany(a: np.ndarray) -> bool:
        return bool(a.any())


def _div(ops: Any, a: Any, b: Any) -> Any:
    """``a / b`` with numpy's inf/NaN for a zero divisor, in both back ends."""
    if ops.scalar:
        if b == 0 or b != b:
            return math.nan if (a == 0 or a != a or b != b) else math.copysign(math.inf, a)
        return a / b
    return a / b


@dataclass
class _Rows:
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

    def take(self, index: Any) -> _Rows:
        """The rows of the scans ``index`` (an index array, or ``None`` for a new leading axis)."""
        return _Rows(*(getattr(self, f.name)[index] for f in fields(self)))


def _sym3_inverse(ops: Any, h: tuple[Any, ...]) -> tuple[tuple[Any, ...], Any]:
    """Inverse (upper triangle) and determinant of symmetric 3×3 matrices."""
    h00, h01, h02, h11, h12, h22 = h
    c00 = h11 * h22 - h12 * h12
    c01 = h02 * h12 - h01 * h22
    c02 = h01 * h12 - h02 * h11
    c11 = h00 * h22 - h02 * h02
    c12 = h01 * h02 - h00 * h12
    c22 = h00 * h11 - h01 * h01
    det = h00 * c00 + h01 * c01 + h02 * c02
    inv = _div(ops, 1.0, det)
    return (c00 * inv, c01 * inv, c02 * inv, c11 * inv, c12 * inv, c22 * inv), det


def _sym3_rcond(ops: Any, h: tuple[Any, ...], det: Any) -> Any:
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
    small = ops.where(lam1 * lam2 > 0, _div(ops, det, lam1 * lam2), lam3)
    ratio = _div(ops, small, lam1)
    ok = ops.isfinite(ratio) & (lam1 > 0)
    return ops.where(ok, ops.minimum(ops.maximum(ratio, 0.0), 1.0), 0.0)


# --------------------------------------------------------------------------- the solvers


def _gram_features(ops: Any, r: _Rows) -> Any:
    """The linear rows, set up for their weighted Gram matrix ``Σ w_k a_k a_kᵀ``."""
    return ops.gram_setup([r.x * r.sb - r.y * r.cb, r.x * r.cb + r.y * r.sb, -r.sb, r.cb])


def _linear(ops: Any, g: tuple[Any, ...]) -> tuple[Any, Any, Any, Any, Any]:
    """``(c, s, u, w)`` minimising ``zᵀ G z`` under ``c² + s² = 1``, and a singular mask.

    ``G`` is the Gram matrix, given by its upper triangle ``g11 … g44``.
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


def _linear_solve(ops: Any, r: _Rows, passes: int) -> tuple[Any, Any, Any, Any]:
    """Linear solution and ``passes`` reweightings by the predicted ranges.

    Returns ``x, y, theta`` (normalised frame) and the singular mask. The
    heading is known up to ``π`` only: ``(c, s, u, w)`` and its opposite give
    the same position; :func:`_oriented` picks the one with the landmarks in front.
    """
    feats = _gram_features(ops, r)
    c, s, u, w, singular = _linear(ops, ops.gram(r.w0, feats))
    for _ in range(passes):
        dx, dy = r.x - ops.col(c * u - s * w), r.y - ops.col(s * u + c * w)
        weights = r.w0 / np.maximum(dx * dx + dy * dy, 1e-24)
        c, s, u, w, singular = _linear(ops, ops.gram(weights, feats))
    return c * u - s * w, s * u + c * w, ops.atan2(s, c), singular


def _oriented(
    ops: Any, r: _Rows, t: Any, e: np.ndarray, re: np.ndarray
) -> tuple[Any, np.ndarray, np.ndarray]:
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


def _residuals(
    ops: Any, r: _Rows, x: Any, y: Any, theta: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Wrapped residuals ``e_k``, ``cos e_k · r_k``, ``L_k − p`` and ``r_k²`` at the poses.

    ``(L_k − p) e^{−iθ} e^{−iβ_k} = r_k e^{i e_k}``.
    """
    d = r.z - ops.col(x + 1j * y)
    q = d * (r.g * ops.col(ops.cos(theta) - 1j * ops.sin(theta)))
    dx, dy = d.real, d.imag
    return np.angle(q), q.real, dx, dy, dx * dx + dy * dy


def _jacobian(dx: np.ndarray, dy: np.ndarray, r2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``∂e_k/∂x = Δy/r²`` and ``∂e_k/∂y = −Δx/r²`` (and ``∂e_k/∂θ = −1``)."""
    inv = 1.0 / np.maximum(r2, 1e-24)
    return dy * inv, -dx * inv


def _lm_iterations(ops: Any, r: _Rows, x: Any, y: Any, t: Any, lam: Any) -> tuple[Any, Any, Any, Any, Any]:
    """One Levenberg–Marquardt iteration on every scan given: the new pose, damping and a done mask."""
    e, _, dx, dy, r2 = _residuals(ops, r, x, y, t)
    e = e * r.used
    jx, jy = _jacobian(dx, dy, r2)
    # Gram of the rows (∂e/∂x, ∂e/∂y, ∂e/∂θ, e): information, gradient and cost.
    h00, h01, h02, g0, h11, h12, g1, h22, g2, cost = ops.gram(r.w0, ops.gram_setup([jx, jy, -r.valid, e]))
    one = 1.0 + lam
    inv, _ = _sym3_inverse(ops, (h00 * one, h01, h02, h11 * one, h12, h22 * one))
    i00, i01, i02, i11, i12, i22 = inv
    sx = -(i00 * g0 + i01 * g1 + i02 * g2)
    sy = -(i01 * g0 + i11 * g1 + i12 * g2)
    st = -(i02 * g0 + i12 * g1 + i22 * g2)
    xn, yn, tn = x + sx, y + sy, t + st
    en = _residuals(ops, r, xn, yn, tn)[0] * r.used
    cost_new = ops.dot(r.w0, en * en)
    # Never leave the region where bearings still say something: a pose
    # hundreds of landmark spreads away sees them all in one direction.
    better = ops.isfinite(cost_new) & (cost_new < cost) & (xn * xn + yn * yn < _LM_REACH**2)
    x, y, t = ops.where(better, xn, x), ops.where(better, yn, y), ops.where(better, tn, t)
    lam_next = ops.where(better, lam * 0.1, lam * 10.0)
    step = abs(sx) + abs(sy) + abs(st)
    # Converged when an almost undamped step is below 1e-9 of the landmark
    # spread: Gauss–Newton contracts the error by a large factor per step here,
    # so what such a step leaves is far smaller.
    done = (step < 1e-9) & (lam < 1e-2)
    done = done | (lam_next > 1e8) | (cost == 0) | ops.logical_not(ops.isfinite(step))
    return x, y, t, lam_next, done


#: Farthest the pose may go from the landmarks' centre, in landmark spreads.
_LM_REACH = 100.0


def _levenberg_marquardt(
    ops: Any, r: _Rows, x: Any, y: Any, t: Any, skip: Any = False, max_iter: int = 50
) -> tuple[Any, Any, Any]:
    """Minimise ``Σ w_k e_k²`` from ``(x, y, t)``, accepting only steps that lower the cost.

    Scans in ``skip`` keep their start.
    """
    if ops.scalar:
        if skip:
            return x, y, t
        lam = 1e-6
        for _ in range(max_iter):
            x, y, t, lam, done = _lm_iterations(ops, r, x, y, t, lam)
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
        xa, ya, ta, la, done = _lm_iterations(ops, sub, x[active], y[active], t[active], lam[active])
        x[active], y[active], t[active], lam[active] = xa, ya, ta, la
        active = active[~done]
    return x, y, t


def _layout_flags(ops: Any, x: Any, y: Any, sums: tuple[Any, ...], narrow: Any) -> Any:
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
    cx = _div(ops, syy * sx_rho - sxy * sy_rho, det)
    cy = _div(ops, sxx * sy_rho - sxy * sx_rho, det)
    k = s_rho / ops.maximum(n, 1.0)
    radius = ops.sqrt(ops.maximum(k + cx * cx + cy * cy, 0.0))
    # Residual sum of squares of the algebraic fit; |L − c|² − R² ≈ 2R × distance.
    rss = ops.maximum(s_rho2 - (2.0 * cx * sx_rho + 2.0 * cy * sy_rho + k * s_rho), 0.0)
    rms_dist = ops.sqrt(rss / ops.maximum(n, 1.0)) / ops.maximum(2.0 * radius, _TINY)
    concyclic = ops.logical_not(thin) & ops.isfinite(radius) & (rms_dist < CONCYCLIC_RATIO * radius)
    off = abs(ops.hypot(x - cx, y - cy) - radius)
    near = concyclic & (off < DANGER_CIRCLE_RATIO * radius)
    return (
        ops.where(thin, _BIT["collinear_landmarks"], 0)
        | ops.where(narrow, _BIT["narrow_cone"], 0)
        | ops.where(near, _BIT["near_danger_circle"], 0)
    )


def _estimate(ops: Any, r: _Rows, method: str, passes: int) -> tuple[Any, Any, Any, Any]:
    """``x, y, theta`` (normalised frame) and the singular mask, by the general solver."""
    x, y, t, singular = _linear_solve(ops, r, 0 if method == "linear" else passes)
    if method == "ml":
        if ops.scalar:
            one = r.take(None)
            xs, ys, ts, stuck = _cheiral_start(one, np.array([x]), np.array([y]), np.array([t]))
            x, y, t, skip = float(xs[0]), float(ys[0]), float(ts[0]), bool(stuck[0])
        else:
            x, y, t, skip = _cheiral_start(r, x, y, t)
        x, y, t = _levenberg_marquardt(ops, r, x, y, t, skip)
    return x, y, t, singular


#: Triples tried per scan, at most, for a start with every landmark in front.
_MAX_START_TRIPLES = 300


def _cheiral_start(r: _Rows, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Starts for ``ml`` where the linear solution puts a landmark behind its bearing.

    Gauss–Newton started there runs away (METHOD.md §2.2): the wrapped residual
    of π pulls the pose anywhere that turns the landmark round, infinity
    included. Such scans start instead from the three-bearing pose (ToTal, over
    the triples of their bearings) that puts every landmark in front at the
    lowest cost. Where none does, no pose explains the bearings: the scans are
    returned in the last mask, for Levenberg–Marquardt to leave alone.
    """
    e, re, *_ = _residuals(_ArrayOps, r, x, y, t)
    t, e, re = _oriented(_ArrayOps, r, t, e, re)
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
        trip = np.array([c for c in _combinations3(n)], dtype=int)
        if len(trip) > _MAX_START_TRIPLES:
            trip = trip[np.random.default_rng(n).choice(len(trip), _MAX_START_TRIPLES, replace=False)]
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


def _diagnose(ops: Any, r: _Rows, n_used: Any, known: Any, estimate: tuple[Any, ...]) -> dict[str, Any]:
    """Covariance, residuals and diagnostics at the estimates ``(x, y, theta, total, singular)``."""
    x, y, t, tcond, singular = estimate
    e, re, dx, dy, r2 = _residuals(ops, r, x, y, t)
    t, e, re = _oriented(ops, r, t, e, re)
    jx, jy = _jacobian(dx, dy, r2)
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
    inv_w, _ = _sym3_inverse(ops, (w00, w01, w02, w11, w12, w22))
    inv_g, _ = _sym3_inverse(ops, (g00, g01, g02, g11, g12, n))
    dof = n_used - 3
    s2_hat = _div(ops, sum_e2, ops.where(dof > 0, dof, 0.0))
    factor = ops.where(known, 1.0, s2_hat)
    cov = tuple(factor * c for c in inv_w)
    # Conditioning: unweighted information, positions scaled by the mean range.
    rbar = _div(ops, sum_r, n_used)
    rb2 = rbar * rbar
    dimless = (g00 * rb2, g01 * rb2, g02 * rbar, g11 * rb2, g12 * rbar, n)
    _, det_d = _sym3_inverse(ops, dimless)
    rcond = _sym3_rcond(ops, dimless, det_d)
    gdop = ops.sqrt(abs(inv_g[0] + inv_g[3])) * (math.pi / 180.0)
    in_front = re > 0
    fitted = r.used > 0
    behind = ops.rowany(fitted & ~in_front)
    # Narrow cone: every fitted landmark within half the angle of their mean direction.
    norm = ops.hypot(mx, my)
    norm = ops.where(norm > 0, norm, 1.0)
    cos_dev = ux * ops.col(mx / norm) + uy * ops.col(my / norm)
    narrow = ops.rowmin(np.where(fitted, cos_dev, 1.0)) > math.cos(0.5 * NARROW_CONE_RAD)
    flags = _layout_flags(ops, x, y, (n, sxx, sxy, syy, sxr, syr, sxx + syy, srr), narrow)
    flags = flags | ops.where(rcond < ILL_CONDITIONED_RCOND, _BIT["ill_conditioned"], 0)
    flags = flags | ops.where(behind, _BIT["landmark_behind"], 0)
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


def _rows(
    ops: Any, lm: np.ndarray, beta: np.ndarray, valid: np.ndarray, used: np.ndarray, inv_var: np.ndarray
) -> tuple[_Rows, Any, Any, Any]:
    """Centre on the fitted landmarks, scale to unit RMS spread; returns rows and the frame."""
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
    rows = _Rows(x, y, cb, sb, vf, uf, uf * inv_var, _complex(x, y), _complex(cb, -sb))
    return rows, cx, cy, scale


def _complex(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """``re + i·im`` without the temporaries of complex arithmetic."""
    out = np.empty(re.shape, dtype=complex)
    out.real, out.imag = re, im
    return out


def _total_for(rows: _Rows, three: np.ndarray, beta: np.ndarray, used: np.ndarray) -> tuple[Any, ...]:
    """ToTal on the scans ``three`` (exactly three used bearings each), normalised frame."""
    order = np.argsort(~used[three], axis=1, kind="stable")[:, :3]
    xs = np.take_along_axis(rows.x[three], order, axis=1)
    ys = np.take_along_axis(rows.y[three], order, axis=1)
    bs = np.take_along_axis(beta[three], order, axis=1)
    pose, cond, ok = total_pose(np.stack([xs, ys], axis=-1), bs)
    return pose[:, 0], pose[:, 1], pose[:, 2], cond, ~ok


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
        sol = _solve_one(lm[0], beta[0], mask[0], used[0], sg[0], method, passes, closed_form)
        return _batch_of_one(sol, mask[0])
    n_used = used.sum(axis=1)
    has_sigma = np.isfinite(sg) & (sg > 0)
    known = np.all(has_sigma | ~used, axis=1)
    inv_var = np.where(known[:, None] & has_sigma, 1.0 / np.where(has_sigma, sg, 1.0) ** 2, 1.0)
    with np.errstate(all="ignore"):
        out = _solve_many(lm, beta, mask, used, inv_var, known, n_used, method, passes, closed_form)
        return _assemble(out, mask, used, sg, known, n_used)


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
    return _solve_one(lm, beta, valid, used, sg, method, passes, closed_form)


def _solve_one(
    lm: np.ndarray,
    beta: np.ndarray,
    valid: np.ndarray,
    used: np.ndarray,
    sg: np.ndarray | None,
    method: str,
    passes: int,
    closed_form: bool,
) -> BearingSolution:
    """One scan with at least three fitted bearings, per-scan algebra in Python floats."""
    ops = _ScalarOps
    n_used = int(used.sum())
    if sg is None:
        known, inv_var = False, 1.0
        sg = np.full(len(beta), np.nan)
    else:
        has_sigma = np.isfinite(sg) & (sg > 0)
        known = bool(np.all(has_sigma | ~used))
        inv_var = np.where(has_sigma, 1.0 / np.where(has_sigma, sg, 1.0) ** 2, 1.0) if known else 1.0
    with np.errstate(all="ignore"):
        rows, cx, cy, scale = _rows(ops, lm, beta, valid, used, inv_var)
        three = closed_form and n_used == 3
        if three:
            idx = np.flatnonzero(used)
            pose3, cond3, ok3 = total_pose(np.column_stack([rows.x[idx], rows.y[idx]]), beta[idx])
            estimate = (float(pose3[0]), float(pose3[1]), float(pose3[2]), float(cond3), not bool(ok3))
        else:
            x, y, t, singular = _estimate(ops, rows, method, passes)
            estimate = (x, y, t, math.nan, singular)
        out = _diagnose(ops, rows, n_used, known, estimate)
        out.update(cx=cx, cy=cy, scale=scale)
        v = _verdict(ops, out, known, n_used)
    cov = np.array(_covariance(out["cov"], scale), dtype=float).reshape(3, 3)
    if v["degenerate"]:
        cov[:] = np.nan
    every = n_used == len(beta)
    if known:
        sigmas = sg[valid]
        sigma = math.sqrt(float((np.where(used, sg, 0.0) ** 2).sum()) / n_used)
    else:
        sigmas = np.full(len(beta) if every else int(valid.sum()), v["s_hat"])
        sigma = v["s_hat"]
    tcond = out["total"]
    theta = v["theta"] % TWO_PI
    return BearingSolution(
        pose=np.array([v["x"], v["y"], 0.0 if theta >= TWO_PI else theta]),
        covariance=cov,
        residuals=out["e"] if every else out["e"][valid],
        inliers=used if every else used[valid],
        in_front=out["in_front"] if every else out["in_front"][valid],
        sigmas=sigmas,
        method="total" if three else method,
        status=v["status"],
        sigma=sigma,
        sigma_estimated=not known,
        chi2=v["chi2"],
        dof=v["dof"],
        p_value=v["p_value"],
        conditioning=Conditioning(
            rcond=v["rcond"],
            position_error_per_deg=v["gdop"],
            total=None if math.isnan(tcond) else tcond,
            flags=flag_names(v["flags"]),
        ),
    )


def _batch_of_one(sol: BearingSolution, mask: np.ndarray) -> BatchSolution:
    """A :class:`BatchSolution` holding one scan (bearings at the positions of ``mask``)."""

    def spread(values: np.ndarray, fill: Any) -> np.ndarray:
        out = np.full(mask.shape, fill, dtype=np.asarray(values).dtype)
        out[mask] = values
        return out[None]

    c = sol.conditioning
    return BatchSolution(
        poses=sol.pose[None],
        covariances=sol.covariance[None],
        residuals=spread(sol.residuals, np.nan),
        inliers=spread(sol.inliers, False),
        in_front=spread(sol.in_front, False),
        sigmas=spread(sol.sigmas, np.nan),
        mask=mask[None].copy(),
        method=np.array([sol.method], dtype=object),
        status=np.array([sol.status], dtype=object),
        sigma=np.array([sol.sigma]),
        sigma_estimated=np.array([sol.sigma_estimated]),
        chi2=np.array([sol.chi2]),
        dof=np.array([sol.dof]),
        p_value=np.array([sol.p_value]),
        rcond=np.array([c.rcond]),
        position_error_per_deg=np.array([c.position_error_per_deg]),
        total_conditioning=np.array([np.nan if c.total is None else c.total]),
        flags=np.array([sum(_BIT[f] for f in c.flags)]),
    )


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
    ops = _ArrayOps
    rows, cx, cy, scale = _rows(ops, lm, beta, mask, used, inv_var)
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
    out = _diagnose(ops, rows, n_used, known, (x, y, t, tcond, singular))
    out.update(cx=cx, cy=cy, scale=scale, method=method_out)
    return out


def _verdict(ops: Any, out: dict[str, Any], known: Any, n_used: Any) -> dict[str, Any]:
    """World-frame pose, χ² test and status of solved scans (``n_used ≥ 3``)."""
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
    if ops.scalar:
        p_value = _chi2_sf_scalar(chi2, dof) if tested else math.nan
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


def _covariance(c: tuple[Any, ...], scale: Any) -> tuple[Any, ...]:
    """Row-major 3×3 covariance in the world frame from the normalised upper triangle."""
    c00, c01, c02, c11, c12, c22 = c
    s2 = scale * scale
    return (c00 * s2, c01 * s2, c02 * scale, c01 * s2, c11 * s2, c12 * scale, c02 * scale, c12 * scale, c22)


def _assemble(
    out: dict[str, Any],
    mask: np.ndarray,
    used: np.ndarray,
    sg: np.ndarray,
    known: np.ndarray,
    n_used: np.ndarray,
) -> BatchSolution:
    """World-frame poses and covariances, status and the result arrays of a batch."""
    nb = len(mask)
    v = _verdict(_ArrayOps, out, known, n_used)
    enough = n_used >= 3
    status = np.where(enough, v["status"], "too_few").astype(object)
    poses = np.stack([v["x"], v["y"], wrap_turn(v["theta"])], axis=1)
    poses[~enough] = np.nan
    cov = np.stack(np.broadcast_arrays(*_covariance(out["cov"], out["scale"])), axis=1).reshape(nb, 3, 3)
    cov[~enough | v["degenerate"]] = np.nan
    s_hat = v["s_hat"]
    sigmas = np.where(mask, np.where(known[:, None], sg, s_hat[:, None]), np.nan)
    mean_var = (np.where(used, np.nan_to_num(sg), 0.0) ** 2).sum(axis=1) / np.maximum(n_used, 1)
    sigma = np.where(known, np.sqrt(mean_var), s_hat)
    return BatchSolution(
        poses=poses,
        covariances=cov,
        residuals=np.where(mask, out["e"], np.nan),
        inliers=used.copy(),
        in_front=mask & out["in_front"],
        sigmas=sigmas,
        mask=mask.copy(),
        method=np.where(enough, out["method"], "none").astype(object),
        status=status,
        sigma=np.where(enough | known, sigma, np.nan),
        sigma_estimated=~known,
        chi2=np.where(enough, v["chi2"], np.nan),
        dof=n_used - 3,
        p_value=np.where(enough, v["p_value"], np.nan),
        rcond=np.where(enough, v["rcond"], 0.0),
        position_error_per_deg=np.where(enough, v["gdop"], np.nan),
        total_conditioning=np.asarray(out["total"], dtype=float) * np.ones(nb),
        flags=np.where(enough, v["flags"], 0).astype(int),
    )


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
