"""Snapping boxes onto a regular grid of cells: a guaranteed outer cover of bounded count.

A :class:`Grid` has cells ``hx × hy`` anchored at ``(x0, y0)`` (the search
domain's corner) and ``n_t`` heading cells over the full turn. A cell is an
integer key; its bounds are always computed by the same float expressions
(``x0 + i·hx``), so neighbouring cells share their float edge exactly and the
cells found for a box cover it: the first and last index are checked against
those float edges and moved outwards where needed. Headings are reduced to
``[0, 2π)`` in interval arithmetic and widened by ``1e-9`` rad before they
are snapped (the shift by a multiple of ``2π`` and the wrap of the cell
edges are then safely inside the margin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from localizer.errors import InputError
from localizer.geometry import interval as iv
from localizer.geometry.interval import Interval

FULL_TURN_HI = float(np.nextafter(2 * np.pi, np.inf))
_THETA_MARGIN = 1e-9
_BITS_XY, _BITS_T = 25, 12
# Past this many (box, cell) pairs the cover is not enumerated: the grid is coarsened first.
_MAX_PAIRS = 4_000_000


@dataclass(frozen=True)
class Grid:
    """A regular grid of cells over ``x, y`` and the full turn.

    Attributes
    ----------
    x0, y0
        The corner of cell ``(0, 0)`` (m).
    hx, hy
        Cell sizes (m).
    nx, ny
        Number of cells in ``x`` and ``y`` (cells outside are dropped: no pose lies there).
    nt
        Number of heading cells over ``[0, 2π)``.
    """

    x0: float
    y0: float
    hx: float
    hy: float
    nx: int
    ny: int
    nt: int

    @staticmethod
    def over(domain: np.ndarray, cell_xy: float, cell_theta: float) -> Grid:
        """A grid over the ``(6,)`` domain's ``x, y`` range with cells of about the given size."""
        x0, x1, y0, y1 = (float(v) for v in domain[:4])
        if not (cell_xy > 0 and cell_theta > 0):
            raise InputError("grid cells must have a positive size")
        nx = max(1, math.ceil((x1 - x0) / cell_xy))
        ny = max(1, math.ceil((y1 - y0) / cell_xy))
        # The last cell's float upper edge must reach the domain's.
        while x0 + nx * cell_xy < x1:
            nx += 1
        while y0 + ny * cell_xy < y1:
            ny += 1
        nt = min(max(1, math.ceil(2 * math.pi / cell_theta)), 2**_BITS_T)
        if max(nx, ny) >= 2**_BITS_XY:
            raise InputError(f"the domain spans more than {2**_BITS_XY} cells of {cell_xy:g} m")
        return Grid(x0, y0, cell_xy, cell_xy, nx, ny, nt)

    @property
    def ht(self) -> float:
        """Heading cell size (rad)."""
        return 2 * math.pi / self.nt

    def coarser(self) -> Grid:
        """The grid with cells twice as large in every dimension (about twice, in heading)."""
        hx, hy = 2 * self.hx, 2 * self.hy
        nx, ny = (self.nx + 1) // 2, (self.ny + 1) // 2
        # The old last edge is the domain's upper bound or beyond; keep reaching it in floats.
        while self.x0 + nx * hx < self.x0 + self.nx * self.hx:
            nx += 1
        while self.y0 + ny * hy < self.y0 + self.ny * self.hy:
            ny += 1
        return replace(self, hx=hx, hy=hy, nx=nx, ny=ny, nt=max(1, (self.nt + 1) // 2))


def _index_range(lo: np.ndarray, hi: np.ndarray, o: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """First and last cell index whose float cells ``[o + i·h, o + (i+1)·h]`` cover ``[lo, hi]``."""
    with np.errstate(invalid="ignore", over="ignore"):
        a = np.floor((lo - o) / h)
        b = np.floor((hi - o) / h)
    a = np.clip(np.nan_to_num(a, nan=-1.0, neginf=-1.0, posinf=2.0**40), -1.0, 2.0**40)
    b = np.clip(np.nan_to_num(b, nan=2.0**40, neginf=-1.0, posinf=2.0**40), -1.0, 2.0**40)
    # The division and floor are rounded: check against the cells' own float edges.
    for _ in range(2):
        a = np.where(o + a * h > lo, a - 1, a)
        b = np.where(o + (b + 1) * h < hi, b + 1, b)
    return a.astype(np.int64), b.astype(np.int64)


def _theta_range(lo: np.ndarray, hi: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Unwrapped heading cell indices ``[a, b]`` covering ``[lo, hi]`` modulo ``2π`` (``b − a < nt``)."""
    t = Interval(np.asarray(lo, float), np.asarray(hi, float))
    k = np.floor(t.lo / (2 * math.pi))
    k = np.where(np.isfinite(k), k, 0.0)
    r = t - Interval.point(k) * iv.two_pi()
    a = np.floor((r.lo - _THETA_MARGIN) / grid.ht)
    b = np.floor((r.hi + _THETA_MARGIN) / grid.ht)
    full = ~(b - a < grid.nt - 1) | ~np.isfinite(lo) | ~np.isfinite(hi)
    a = np.where(full, 0, a)
    b = np.where(full, grid.nt - 1, b)
    return a.astype(np.int64), b.astype(np.int64)


def _encode(i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
    return (i << (_BITS_XY + _BITS_T)) | (j << _BITS_T) | k


def decode(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell indices ``(i, j, k)`` of keys."""
    keys = np.asarray(keys, dtype=np.int64)
    mask_t = (1 << _BITS_T) - 1
    mask_xy = (1 << _BITS_XY) - 1
    return keys >> (_BITS_XY + _BITS_T), (keys >> _BITS_T) & mask_xy, keys & mask_t


def _ranges(boxes: np.ndarray, grid: Grid) -> tuple[np.ndarray, ...]:
    ia, ib = _index_range(boxes[:, 0], boxes[:, 1], grid.x0, grid.hx)
    ja, jb = _index_range(boxes[:, 2], boxes[:, 3], grid.y0, grid.hy)
    ia, ib = np.maximum(ia, 0), np.minimum(ib, grid.nx - 1)
    ja, jb = np.maximum(ja, 0), np.minimum(jb, grid.ny - 1)
    ka, kb = _theta_range(boxes[:, 4], boxes[:, 5], grid)
    return ia, ib, ja, jb, ka, kb


def pair_count(boxes: np.ndarray, grid: Grid) -> int:
    """How many (box, cell) pairs the cover of ``boxes`` lists (an upper bound on its cells)."""
    if len(boxes) == 0:
        return 0
    ia, ib, ja, jb, ka, kb = _ranges(np.asarray(boxes, float).reshape(-1, 6), grid)
    n = np.maximum(ib - ia + 1, 0) * np.maximum(jb - ja + 1, 0) * (kb - ka + 1)
    return int(n.sum())


def box_keys(boxes: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Every (box, cell) pair of the cover: box indices and cell keys, ``(p,)`` each."""
    b = np.asarray(boxes, dtype=float).reshape(-1, 6)
    if len(b) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    ia, ib, ja, jb, ka, kb = _ranges(b, grid)
    ni, nj, nk = np.maximum(ib - ia + 1, 0), np.maximum(jb - ja + 1, 0), kb - ka + 1
    count = ni * nj * nk
    owner = np.repeat(np.arange(len(b)), count)
    # Position of each pair within its box's block, split into (di, dj, dk).
    start = np.cumsum(count) - count
    local = np.arange(int(count.sum())) - np.repeat(start, count)
    nk_o, nj_o = nk[owner], nj[owner]
    dk = local % nk_o
    dj = (local // nk_o) % nj_o
    di = local // (nk_o * nj_o)
    k = np.mod(ka[owner] + dk, grid.nt)
    return owner, _encode(ia[owner] + di, ja[owner] + dj, k)


def cover(boxes: np.ndarray, grid: Grid) -> np.ndarray:
    """Sorted unique keys of the cells that cover ``boxes`` (within the grid's ``x, y`` range)."""
    return np.unique(box_keys(boxes, grid)[1])


def cell_boxes(keys: np.ndarray, grid: Grid) -> np.ndarray:
    """The ``(K, 6)`` boxes of cells, headings in ``[0, 2π]``."""
    i, j, k = decode(keys)
    x0, y0, hx, hy, ht = grid.x0, grid.y0, grid.hx, grid.hy, grid.ht
    t_hi = np.where(k == grid.nt - 1, FULL_TURN_HI, (k + 1) * ht)
    return np.stack(
        [x0 + i * hx, x0 + (i + 1) * hx, y0 + j * hy, y0 + (j + 1) * hy, k * ht, t_hi], axis=1
    ).astype(float)


def regrid(boxes: np.ndarray, grid: Grid, max_cells: int) -> tuple[np.ndarray, Grid]:
    """Keys of a cover of ``boxes`` with at most ``max_cells`` cells, and the grid it is on.

    The grid is coarsened (cells doubled) until the cover fits; a cover by the
    whole grid is the last resort (``max_cells`` then does not hold only if
    even one cell per dimension exceeds it, which cannot happen for ``≥ 1``).
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 6)
    while True:
        pairs = pair_count(b, grid)
        if pairs <= _MAX_PAIRS:
            keys = cover(b, grid)
            if len(keys) <= max_cells:
                return keys, grid
        if grid.nx == grid.ny == grid.nt == 1:
            return cover(b, grid), grid
        grid = grid.coarser()
