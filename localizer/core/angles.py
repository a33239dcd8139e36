"""Angles modulo a full turn: headings in ``[0, 2π)``; differences in ``(−π, π]``."""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap_turn(theta: np.ndarray | float) -> np.ndarray:
    """``theta`` modulo ``2π``, in ``[0, 2π)``.

    ``numpy.mod`` of a tiny negative angle rounds to ``2π`` itself (the exact
    result lies within half an ulp of it); that case maps to ``0``.

    Examples
    --------
    >>> float(np.mod(-1e-17, TWO_PI)) == TWO_PI, float(wrap_turn(-1e-17))
    (True, 0.0)
    >>> round(float(wrap_turn(-np.pi / 2)), 12) == round(1.5 * np.pi, 12)
    True
    """
    r = np.mod(theta, TWO_PI)
    return np.where(r >= TWO_PI, 0.0, r)


def wrap_turn_float(theta: float) -> float:
    """:func:`wrap_turn` of one angle, as a Python float.

    Examples
    --------
    >>> wrap_turn_float(2 * np.pi), wrap_turn_float(-0.0)
    (0.0, 0.0)
    """
    # Python's float modulo is numpy's (fmod, then moved to the divisor's sign): the same
    # number as wrap_turn, without numpy's cost on one value (3 µs against 0.1 µs).
    r = float(theta) % TWO_PI
    return (0.0 if r >= TWO_PI else r) + 0.0  # + 0.0: never -0.0


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``(−π, π]``.

    Examples
    --------
    >>> wrap_angle(np.array([3 * np.pi, -np.pi, 0.5])).round(6).tolist()
    [3.141593, 3.141593, 0.5]
    """
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), TWO_PI)
    return np.where(w <= -np.pi, w + TWO_PI, w)
