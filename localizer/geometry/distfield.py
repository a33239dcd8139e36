"""Facet-count-free bounds for the solver: a distance field and a facet grid.

- :class:`DistanceField` holds the exact distance from each point of a regular
  grid to the nearest facet. Distance is 1-Lipschitz, so for any point ``c``
  and grid point ``g``, ``dist(c) ≥ dist(g) − |c − g|``: if a disc of radius
  ``r`` around ``c`` has ``dist(c) > r`` by that bound, no facet meets the
  disc (METHOD.md §1.8). A ``never`` test whose cost does not depend on the map.
- :class:`FacetGrid` buckets facets into square cells, to list the facets near
  a disc without looking at the others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Per point, the distance to the nearest facet near it: ``nearest(grid, px, py)``.
Nearest = Callable[["FacetGrid", np.ndarray, np.ndarray], np.ndarray]

# Relative and absolute slack on float distances (a few ulps, generously).
_REL = 1e-12
_ABS = 1e-9


def point_segment_distance(px: np.ndarray, py: np.ndarray, facets: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to segments ``(..., 4)``, broadcasting.

    Examples
    --------
    >>> point_segment_distance(np.array([0.0, 3.0]), np.array([1.0, 0.0]), np.array([[-1.0, 0, 1, 0]] * 2))
    array([1., 2.])
    """
    ax, ay, bx, by = facets[..., 0], facets[..., 1], facets[..., 2], facets[..., 3]
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def nearest_facet_distance(grid: FacetGrid, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Per point, the least distance to the facets of the 3 × 3 cells of ``grid`` around it, at most
    one cell.

    Examples
    --------
    >>> g = FacetGrid.build(np.array([[0.0, 0, 1, 0]]), 1.0)
    >>> nearest_facet_distance(g, np.array([0.5, 0.5]), np.array([0.25, 5.0])).tolist()
    [0.25, 1.0]
    """
    best = np.full(len(px), grid.cell)
    for q, j in grid.neighbourhood(px, py):
        if len(q) == 0:
            continue
        d = point_segment_distance(px[q], py[q], grid.facets[j])
        # q is sorted: reduce each point's run of candidates to its minimum.
        starts = np.flatnonzero(np.concatenate([[True], q[1:] != q[:-1]]))
        best[q[starts]] = np.minimum(best[q[starts]], np.minimum.reduceat(d, starts))
    return best


@dataclass(frozen=True)
class DistanceField:
    """Distances from a grid of points to the nearest facet.

    Attributes
    ----------
    x0, y0
        Position of grid point ``(0, 0)``.
    step
        Grid spacing (m).
    dist
        ``(ny, nx)`` distances, rounded down by a small slack.
    """

    x0: float
    y0: float
    step: float
    dist: np.ndarray

    @staticmethod
    def build(grid: FacetGrid, step: float, nearest: Nearest | None = None) -> DistanceField:
        """Grid over the facets' extent at spacing ``step``.

        Each grid point looks only at the facets of the facet grid's 3 × 3
        cells around it: the distance is exact where it is below one cell, and
        capped at one cell (still a valid lower bound) elsewhere. ``nearest``
        computes those distances (default :func:`nearest_facet_distance`; a
        compiled one must give the same numbers).
        """
        f = grid.facets
        xs = np.arange(f[:, 0::2].min() - step, f[:, 0::2].max() + 2 * step, step)
        ys = np.arange(f[:, 1::2].min() - step, f[:, 1::2].max() + 2 * step, step)
        gx, gy = np.meshgrid(xs, ys)
        best = (nearest or nearest_facet_distance)(grid, gx.ravel(), gy.ravel())
        dist = best.reshape(gx.shape) * (1 - _REL) - _ABS
        return DistanceField(float(xs[0]), float(ys[0]), float(step), dist)

    def lower_bound(self, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
        """A lower bound on the distance from points ``(cx, cy)`` to the nearest facet."""
        ny, nx = self.dist.shape
        ix = np.clip(np.rint((cx - self.x0) / self.step), 0, nx - 1).astype(np.int64)
        iy = np.clip(np.rint((cy - self.y0) / self.step), 0, ny - 1).astype(np.int64)
        gx = self.x0 + ix * self.step
        gy = self.y0 + iy * self.step
        off = np.hypot(cx - gx, cy - gy) * (1 + _REL) + _ABS
        return self.dist[iy, ix] - off


@dataclass(frozen=True)
class FacetGrid:
    """Facets bucketed by the square cells their bounding boxes meet.

    Attributes
    ----------
    x0, y0, cell
        Grid origin and cell size.
    nx, ny
        Grid size in cells.
    start, items
        CSR layout: the facets of cell ``c`` are ``items[start[c]:start[c + 1]]``.
    facets
        The facets, ``(m, 4)``.
    """

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int
    start: np.ndarray
    items: np.ndarray
    facets: np.ndarray

    @staticmethod
    def build(facets: np.ndarray, cell: float) -> FacetGrid:
        """Bucket ``facets`` into cells of size ``cell``."""
        f = np.asarray(facets, dtype=float).reshape(-1, 4)
        x0 = float(min(f[:, 0].min(), f[:, 2].min())) - cell
        y0 = float(min(f[:, 1].min(), f[:, 3].min())) - cell
        nx = int((max(f[:, 0].max(), f[:, 2].max()) - x0) // cell) + 2
        ny = int((max(f[:, 1].max(), f[:, 3].max()) - y0) // cell) + 2
        cx0 = ((np.minimum(f[:, 0], f[:, 2]) - x0) // cell).astype(np.int64)
        cx1 = ((np.maximum(f[:, 0], f[:, 2]) - x0) // cell).astype(np.int64)
        cy0 = ((np.minimum(f[:, 1], f[:, 3]) - y0) // cell).astype(np.int64)
        cy1 = ((np.maximum(f[:, 1], f[:, 3]) - y0) // cell).astype(np.int64)
        wx, wy = cx1 - cx0 + 1, cy1 - cy0 + 1
        reps = wx * wy
        fid = np.repeat(np.arange(len(f)), reps)
        local = np.arange(int(reps.sum())) - np.repeat(np.cumsum(reps) - reps, reps)
        cxs = cx0[fid] + local % wx[fid]
        cys = cy0[fid] + local // wx[fid]
        cell_id = cys * nx + cxs
        order = np.argsort(cell_id, kind="stable")
        start = np.searchsorted(cell_id[order], np.arange(nx * ny + 1))
        return FacetGrid(x0, y0, float(cell), nx, ny, start, fid[order], f)

    def most_near(self) -> int:
        """The most facet entries any 3 × 3 block of cells holds: a bound on :meth:`near`'s pairs per
        point."""
        counts = np.diff(self.start).reshape(self.ny, self.nx)
        padded = np.pad(counts, 1)
        ny, nx = self.ny, self.nx
        shifts = [(dy, dx) for dy in (0, 1, 2) for dx in (0, 1, 2)]
        block = sum(padded[dy : dy + ny, dx : dx + nx] for dy, dx in shifts)
        return int(block.max()) if block.size else 0

    def neighbourhood(self, cx: np.ndarray, cy: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """For each of the 9 cells around each point: ``(query, facet)`` pairs, query sorted."""
        k = len(cx)
        ix = np.floor((cx - self.x0) / self.cell).astype(np.int64)
        iy = np.floor((cy - self.y0) / self.cell).astype(np.int64)
        out = []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                jx, jy = ix + dx, iy + dy
                ok = (jx >= 0) & (jx < self.nx) & (jy >= 0) & (jy < self.ny)
                cid = np.where(ok, jy * self.nx + jx, 0)
                counts = np.where(ok, self.start[cid + 1] - self.start[cid], 0)
                q = np.repeat(np.arange(k), counts)
                offs = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
                out.append((q, self.items[self.start[cid[q]] + offs]))
        return out

    def near(self, cx: np.ndarray, cy: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Facets within ``radius`` of each point (``radius ≤ cell``): ``(query, facet)`` pairs.

        Each point looks at the 3 × 3 cells around its own, which hold every
        facet within one cell size of it.
        """
        parts = list(self.neighbourhood(cx, cy))
        q = np.concatenate([p[0] for p in parts])
        f = np.concatenate([p[1] for p in parts])
        d = point_segment_distance(cx[q], cy[q], self.facets[f])
        keep = d <= radius[q] * (1 + _REL) + _ABS
        q, f = q[keep], f[keep]
        code = np.sort(q * len(self.facets) + f)
        code = code[np.concatenate([[True], code[1:] != code[:-1]])] if len(code) else code
        return code // len(self.facets), code % len(self.facets)
