"""Exact pose from three landmark bearings: the ToTal algorithm.

V. Pierlot and M. Van Droogenbroeck, "A New Three Object Triangulation
Algorithm for Mobile Robot Positioning", IEEE Trans. Robotics 30(3), 2014.
The robot lies on three circles, each through two landmarks and the robot;
their centres follow from the landmarks and the cotangents of the angles
between bearings, and the robot position from one 2×2 determinant ``D``.
``D`` vanishes when the three circles coincide: the robot on the circle through
the three landmarks (or on their line), where no bearings fix the position.
The paper's figure of merit is ``1 / |D|``; :func:`total_pose` returns it made
dimensionless, ``span² / |D|``. It is zero when the robot is aligned with two
of the landmarks (the cotangent, hence ``D``, is infinite there) although that
pose is not especially well determined, so the solvers judge conditioning from
the Fisher information instead and report this figure beside it.

Everything is vectorised over any leading shape (a batch of scans, or scans ×
landmark triples for the outlier search).
"""

from __future__ import annotations

import numpy as np


def total_pose(landmarks: np.ndarray, bearings: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose from exactly three bearings, in closed form (ToTal).

    Parameters
    ----------
    landmarks
        ``(..., 3, 2)`` landmark positions, in any order.
    bearings
        ``(..., 3)`` bearings in the robot frame (rad, counter-clockwise).

    Returns
    -------
    pose, conditioning, ok
        ``(..., 3)`` poses ``x, y, theta`` (``theta`` in ``[0, 2π)``), the
        dimensionless figure ``span² / |D|`` (about 1 for a robot well inside
        the landmark triangle, growing without bound towards the circle through
        the three landmarks) and a mask of the triples where ``D`` is not zero.
        The position fits the three bearings exactly up to the line/ray
        ambiguity of a bearing: a landmark may come out *behind* its bearing,
        which the caller must check.

    Notes
    -----
    ToTal divides by ``sin`` of the angle between two bearings. The three
    landmarks are rolled so that the pair whose bearings are closest to
    parallel is (3, 1), whose cotangent the algorithm only uses multiplied
    through by the sine: the formula then stays exact when a pair of landmarks
    is aligned with the robot (two of the three pairs cannot be aligned unless
    all three are, which is degenerate anyway).

    Examples
    --------
    >>> lm = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    >>> true = np.array([1.0, 1.0, 0.3])
    >>> b = np.arctan2(lm[:, 1] - 1.0, lm[:, 0] - 1.0) - 0.3
    >>> pose, cond, ok = total_pose(lm, b)
    >>> np.allclose(pose, true), bool(ok)
    (True, True)
    >>> b = np.arctan2(lm[:, 1] - 3.0, lm[:, 0] - 4.0)  # (4, 3) is on the circle through them
    >>> bool(total_pose(lm, b)[2])
    False
    """
    with np.errstate(all="ignore"):  # degenerate triples give inf/NaN, reported through ``ok``
        return _total_pose(np.asarray(landmarks, dtype=float), np.asarray(bearings, dtype=float))


def _total_pose(lm: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`total_pose` on float arrays, floating-point warnings silenced."""
    # Sines of the angles between consecutive bearings: pair k is (k, k+1).
    diff = np.roll(beta, -1, axis=-1) - beta
    sines = np.abs(np.sin(diff))
    # Roll so that the most parallel pair (k, k+1) becomes (3, 1): start at k + 1.
    start = (np.argmin(sines, axis=-1) + 1) % 3
    idx = (start[..., None] + np.arange(3)) % 3
    b = np.take_along_axis(beta, idx, axis=-1)
    p = np.take_along_axis(lm, idx[..., None], axis=-2)
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    x2, y2 = p[..., 1, 0], p[..., 1, 1]
    x1, y1 = p[..., 0, 0] - x2, p[..., 0, 1] - y2
    x3, y3 = p[..., 2, 0] - x2, p[..., 2, 1] - y2
    t12 = 1.0 / np.tan(b2 - b1)
    t23 = 1.0 / np.tan(b3 - b2)
    s31, c31 = np.sin(b1 - b3), np.cos(b1 - b3)
    x12, y12 = x1 + t12 * y1, y1 - t12 * x1
    x23, y23 = x3 - t23 * y3, y3 + t23 * x3
    # x31', y31', k31' of the paper, each multiplied by sin(α31).
    x31 = s31 * (x3 + x1) + c31 * (y3 - y1)
    y31 = s31 * (y3 + y1) - c31 * (x3 - x1)
    k31 = s31 * (x1 * x3 + y1 * y3) + c31 * (x1 * y3 - x3 * y1)
    d = (x12 - x23) * (s31 * y23 - y31) - (y12 - y23) * (s31 * x23 - x31)
    span2 = 0.5 * (x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3)
    xr = x2 + k31 * (y12 - y23) / d
    yr = y2 + k31 * (x23 - x12) / d
    # |D| of the paper is |d / sin(α31)|.
    conditioning = span2 * np.abs(s31) / np.abs(d)
    # Heading: circular mean of (world bearing − measured bearing).
    dz = (p[..., 0] - xr[..., None]) + 1j * (p[..., 1] - yr[..., None])
    unit = dz / np.where(np.abs(dz) > 0, np.abs(dz), 1.0)
    theta = np.angle(np.sum(unit * np.exp(-1j * b), axis=-1)) % (2 * np.pi)
    theta = np.where(theta >= 2 * np.pi, 0.0, theta)  # -0.0 % 2π rounds up to 2π
    ok = np.isfinite(xr) & np.isfinite(yr) & (conditioning < 1e12)
    pose = np.stack([xr, yr, theta], axis=-1)
    return pose, np.where(np.isfinite(conditioning), conditioning, np.inf), ok


def triple_poses(
    landmarks: np.ndarray, bearings: np.ndarray, triples: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """ToTal poses of every triple of every scan.

    Parameters
    ----------
    landmarks
        ``(B, n, 2)`` landmark positions.
    bearings
        ``(B, n)`` bearings (rad).
    triples
        ``(T, 3)`` indices into the ``n`` bearings.

    Returns
    -------
    poses, ok
        ``(B, T, 3)`` poses and ``(B, T)`` mask of the non-degenerate triples.

    Examples
    --------
    >>> lm = np.array([[[0.0, 0.0], [4.0, 0.0], [0.0, 3.0], [5.0, 5.0]]])
    >>> b = np.arctan2(lm[..., 1] - 1.0, lm[..., 0] - 1.0) - 0.3
    >>> poses, ok = triple_poses(lm, b, np.array([[0, 1, 2], [1, 2, 3]]))
    >>> poses.shape, bool(np.allclose(poses[0, :, :2], 1.0)), ok.tolist()
    ((1, 2, 3), True, [[True, True]])
    """
    pose, _, ok = total_pose(landmarks[:, triples], bearings[:, triples])
    return pose, ok
