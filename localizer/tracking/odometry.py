"""Odometry increments between two scans and their error bounds (METHOD.md §4).

An increment ``(Δx, Δy, Δθ)`` is the motion from the pose at scan ``k`` to the
pose at scan ``k + 1``, in the robot frame at scan ``k``. Its error is bounded
per translation component by ``a + b·|Δ|`` (``|Δ|`` the distance travelled)
and in heading by ``a + b·|Δθ| + c·|Δ|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.errors import InputError


@dataclass(frozen=True)
class OdometryStep:
    """A measured increment in the robot frame at the earlier scan.

    Attributes
    ----------
    dx, dy
        Translation (m), forward and to the left.
    dtheta
        Rotation (rad), counter-clockwise, not wrapped beyond ``(-π, π]`` by the reader.
    """

    dx: float
    dy: float
    dtheta: float

    @property
    def distance(self) -> float:
        """``|Δ|``, the distance travelled (m)."""
        return math.hypot(self.dx, self.dy)


@dataclass(frozen=True)
class OdometryErrorModel:
    """Bounds on the error of one increment.

    Attributes
    ----------
    trans_abs, trans_rel
        ``a`` (m) and ``b`` of ``a + b·|Δ|``, the bound on each translation component.
    theta_abs, theta_rel
        ``a`` (rad) and ``b`` of the heading bound ``a + b·|Δθ| + c·|Δ|``.
    theta_per_m
        ``c`` (rad per metre travelled).

    Examples
    --------
    >>> e = OdometryErrorModel(0.05, 0.1, math.radians(2), 0.1)
    >>> et, eth = e.bounds(OdometryStep(1.0, 0.0, math.radians(20)))
    >>> round(et, 6), round(math.degrees(eth), 6)
    (0.15, 4.0)
    """

    trans_abs: float = 0.05
    trans_rel: float = 0.10
    theta_abs: float = math.radians(2.0)
    theta_rel: float = 0.10
    theta_per_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("trans_abs", "trans_rel", "theta_abs", "theta_rel", "theta_per_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"odometry error {name} must be a non-negative number, not {v!r}")

    def bounds(self, step: OdometryStep) -> tuple[float, float]:
        """``(e_t, e_θ)``: the bound on each translation component (m) and on the heading (rad).

        Rounded up so that the float bound is at least the real one.
        """
        d = step.distance
        et = self.trans_abs + self.trans_rel * d
        eth = self.theta_abs + self.theta_rel * abs(step.dtheta) + self.theta_per_m * d
        return float(np.nextafter(et * (1 + 2**-50), np.inf)), float(np.nextafter(eth * (1 + 2**-50), np.inf))


def wrap_pi(a: float) -> float:
    """An angle in ``(-π, π]``."""
    w = math.remainder(a, 2 * math.pi)
    return math.pi if w == -math.pi else w


def relative_pose(frm: tuple[float, float, float], to: tuple[float, float, float]) -> OdometryStep:
    """The increment from pose ``frm`` to pose ``to``, in the frame of ``frm``.

    Examples
    --------
    >>> s = relative_pose((1.0, 1.0, math.pi / 2), (1.0, 2.0, math.pi))
    >>> round(s.dx, 9), round(s.dy, 9), round(s.dtheta, 9)
    (1.0, 0.0, 1.570796327)
    """
    x0, y0, t0 = frm
    c, s = math.cos(t0), math.sin(t0)
    ex, ey = to[0] - x0, to[1] - y0
    return OdometryStep(c * ex + s * ey, -s * ex + c * ey, wrap_pi(to[2] - t0))


def compose(pose: tuple[float, float, float], step: OdometryStep) -> tuple[float, float, float]:
    """The pose reached from ``pose`` by ``step`` (float, not guaranteed: for simulation and checks)."""
    x, y, t = pose
    c, s = math.cos(t), math.sin(t)
    return (x + c * step.dx - s * step.dy, y + s * step.dx + c * step.dy, t + step.dtheta)


def step_error(measured: OdometryStep, true: OdometryStep) -> tuple[float, float, float]:
    """``(|e_x|, |e_y|, |e_θ|)`` of a measured increment against the true one."""
    return (
        abs(measured.dx - true.dx),
        abs(measured.dy - true.dy),
        abs(wrap_pi(measured.dtheta - true.dtheta)),
    )


def within(err: OdometryErrorModel, measured: OdometryStep, true: OdometryStep) -> bool:
    """Whether the true increment lies within the bounds around the measured one."""
    et, eth = err.bounds(measured)
    ex, ey, eh = step_error(measured, true)
    return ex <= et and ey <= et and eh <= eth


