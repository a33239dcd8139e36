"""Random walks of a robot: true poses and the true odometry increments between them."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from localizer.tracking.odometry import OdometryStep, compose


def random_walk(
    rng: np.random.Generator,
    start: tuple[float, float, float],
    n: int,
    inside: Callable[[float, float], bool],
    forward: tuple[float, float] = (0.1, 0.5),
    lateral: float = 0.05,
    turn: float = 0.6,
    tries: int = 200,
) -> tuple[list[tuple[float, float, float]], list[OdometryStep]]:
    """``n`` steps from ``start`` that stay where ``inside(x, y)`` holds.

    A step that finds no way forward in ``tries`` draws turns a quarter turn on the spot.
    """
    poses, incs = [start], []
    for _ in range(n):
        for _try in range(tries):
            dx, dy = float(rng.uniform(*forward)), float(rng.uniform(-lateral, lateral))
            inc = OdometryStep(dx, dy, float(rng.uniform(-turn, turn)))
            nxt = compose(poses[-1], inc)
            if inside(nxt[0], nxt[1]):
                break
        else:
            inc = OdometryStep(0.0, 0.0, math.pi / 2)
            nxt = compose(poses[-1], inc)
        poses.append(nxt)
        incs.append(inc)
    return poses, incs
