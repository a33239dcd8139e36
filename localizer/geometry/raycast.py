"""Exact geometry of single rays and cones against facets (no intervals).

Used to simulate readings and to explain a reading at one pose; the solver's
guaranteed tests live in :mod:`localizer.ranges.sector`.
"""

from __future__ import annotations

import numpy as np


def cast_rays(
    facets: np.ndarray, origins: np.ndarray, directions: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance along each ray to the first facet it meets, from either side.

    Parameters
    ----------
    facets
        ``(m, 4)`` segments ``ax, ay, bx, by``.
    origins
        ``(n, 2)`` ray origins.
    directions
        ``(n,)`` ray directions (rad).

    Returns
    -------
    distance, facet
        ``(n,)`` distances (``inf`` where nothing is hit) and ``(n,)`` facet
        indices (``-1`` where nothing is hit).

    Examples
    --------
    >>> d, f = cast_rays(np.array([[1.0, -1, 1, 1]]), np.zeros((2, 2)), np.array([0.0, np.pi]))
    >>> d.tolist(), f.tolist()
    ([1.0, inf], [0, -1])
    """
    facets = np.asarray(facets, dtype=float).reshape(-1, 4)
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    e = np.stack([np.cos(directions), np.sin(directions)], axis=-1).reshape(-1, 2)
    a = facets[None, :, :2]
    ab = facets[None, :, 2:] - facets[None, :, :2]
    ao = a - o[:, None, :]
    ex, ey = e[:, None, 0], e[:, None, 1]
    denom = ex * ab[..., 1] - ey * ab[..., 0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (ao[..., 0] * ab[..., 1] - ao[..., 1] * ab[..., 0]) / denom
        s = (ao[..., 0] * ey - ao[..., 1] * ex) / denom
    hit = (np.abs(denom) > 1e-15) & (t > 0) & (s >= 0) & (s <= 1)
    t = np.where(hit, t, np.inf)
    if t.shape[1] == 0:
        return np.full(len(o), np.inf), np.full(len(o), -1)
    idx = np.argmin(t, axis=1)
    dist = t[np.arange(len(o)), idx]
    return dist, np.where(np.isfinite(dist), idx, -1)


def nearest_in_cone(
    facets: np.ndarray, origins: np.ndarray, directions: np.ndarray, half_widths: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance to the nearest facet point inside each cone (the first echo).

    The cone of ray ``i`` is every direction within ``half_widths[i]`` of
    ``directions[i]`` (``half_width < π/2``). The nearest point of a segment in a
    cone is a segment end, the foot of the perpendicular, or where a cone edge
    crosses the segment; all are tried.

    Examples
    --------
    >>> wall = np.array([[1.0, -5, 1, 5]])
    >>> d, _ = nearest_in_cone(wall, np.zeros((1, 2)), np.array([0.3]), np.array([0.4]))
    >>> round(float(d[0]), 12)  # the perpendicular foot lies inside the cone
    1.0
    """
    facets = np.asarray(facets, dtype=float).reshape(-1, 4)
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    phi = np.asarray(directions, dtype=float).reshape(-1)
    gam = np.asarray(half_widths, dtype=float).reshape(-1)
    n, m = len(o), len(facets)
    if m == 0:
        return np.full(n, np.inf), np.full(n, -1)
    a = facets[None, :, :2] - o[:, None, :]  # (n, m, 2), relative to the apex
    b = facets[None, :, 2:] - o[:, None, :]
    ab = b - a
    ll = np.maximum((ab**2).sum(-1), 1e-300)
    s_foot = np.clip(-(a * ab).sum(-1) / ll, 0.0, 1.0)
    candidates = [np.zeros((n, m)), np.ones((n, m)), s_foot]
    for edge in (phi - gam, phi + gam):
        ex, ey = np.cos(edge)[:, None], np.sin(edge)[:, None]
        denom = ex * ab[..., 1] - ey * ab[..., 0]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = (a[..., 0] * ey - a[..., 1] * ex) / denom
        candidates.append(np.where(np.isfinite(s), np.clip(s, 0.0, 1.0), 0.0))
    best = np.full((n, m), np.inf)
    cphi, sphi = np.cos(phi)[:, None], np.sin(phi)[:, None]
    cos_g = np.cos(gam)[:, None]
    for s in candidates:
        p = a + s[..., None] * ab
        r = np.sqrt((p**2).sum(-1))
        along = p[..., 0] * cphi + p[..., 1] * sphi
        # Inside the cone: angle to the axis at most gamma (tiny slack for the edge points).
        inside = (r > 0) & (along >= r * cos_g - 1e-12 * np.maximum(r, 1.0))
        best = np.minimum(best, np.where(inside, r, np.inf))
    idx = np.argmin(best, axis=1)
    dist = best[np.arange(n), idx]
    return dist, np.where(np.isfinite(dist), idx, -1)
