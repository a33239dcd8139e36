"""Counting beams over a grid of cells in each box: pruning and splitting (METHOD.md §1.5).

Each box is cut into ``G × G × G`` cells (``x``, ``y``, ``θ``), one bit each
of a ``uint64``. A (box, beam, facet) triple can hold only inside its
contracted enclosure, so it reaches the cells that enclosure meets; a beam
reaches the union of its candidates' cells (every cell when it is proven to
hold, or not examined yet; none when it is proven not to). A pose can be
consistent with ``q`` beams only in a cell that ``q`` beams reach. The other
cells are dropped; children are the halves of a box that keep some cells,
each shrunk to the hull of its cells, and each inherits only the triples
that reach it.

Cell membership is decided with a slack of ``10⁻⁶`` cell widths, so a point on
or near a cell boundary belongs to both cells; hulls are rounded outwards.
"""

from __future__ import annotations

import numpy as np

from localizer.geometry.interval import Interval

G = 4
ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
_CELLS = np.arange(G**3)
# Per cell, its index along x, y and θ.
CELL_INDEX = np.stack([_CELLS % G, (_CELLS // G) % G, _CELLS // (G * G)])
# Cells of a box closer than this (in cell widths) to a boundary count on both sides.
_INDEX_SLACK = 1e-6


def _range_masks() -> np.ndarray:
    """``(3, G, G)``: per dimension ``d``, the mask of the cells with ``a ≤ index_d ≤ b``."""
    bit = np.left_shift(np.uint64(1), _CELLS.astype(np.uint64))
    out = np.zeros((3, G, G), dtype=np.uint64)
    for d in range(3):
        for a in range(G):
            for b in range(a, G):
                sel = (CELL_INDEX[d] >= a) & (CELL_INDEX[d] <= b)
                out[d, a, b] = np.bitwise_or.reduce(bit[sel])
    return out


RANGE_MASKS = _range_masks()


def triple_cells(
    boxes: np.ndarray, b: np.ndarray, enclosures: tuple[Interval, Interval, Interval]
) -> np.ndarray:
    """Mask of the cells of box ``b`` that each triple's enclosure ``(x, y, θ)`` meets.

    An empty enclosure (``lo > hi`` in some dimension) meets no cell.

    Examples
    --------
    >>> box = np.array([[0.0, 4.0, 0.0, 4.0, 0.0, 4.0]])
    >>> one = Interval(np.array([1.5]), np.array([1.5]))
    >>> int(triple_cells(box, np.array([0]), (one, one, one))[0]) == 1 << (1 + 4 + 16)
    True
    >>> edge = Interval(np.array([2.0]), np.array([2.0]))  # on a boundary: both cells
    >>> bin(int(triple_cells(box, np.array([0]), (edge, one, one))[0])).count("1")
    2
    """
    mask = np.full(len(b), ALL, dtype=np.uint64)
    for d, c in enumerate(enclosures):
        lo = boxes[b, 2 * d]
        w = boxes[b, 2 * d + 1] - lo
        ok = w > 0
        safe = np.where(ok, w, 1.0)
        with np.errstate(invalid="ignore", over="ignore"):
            a0 = np.floor((c.lo - lo) / safe * G - _INDEX_SLACK)
            a1 = np.floor((c.hi - lo) / safe * G + _INDEX_SLACK)
        a0 = np.where(ok & np.isfinite(a0), np.clip(a0, 0, G - 1), 0).astype(np.int64)
        a1 = np.where(ok & np.isfinite(a1), np.clip(a1, 0, G - 1), G - 1).astype(np.int64)
        empty = ~(c.lo <= c.hi)
        mask &= np.where(empty, np.uint64(0), RANGE_MASKS[d, a0, np.maximum(a0, a1)])
    return mask


def surviving_cells(
    n_boxes: int, n_beams: int, b: np.ndarray, i: np.ndarray, masks: np.ndarray, full: np.ndarray, q: int
) -> np.ndarray:
    """Per box, the mask of the cells that at least ``q`` beams reach.

    Parameters
    ----------
    n_boxes, n_beams
        Shape of the pair arrays.
    b, i, masks
        Per triple: box, beam and the cells it reaches.
    full
        ``(n_boxes, n_beams)`` bool: pairs that reach every cell.
    q
        Beams needed.
    """
    per_pair = np.zeros((n_boxes, n_beams), dtype=np.uint64)
    np.bitwise_or.at(per_pair, (b, i), masks)
    per_pair[full] = ALL
    out = np.zeros(n_boxes, dtype=np.uint64)
    weights = np.left_shift(np.uint64(1), _CELLS.astype(np.uint64))
    # Rows in chunks: the bit counts take n_beams × 64 bytes per box.
    rows_per_chunk = max(1, (1 << 24) // max(64 * n_beams, 1))
    for start in range(0, n_boxes, rows_per_chunk):
        chunk = per_pair[start : start + rows_per_chunk]
        bits = np.unpackbits(chunk.view(np.uint8).reshape(len(chunk), n_beams, 8), axis=2, bitorder="little")
        alive = bits.sum(axis=1, dtype=np.int32) >= q
        out[start : start + len(chunk)] = np.bitwise_or.reduce(np.where(alive, weights, np.uint64(0)), axis=1)
    return out


def cells_hull(frames: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """The boxes ``(K, 6)`` hulling the given cells of each frame box (outward rounded).

    Examples
    --------
    >>> frame = np.array([[0.0, 4.0, 0.0, 8.0, 0.0, 1.0]])
    >>> cells_hull(frame, np.array([1 << 1], dtype=np.uint64)).round(6).tolist()
    [[1.0, 2.0, 0.0, 2.0, 0.0, 0.25]]
    """
    k = len(frames)
    bits = np.unpackbits(cells.astype(np.uint64).view(np.uint8).reshape(k, 8), axis=1, bitorder="little")
    bits = bits.astype(bool)
    out = frames.copy()
    for d in range(3):
        k0 = np.where(bits, CELL_INDEX[d], G).min(axis=1)
        k1 = np.where(bits, CELL_INDEX[d], -1).max(axis=1)
        lo, hi = frames[:, 2 * d], frames[:, 2 * d + 1]
        w = hi - lo
        new_lo = lo + w * (k0 / G)
        new_hi = lo + w * ((k1 + 1) / G)
        # Outwards by far more than the rounding of the two operations above
        # (and by one float more, for subnormal widths where that step vanishes).
        new_lo = np.nextafter(new_lo - (w * 1e-9 + np.abs(new_lo) * 2.0**-50), -np.inf)
        new_hi = np.nextafter(new_hi + (w * 1e-9 + np.abs(new_hi) * 2.0**-50), np.inf)
        out[:, 2 * d] = np.where(k0 <= 0, lo, np.maximum(lo, new_lo))
        out[:, 2 * d + 1] = np.where(k1 >= G - 1, hi, np.minimum(hi, new_hi))
    return out


def halves(
    frames: np.ndarray, cells: np.ndarray, splittable: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Children of each box: the halves (in every splittable dimension) that keep cells.

    Parameters
    ----------
    frames
        ``(P, 6)`` boxes, the frames of their cell grids.
    cells
        ``(P,)`` surviving cells of each.
    splittable
        ``(P, 3)`` bool: dimensions to halve (the others stay whole).

    Returns
    -------
    parent, octant, child_cells
        Per child, in parent order: its parent's row, which of the up to eight
        halves it is, and its cells.
    """
    parents, octants, masks = [], [], []
    for o in range(8):
        m = np.full(len(frames), ALL, dtype=np.uint64)
        applies = np.ones(len(frames), dtype=bool)
        for d in range(3):
            upper = (o >> d) & 1
            applies &= splittable[:, d] | (upper == 0)
            part = RANGE_MASKS[d, 2, 3] if upper else RANGE_MASKS[d, 0, 1]
            m &= np.where(splittable[:, d], part, RANGE_MASKS[d, 0, G - 1])
        c = cells & m
        ok = applies & (c != 0)
        parents.append(np.flatnonzero(ok))
        octants.append(np.full(int(ok.sum()), o, dtype=np.int64))
        masks.append(c[ok])
    parent = np.concatenate(parents)
    octant = np.concatenate(octants)
    child_cells = np.concatenate(masks)
    order = np.lexsort((octant, parent))
    return parent[order], octant[order], child_cells[order]
