"""What the bearing solvers return, and the thresholds their verdicts use.

:class:`BatchSolution` holds a batch of scans padded to a common number of
bearings; :class:`BearingSolution` is one scan, its bearings in input order.
Conditioning warnings travel as bits in a batch and as names in a scan
(:data:`FLAG_NAMES`, :data:`FLAG_BITS`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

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
#: The bit of each flag in :attr:`BatchSolution.flags`.
FLAG_BITS = {name: 1 << k for k, name in enumerate(FLAG_NAMES)}


def flag_names(bits: int) -> tuple[str, ...]:
    """The names of the conditioning flags set in ``bits``.

    Examples
    --------
    >>> flag_names(0b1001)
    ('ill_conditioned', 'narrow_cone')
    """
    return tuple(name for name in FLAG_NAMES if int(bits) & FLAG_BITS[name])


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
        return scan_solution({name: getattr(self, name)[i] for name in BATCH_FIELDS})


#: The field names of :class:`BatchSolution`, in order.
BATCH_FIELDS = tuple(f.name for f in fields(BatchSolution))


def scan_solution(f: Mapping[str, Any]) -> BearingSolution:
    """One scan's :class:`BearingSolution` from its padded :class:`BatchSolution` fields.

    ``f`` maps each name of :data:`BATCH_FIELDS` to that scan's value: ``(N,)``
    arrays over the bearings (``mask`` says which hold one), ``(3,)`` pose,
    ``(3, 3)`` covariance and scalars.
    """
    m = f["mask"]
    total = float(f["total_conditioning"])
    return BearingSolution(
        pose=f["poses"].copy(),
        covariance=f["covariances"].copy(),
        residuals=f["residuals"][m],
        inliers=f["inliers"][m],
        in_front=f["in_front"][m],
        sigmas=f["sigmas"][m],
        method=str(f["method"]),
        status=str(f["status"]),
        sigma=float(f["sigma"]),
        sigma_estimated=bool(f["sigma_estimated"]),
        chi2=float(f["chi2"]),
        dof=int(f["dof"]),
        p_value=float(f["p_value"]),
        conditioning=Conditioning(
            rcond=float(f["rcond"]),
            position_error_per_deg=float(f["position_error_per_deg"]),
            total=None if math.isnan(total) else total,
            flags=flag_names(int(f["flags"])),
        ),
    )


def batch_of_one(f: Mapping[str, Any]) -> BatchSolution:
    """A :class:`BatchSolution` of the one scan whose padded fields are ``f`` (see :func:`scan_solution`)."""
    labels = ("method", "status")
    return BatchSolution(
        **{name: np.array([f[name]], dtype=object if name in labels else None) for name in BATCH_FIELDS}
    )
