"""Connected components of a set of boxes (touching boxes are connected).

Heading may be periodic: boxes touching across ``θ = θ_lo ≡ θ_lo + 2π`` connect.
Candidate pairs come from a coarse grid over ``(y, θ)`` with a sort-and-sweep
on ``x`` inside each cell; labels by union–find. The sweep and the merging run
in compiled code when the extension is built (``_components.c``), else
vectorised over pairs with numpy; both give the same labels.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from localizer.core.angles import TWO_PI
from localizer.core.compiled import compiled_function


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    """Sorted distinct values (a sort is much faster than hashing here)."""
    a = np.sort(a)
    return a[np.concatenate([[True], a[1:] != a[:-1]])] if len(a) else a


def _overlap(a: np.ndarray, b: np.ndarray, periodic: bool, tol: float) -> np.ndarray:
    """Whether boxes ``a[k]`` and ``b[k]`` overlap or touch in every dimension."""
    ok = (a[:, 0] <= b[:, 1] + tol) & (b[:, 0] <= a[:, 1] + tol)
    ok &= (a[:, 2] <= b[:, 3] + tol) & (b[:, 2] <= a[:, 3] + tol)
    if not periodic:
        t_ok = (a[:, 4] <= b[:, 5] + tol) & (b[:, 4] <= a[:, 5] + tol)
        return ok & t_ok
    # Modulo a turn, whatever number of turns apart the two intervals are written:
    # one starts inside the other (measured counter-clockwise from the other's start).
    wa, wb = a[:, 5] - a[:, 4], b[:, 5] - b[:, 4]
    d = np.mod(b[:, 4] - a[:, 4], TWO_PI)
    t_ok = (d <= wa + tol) | (TWO_PI - d <= wb + tol) | (wa >= TWO_PI) | (wb >= TWO_PI)
    return ok & t_ok


@dataclass(frozen=True)
class _Registrations:
    """Boxes registered in the cells of a coarse ``(y, θ)`` grid, sorted by cell, then by ``x_lo``.

    ``box[r]`` lies in cell ``key[r]``; within a cell the boxes come in
    increasing ``x_lo`` (ties in index order); ``last[r]`` is the last position
    of the cell's run whose box may start before ``box[r]`` ends (its ``x``
    candidates). ``big`` are the boxes meeting too many cells to register.
    """

    box: np.ndarray
    key: np.ndarray
    last: np.ndarray
    big: np.ndarray


@dataclass(frozen=True)
class _Cells:
    """The cells of the coarse ``(y, θ)`` grid each box meets: rows ``iy0..iy1``, columns ``it0..it1``.

    ``nt`` heading cells make a turn when headings are periodic (``0`` otherwise);
    ``big`` marks the boxes meeting more than ``max_cells`` cells.
    """

    iy0: np.ndarray
    iy1: np.ndarray
    it0: np.ndarray
    it1: np.ndarray
    nt: int
    big: np.ndarray


#: Boxes whose widths set the grid's scale, at most (about).
_SCALE_SAMPLE = 16384


def _middle(a: np.ndarray) -> float:
    """The middle value of ``a`` (the upper median): the grid's scale needs no more, and
    ``np.median`` costs an import of ``numpy.ma`` (30 ms) on its first call."""
    k = len(a) // 2
    return float(np.partition(a, k)[k])


def _cells(boxes: np.ndarray, periodic: bool, tol: float, max_cells: int) -> _Cells:
    # The grid's scale from an evenly spaced sample of the boxes: a touching pair shares a cell
    # whatever the grid, so the scale moves the time only (a partition of every width took a
    # quarter of the components' time on 750,000 boxes).
    step = max(1, len(boxes) // _SCALE_SAMPLE)
    widths = boxes[::step, 1::2] - boxes[::step, 0::2]
    gy = max(4 * _middle(widths[:, 1]), 1e-9)
    gt = max(4 * _middle(widths[:, 2]), 1e-9)
    y0, t0 = float(boxes[:, 2].min()), float(boxes[:, 4].min())
    nt = 0
    if periodic:
        # A whole number of heading cells per turn, so that cell indices wrap with it.
        nt = max(int(np.ceil(TWO_PI / gt)), 1)
        gt = TWO_PI / nt
    iy0 = np.floor((boxes[:, 2] - tol - y0) / gy).astype(np.int64)
    iy1 = np.floor((boxes[:, 3] + tol - y0) / gy).astype(np.int64)
    it0 = np.floor((boxes[:, 4] - tol - t0) / gt).astype(np.int64)
    it1 = np.floor((boxes[:, 5] + tol - t0) / gt).astype(np.int64)
    if periodic:
        # Heading cells wrap: a box at the seam registers on both sides.
        it1 = np.minimum(it1, it0 + nt - 1)
    big = (iy1 - iy0 + 1) * (it1 - it0 + 1) > max_cells
    return _Cells(iy0, iy1, it0, it1, nt, big)


def _register(boxes: np.ndarray, periodic: bool, tol: float, max_cells: int) -> _Registrations:
    cells = _cells(boxes, periodic, tol, max_cells)
    iy0, iy1, it0, it1, nt = cells.iy0, cells.iy1, cells.it0, cells.it1, cells.nt
    ny = iy1 - iy0 + 1
    nth = it1 - it0 + 1
    ncell = ny * nth
    small = np.flatnonzero(~cells.big)
    # Registrations (box, cell) for the small boxes.
    reps = ncell[small]
    box = np.repeat(small, reps)
    local = np.arange(int(reps.sum())) - np.repeat(np.cumsum(reps) - reps, reps)
    cy = iy0[box] + local // nth[box]
    ct = it0[box] + local % nth[box]
    if periodic:
        ct = np.mod(ct, nt)
    ty_span = int(cy.max() - cy.min() + 1) if len(cy) else 1
    key = (ct - (ct.min() if len(ct) else 0)) * ty_span + (cy - (cy.min() if len(cy) else 0))
    xs_unique = _sorted_unique(boxes[:, 0])
    rank_lo = np.searchsorted(xs_unique, boxes[box, 0])
    rank_hi = np.searchsorted(xs_unique, boxes[box, 1] + tol, side="right") - 1
    span = len(xs_unique) + 1
    code = key * span + rank_lo
    order = np.argsort(code, kind="stable")
    code_sorted = code[order]
    last = np.searchsorted(code_sorted, (key * span + rank_hi)[order], side="right")
    return _Registrations(box[order], code_sorted // span, last, np.flatnonzero(cells.big))


def _pair_chunks(
    boxes: np.ndarray, periodic: bool, tol: float, max_cells: int
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Touching pairs, a few million at a time (repeats possible; see :func:`touching_pairs`)."""
    if len(boxes) < 2:
        return
    reg = _register(boxes, periodic, tol, max_cells)
    yield from _registered_pairs(boxes, reg, periodic, tol)
    yield from _big_pairs(boxes, reg.big, periodic, tol)


def _registered_pairs(
    boxes: np.ndarray, reg: _Registrations, periodic: bool, tol: float
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Touching pairs within the cells: each registration against the later ones of its x candidates."""
    starts = np.arange(len(reg.box)) + 1
    counts = np.maximum(reg.last - starts, 0)
    chunk = 2_000_000
    first = 0
    cum = np.cumsum(counts)
    while first < len(reg.box):
        base = cum[first - 1] if first else 0
        last = max(int(np.searchsorted(cum, base + chunk, side="right")), first + 1)
        c = counts[first:last]
        e = np.repeat(np.arange(first, last), c)
        offs = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        f = starts[e] + offs
        p, q = reg.box[e], reg.box[f]
        ok = (p != q) & _overlap(boxes[p], boxes[q], periodic, tol)
        yield p[ok], q[ok]
        first = last


def _big_pairs(
    boxes: np.ndarray, big: np.ndarray, periodic: bool, tol: float
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Touching pairs of the boxes too big to register, each compared with every box."""
    for g in big:
        ok = _overlap(np.broadcast_to(boxes[g], boxes.shape), boxes, periodic, tol)
        ok[g] = False
        partners = np.flatnonzero(ok)
        yield np.full(len(partners), g), partners


def touching_pairs(
    boxes: np.ndarray, periodic: bool, tol: float = 1e-12, max_cells: int = 4096
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(p, q)``, ``p < q``, of boxes that overlap or touch.

    Boxes are registered in the cells of a coarse grid over ``(y, θ)`` that they
    meet; within a cell, a sort-and-sweep on ``x`` lists candidates. The cost
    follows the number of neighbours, not the square of the number of boxes.

    Parameters
    ----------
    boxes
        ``(k, 6)`` boxes ``x_lo, x_hi, y_lo, y_hi, theta_lo, theta_hi``.
    periodic
        Whether heading wraps with period ``2π``.
    tol
        Gap still counted as touching (covers rounding of bisection midpoints).
    max_cells
        Boxes meeting more cells than this are compared with every box instead.

    Examples
    --------
    >>> b = np.array([[0, 1, 0, 1, 0, 1], [1, 2, 0, 1, 0, 1], [5, 6, 0, 1, 0, 1.0]])
    >>> p, q = touching_pairs(b, periodic=False)
    >>> list(zip(p.tolist(), q.tolist()))
    [(0, 1)]
    """
    k = len(boxes)
    empty = np.zeros(0, np.int64)
    chunks = list(_pair_chunks(boxes, periodic, tol, max_cells))
    if not chunks:
        return empty, empty
    p_all = np.concatenate([c[0] for c in chunks])
    q_all = np.concatenate([c[1] for c in chunks])
    lo, hi = np.minimum(p_all, q_all), np.maximum(p_all, q_all)
    pair = _sorted_unique(lo * k + hi)
    return pair // k, pair % k


def label_touching(
    boxes: np.ndarray, periodic: bool, tol: float = 1e-12, max_cells: int = 4096, jobs: int = 1
) -> np.ndarray:
    """Component label of each box, as ``label_components(k, *touching_pairs(boxes, periodic))``.

    The pairs are merged chunk by chunk and never held all at once: memory
    follows the number of boxes, not the number of touching pairs. ``jobs``:
    threads of the compiled sweep (the labels do not depend on it).

    Examples
    --------
    >>> b = np.array([[0, 1, 0, 1, 0, 1], [5, 6, 0, 1, 0, 1], [1, 2, 0, 1, 0, 1.0]])
    >>> label_touching(b, periodic=False).tolist()
    [0, 1, 0]
    """
    k = len(boxes)
    parent = np.arange(k, dtype=np.int64)
    if k < 2:
        return _labels(parent)
    compiled = compiled_function("localizer.ranges._components", "label")
    if compiled is not None:
        # The same cells and pairs as the numpy path, registered, swept and merged in compiled code.
        cells = _cells(boxes, periodic, tol, max_cells)
        small = np.flatnonzero(~cells.big)
        b = np.ascontiguousarray(boxes, dtype=np.float64)
        compiled(b, small, cells.iy0, cells.iy1, cells.it0, cells.it1, cells.nt, parent, periodic, tol, jobs)
        parent = _union(parent, np.zeros(0, np.int64), np.zeros(0, np.int64))
        big = np.flatnonzero(cells.big)
    else:
        reg = _register(boxes, periodic, tol, max_cells)
        for p, q in _registered_pairs(boxes, reg, periodic, tol):
            parent = _union(parent, p, q)
        big = reg.big
    for p, q in _big_pairs(boxes, big, periodic, tol):
        parent = _union(parent, p, q)
    return _labels(parent)


def _roots(parent: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The root of each of ``nodes`` (pointer jumping on those nodes only)."""
    r = parent[nodes]
    while True:
        up = parent[r]
        if np.array_equal(up, r):
            return r
        r = up


def _union(parent: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Merge the sets of the edges ``(p, q)`` into the forest ``parent``; return it compressed.

    Roots are the smallest node of their set. Once two nodes share a root they
    always will, so edges can be merged in any number of chunks, and an edge
    whose ends share a root is done.
    """
    while len(p):
        # Hook each edge's larger root onto the smaller; keep the edges not yet joined.
        rp, rq = _roots(parent, p), _roots(parent, q)
        lo, hi = np.minimum(rp, rq), np.maximum(rp, rq)
        open_ = lo != hi
        p, q, lo, hi = p[open_], q[open_], lo[open_], hi[open_]
        np.minimum.at(parent, hi, lo)
    while True:  # every node onto its root
        grand = parent[parent]
        if np.array_equal(grand, parent):
            return parent
        parent = grand


def _labels(parent: np.ndarray) -> np.ndarray:
    """Labels ``0, 1, ...`` from a forest where every node points at its root, the smallest node of
    its set: roots numbered in increasing order (as ``np.unique`` would, without its sort)."""
    is_root = parent == np.arange(len(parent))
    return (np.cumsum(is_root) - 1)[parent]


def label_components(k: int, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Component label per node ``0..k-1`` for the edges ``(p, q)``, numbered ``0, 1, ...``.

    Labels are ordered by the smallest node index in each component, so the
    result is deterministic.

    Examples
    --------
    >>> label_components(5, np.array([0, 3]), np.array([2, 4])).tolist()
    [0, 1, 0, 2, 2]
    """
    return _labels(_union(np.arange(k), p, q))
