"""Random maps, poses and sensor layouts for property tests."""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LineString, Point, Polygon

from localizer.core.map import Map
from localizer.io.mapfile import map_from_dict


def random_room(rng: np.random.Generator, offset: float = 0.0) -> tuple[Map, Polygon]:
    """A star-shaped room, maybe with a pillar and a thin wall, far from the origin if asked.

    Rings are listed in a random orientation, so the map reader's normalisation is exercised.
    """
    cx, cy = offset + rng.uniform(-1, 1), offset + rng.uniform(-1, 1)
    while True:
        k = int(rng.integers(4, 10))
        ang = np.sort(rng.uniform(0, 2 * math.pi, k))
        rad = rng.uniform(1.5, 4.0, k)
        ring = [
            [float(cx + r * math.cos(a)), float(cy + r * math.sin(a))] for a, r in zip(ang, rad, strict=True)
        ]
        if Polygon(ring).is_valid and np.min(np.diff(np.append(ang, ang[0] + 2 * math.pi))) > 0.2:
            break
    if rng.uniform() < 0.5:
        ring = ring[::-1]
    poly = Polygon(ring)
    doc: dict = {"name": "random", "free_space": [{"exterior": ring}]}
    if rng.uniform() < 0.5:
        s = rng.uniform(0.1, 0.3)
        px, py = cx + rng.uniform(-0.5, 0.5), cy + rng.uniform(-0.5, 0.5)
        hole = [[px - s, py - s], [px + s, py - s], [px + s, py + s], [px - s, py + s]]
        if rng.uniform() < 0.5:
            hole = hole[::-1]
        candidate = Polygon(ring, [hole])
        if candidate.is_valid and poly.contains(Polygon(hole).buffer(0.05)):
            doc["free_space"][0]["holes"] = [hole]
            poly = candidate
    if rng.uniform() < 0.3:
        a = rng.uniform(0, 2 * math.pi)
        wx, wy = cx + 0.8 * math.cos(a), cy + 0.8 * math.sin(a)
        doc["walls"] = [[[wx, wy], [wx + 0.6 * math.cos(a + 1), wy + 0.6 * math.sin(a + 1)]]]
        wall = LineString([(wx, wy), (wx + 0.6 * math.cos(a + 1), wy + 0.6 * math.sin(a + 1))])
        poly = _with_obstacle(poly, wall)
    return map_from_dict(doc), poly


def _with_obstacle(poly: Polygon, wall: LineString) -> Polygon:
    """Free space minus a thin wall, robust to GEOS topology trouble."""
    try:
        return poly.difference(wall.buffer(0.02))
    except Exception:  # fall back to a conservative free space
        return poly.buffer(-0.5)


def random_pose(
    rng: np.random.Generator, free: Polygon, margin: float = 0.35
) -> tuple[float, float, float] | None:
    """A pose in free space, at least ``margin`` from every wall (``None`` if none is found)."""
    inner = free.buffer(-margin)
    minx, miny, maxx, maxy = free.bounds
    for _ in range(2000):
        x, y = rng.uniform(minx, maxx), rng.uniform(miny, maxy)
        if inner.contains(Point(x, y)):
            return float(x), float(y), float(rng.uniform(-math.pi, 3 * math.pi))
    return None
