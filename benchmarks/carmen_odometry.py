"""Odometry increments between the laser records of a CARMEN log, measured and corrected.

A corrected CARMEN log (Radish) holds, per laser record, the SLAM-corrected
laser pose and, between two records, ``ODOM x y theta tv rv accel t host
logger_t`` records of raw odometry::

    FLASER n r_0 … r_{n-1} x y theta odom_x odom_y odom_theta ipc_t host logger_t
    ODOM x y theta tv rv accel t host logger_t

For step ``k`` (laser record ``k`` to ``k + 1``):

- the *measured* increment is the last ``ODOM`` pose before record ``k + 1``,
  relative to the odometry pose of record ``k`` (its ``odom_*`` fields; in the
  Radish logs the odometry is reset to the corrected pose there, so these equal
  ``x y theta``), expressed in the robot frame at record ``k``;
- the *corrected* increment is the pose of record ``k + 1`` relative to that of
  record ``k``, in the same frame.

Their difference is the odometry error of the step. Steps with no ``ODOM``
between the two records are left out (counted in ``skipped``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.angles import wrap_angle
from localizer.errors import InputError


@dataclass(frozen=True)
class OdometrySteps:
    """Per-step increments of a log, in the robot frame at the step's first record.

    Attributes
    ----------
    index
        ``(n,)`` index ``k`` of the first laser record of each step (0-based, among the laser records).
    measured
        ``(n, 3)`` odometry increments ``dx, dy, dtheta`` (m, m, rad; ``dtheta`` in ``(-π, π]``).
    corrected
        ``(n, 3)`` increments between the corrected poses.
    poses
        ``(m, 3)`` corrected laser poses of all ``m`` laser records.
    skipped
        Steps left out for want of an ``ODOM`` record.
    """

    index: np.ndarray
    measured: np.ndarray
    corrected: np.ndarray
    poses: np.ndarray
    skipped: int

    @property
    def error(self) -> np.ndarray:
        """``(n, 3)`` measured minus corrected increment (heading wrapped to ``(-π, π]``)."""
        e = self.measured - self.corrected
        e[:, 2] = wrap_angle(e[:, 2])
        return e


def relative_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose ``b`` in the frame of pose ``a`` (both ``(..., 3)``): ``a⁻¹ ∘ b``.

    Examples
    --------
    >>> relative_pose(np.array([1.0, 1.0, np.pi / 2]), np.array([1.0, 3.0, np.pi])).round(9).tolist()
    [2.0, 0.0, 1.570796327]
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[..., 2] - a[..., 2])], axis=-1)


def _floats(tokens: list[str], source: str, lineno: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(t) for t in tokens)
    except ValueError:
        raise InputError(f"{what} is not a number", source, f"line {lineno}") from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{what} must be finite numbers", source, f"line {lineno}")
    return values


def read_odometry_steps(text: str, source: str = "<log>") -> OdometrySteps:
    """Measured and corrected increments between consecutive ``FLASER`` records of a log.

    Raises
    ------
    InputError
        For a malformed ``FLASER`` or ``ODOM`` record (naming its line), or a log with no ``FLASER``.

    Examples
    --------
    >>> log = ("FLASER 1 2.0 0 0 0 0 0 0 1.0 h 1.0\\n"
    ...        "ODOM 0.5 0 0 0 0 0 1.5 h 1.5\\nODOM 1.1 0.1 0.2 0 0 0 2.0 h 2.0\\n"
    ...        "FLASER 1 2.0 1 0 0.1 1 0 0.1 2.0 h 2.0\\n")
    >>> s = read_odometry_steps(log)
    >>> s.measured.round(3).tolist(), s.corrected.round(3).tolist(), s.error.round(3).tolist()
    ([[1.1, 0.1, 0.2]], [[1.0, 0.0, 0.1]], [[0.1, 0.1, 0.1]])
    """
    poses: list[tuple[float, ...]] = []
    odom_at: list[tuple[float, ...]] = []  # odometry pose logged with each laser record
    last_odom: list[tuple[float, ...] | None] = []  # last ODOM before each laser record
    current: tuple[float, ...] | None = None
    for k, line in enumerate(text.splitlines()):
        if line.startswith("ODOM"):
            tokens = line.split()
            if len(tokens) != 10:
                raise InputError(f"ODOM needs 10 fields, found {len(tokens)}", source, f"line {k + 1}")
            current = _floats(tokens[1:4], source, k + 1, "the ODOM pose")
        elif line.startswith("FLASER"):
            tokens = line.split()
            try:
                n = int(tokens[1])
            except (IndexError, ValueError):
                raise InputError("FLASER without a number of readings", source, f"line {k + 1}") from None
            if n < 1 or len(tokens) != n + 11:
                raise InputError(
                    f"FLASER with {n} readings needs {n + 11} fields, found {len(tokens)}",
                    source,
                    f"line {k + 1}",
                )
            poses.append(_floats(tokens[n + 2 : n + 5], source, k + 1, "the FLASER pose"))
            odom_at.append(_floats(tokens[n + 5 : n + 8], source, k + 1, "the FLASER odometry"))
            last_odom.append(current)
            current = None  # an ODOM counts only for the next laser record
    if not poses:
        raise InputError("no FLASER record in this log", source)
    p = np.array(poses)
    keep = [k for k in range(len(p) - 1) if last_odom[k + 1] is not None]
    idx = np.array(keep, dtype=np.int64)
    if len(idx):
        start_odom = np.array([odom_at[k] for k in keep])
        end_odom = np.array([last_odom[k + 1] for k in keep])
        measured = relative_pose(start_odom, end_odom)
        corrected = relative_pose(p[idx], p[idx + 1])
    else:
        measured = corrected = np.zeros((0, 3))
    return OdometrySteps(idx, measured, corrected, p, skipped=len(p) - 1 - len(idx))
