"""What the solver carries through its loop: batches of boxes, their decisions and open triples.

A batch holds boxes as flat arrays; per (box, beam) whether the beam is already
proven consistent or inconsistent there; and the open (box, beam, facet, kind)
triples still to test. Children inherit all three from their parent, so a
child only evaluates what its parent left open.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.core.scan import Scan
from localizer.ranges import cellgrid
from localizer.ranges.sector import BeamTable

# Per (box, beam) there are two decisions: the echo (some facet answers from the
# crown sector) and, in the cone model, the free inner sector (no facet nearer).
OPEN, YES, NO = 0, 1, -1
ECHO, BLOCK = 0, 1


@dataclass
class Triples:
    """Open tests of a batch: box ``box`` × beam ``beam`` × facet ``facet``, of ``kind`` ECHO or BLOCK.

    Examples
    --------
    >>> t = Triples(np.array([0, 1]), np.array([2, 3]), np.array([4, 5]), np.array([ECHO, BLOCK], np.int8))
    >>> t.take(np.array([False, True])).facet.tolist(), len(t)
    ([5], 2)
    """

    box: np.ndarray
    beam: np.ndarray
    facet: np.ndarray
    kind: np.ndarray

    def __len__(self) -> int:
        return len(self.box)

    def columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(box, beam, facet, kind)``."""
        return self.box, self.beam, self.facet, self.kind

    def take(self, rows: np.ndarray) -> Triples:
        """The triples selected by a mask or an index array."""
        return Triples(self.box[rows], self.beam[rows], self.facet[rows], self.kind[rows])


@dataclass
class Batch:
    """Boxes evaluated together, with their decisions and open triples."""

    boxes: np.ndarray  # (N, 6)
    echo: np.ndarray  # (N, n) int8: OPEN, YES, NO
    block: np.ndarray  # (N, n) int8: OPEN, YES (blocked), NO (free)
    triples: Triples
    depth: int
    # Per (box, beam): whether the candidate facets of the echo / of the inner
    # sector are listed as triples. Unlisted pairs wait for a small enough disc.
    echo_listed: np.ndarray | None = None
    block_listed: np.ndarray | None = None
    # After an evaluation with the cell grid: per box the cells still holding
    # solutions, per triple the cells it reaches (cellgrid).
    cells: np.ndarray | None = None
    tm: np.ndarray | None = None


@dataclass(frozen=True)
class Beams:
    """The beams the solver uses, with the radius bound of each one's free inner sector."""

    table: BeamTable
    used: np.ndarray  # indices into the scan
    needs_echo: np.ndarray  # False for no-return readings (cone model)
    free_hi: np.ndarray  # inner sector [0, free_hi] must be free (cone model); 0 = no constraint


def used_mask(scan: Scan, model: str, range_max: float | None) -> np.ndarray:
    """The readings a run uses: those with a return, and in the cone model also the
    no-return ones when a maximum range says how far the beam was free."""
    rmax = scan.range_max if scan.range_max is not None else range_max
    if model == "cone" and rmax is not None:
        return scan.has_return | np.isinf(scan.ranges)
    return scan.has_return


def beam_table(scan: Scan, model: str, range_max: float | None) -> Beams:
    used = np.flatnonzero(used_mask(scan, model, range_max))
    rmax = scan.range_max if scan.range_max is not None else range_max
    d = scan.ranges[used]
    delta = np.where(np.isfinite(d), scan.range_errors[used], 0.0)
    echo = np.isfinite(d)
    d_fin = np.where(echo, d, 0.0)
    table = BeamTable.from_arrays(
        scan.mounts[used],
        scan.angles[used],
        scan.half_widths[used],
        np.nextafter(d_fin - delta, -np.inf),
        np.nextafter(d_fin + delta, np.inf),
    )
    if model == "cone":
        # Free up to d − δ (a nearer facet would have answered), or up to the maximum range.
        free = np.where(echo, np.maximum(d_fin - delta, 0.0), rmax if rmax is not None else 0.0)
    else:
        free = np.zeros(len(used))
    return Beams(table, used, echo, free)


def root_batch(
    domain: np.ndarray, bt: Beams, m: int, boxes: np.ndarray | None = None, lazy: bool = False
) -> Batch:
    """A batch whose boxes test every beam against every facet (or list none, lazily)."""
    boxes = domain[None, :].copy() if boxes is None else boxes
    k = len(boxes)
    echo = np.where(bt.needs_echo, OPEN, YES).astype(np.int8)
    block = np.where(bt.free_hi > 0, OPEN, NO).astype(np.int8)
    if lazy:
        none = np.zeros(0, dtype=np.int64)
        return Batch(
            boxes=boxes,
            echo=np.tile(echo, (k, 1)),
            block=np.tile(block, (k, 1)),
            triples=Triples(none, none, none, none.astype(np.int8)),
            depth=0,
            echo_listed=np.zeros((k, len(echo)), dtype=bool),
            block_listed=np.zeros((k, len(echo)), dtype=bool),
        )
    kinds_per_beam = [(i, ECHO) for i in np.flatnonzero(echo == OPEN)] + [
        (i, BLOCK) for i in np.flatnonzero(block == OPEN)
    ]
    pi = np.array([p[0] for p in kinds_per_beam], dtype=np.int64)
    pk = np.array([p[1] for p in kinds_per_beam], dtype=np.int8)
    per_box = len(pi) * m
    return Batch(
        boxes=boxes,
        echo=np.tile(echo, (k, 1)),
        block=np.tile(block, (k, 1)),
        triples=Triples(
            np.repeat(np.arange(k, dtype=np.int64), per_box),
            np.tile(np.repeat(pi, m), k),
            np.tile(np.arange(m, dtype=np.int64), len(pi) * k),
            np.tile(np.repeat(pk, m), k),
        ),
        depth=0,
        echo_listed=np.ones((k, len(echo)), dtype=bool),
        block_listed=np.ones((k, len(echo)), dtype=bool),
    )


def split_batch(batch: Batch) -> list[Batch]:
    """Halve a batch by boxes (to bound memory); triples follow their boxes."""
    half = len(batch.boxes) // 2
    parts = []
    for lo, hi in ((half, len(batch.boxes)), (0, half)):
        sel = (batch.triples.box >= lo) & (batch.triples.box < hi)
        parts.append(
            Batch(
                boxes=batch.boxes[lo:hi],
                echo=batch.echo[lo:hi],
                block=batch.block[lo:hi],
                triples=Triples(
                    batch.triples.box[sel] - lo,
                    batch.triples.beam[sel],
                    batch.triples.facet[sel],
                    batch.triples.kind[sel],
                ),
                depth=batch.depth,
                echo_listed=batch.echo_listed[lo:hi],
                block_listed=batch.block_listed[lo:hi],
            )
        )
    return parts


def split_cells(
    batch: Batch, split: np.ndarray, scale: np.ndarray, reset: tuple[Beams, int, bool] | None = None
) -> Batch:
    """Children of the boxes selected by ``split``: the halves that keep cells (cellgrid).

    Each box is halved in its widest dimension (relative to the precision), as
    by :func:`bisect`; each half that keeps cells becomes the hull of them and
    inherits its parent's decisions and the triples that reach its cells. With
    ``reset``, children inherit nothing.
    """
    rows = np.flatnonzero(split)
    frames = batch.boxes[rows]
    # Halving every wide dimension at once (up to eight children) evaluated 1.8×
    # more boxes on real scans than halving the widest one, as bisection does.
    widths = (frames[:, 1::2] - frames[:, 0::2]) / scale
    splittable = np.zeros(widths.shape, dtype=bool)
    splittable[np.arange(len(widths)), np.argmax(widths, axis=1)] = True
    parent, octant, cells = cellgrid.halves(frames, batch.cells[rows], splittable)
    children = cellgrid.cells_hull(frames[parent], cells)
    if reset is not None:
        child = root_batch(children[0], reset[0], reset[1], boxes=children, lazy=reset[2])
        child.depth = batch.depth + 1
        return child
    # child_of[box, octant]: the child's index in the new batch, or -1.
    child_of = np.full((len(batch.boxes), 8), -1, dtype=np.int64)
    child_of[rows[parent], octant] = np.arange(len(parent))
    tm = batch.tm if batch.tm is not None else np.full(len(batch.triples), cellgrid.ALL, dtype=np.uint64)
    # Each triple on its box's lower half, then on its upper half (the octant of the split
    # dimension): a pair of siblings' triples side by side, so that the kernel meets the same
    # beam directions twice in a row (it keeps their sines and cosines).
    upper = np.zeros(len(batch.boxes), dtype=np.int64)
    upper[rows] = 1 << np.argmax(splittable, axis=1)
    tbox = batch.triples.box
    # (a box not split has -1 in every octant, so both of its columns are -1)
    halves = np.stack([child_of[tbox, 0], child_of[tbox, upper[tbox]]], axis=1)
    which, half = np.nonzero(halves >= 0)  # row by row: each triple's lower half, then its upper
    child = halves[which, half]
    reach = (tm[which] & cells[child]) != 0
    which, child = which[reach], child[reach]
    src = rows[parent]
    return Batch(
        boxes=children,
        echo=batch.echo[src],
        block=batch.block[src],
        triples=Triples(
            child,
            batch.triples.beam[which],
            batch.triples.facet[which],
            batch.triples.kind[which].astype(np.int8),
        ),
        depth=batch.depth + 1,
        echo_listed=batch.echo_listed[src],
        block_listed=batch.block_listed[src],
    )


def bisect(
    batch: Batch, split: np.ndarray, scale: np.ndarray, reset: tuple[Beams, int, bool] | None = None
) -> Batch:
    """Children of the boxes selected by ``split``, inheriting decisions and candidates.

    With ``reset`` (the beams and the number of facets), children inherit nothing.
    """
    parents = batch.boxes[split]
    widths = (parents[:, 1::2] - parents[:, 0::2]) / scale
    dim = np.argmax(widths, axis=1)
    rows = np.arange(len(parents))
    lo, hi = parents[rows, 2 * dim], parents[rows, 2 * dim + 1]
    mid = 0.5 * (lo + hi)
    left, right = parents.copy(), parents.copy()
    left[rows, 2 * dim + 1] = mid
    right[rows, 2 * dim] = mid
    children = np.empty((2 * len(parents), 6))
    children[0::2], children[1::2] = left, right
    if reset is not None:
        child = root_batch(children[0], reset[0], reset[1], boxes=children, lazy=reset[2])
        child.depth = batch.depth + 1
        return child
    new_index = np.full(len(batch.boxes), -1, dtype=np.int64)
    new_index[split] = np.arange(len(parents))
    keep = split[batch.triples.box]
    nb = new_index[batch.triples.box[keep]]
    return Batch(
        boxes=children,
        echo=np.repeat(batch.echo[split], 2, axis=0),
        block=np.repeat(batch.block[split], 2, axis=0),
        triples=Triples(
            np.stack([2 * nb, 2 * nb + 1], axis=1).ravel(),
            np.repeat(batch.triples.beam[keep], 2),
            np.repeat(batch.triples.facet[keep], 2),
            np.repeat(batch.triples.kind[keep], 2),
        ),
        depth=batch.depth + 1,
        echo_listed=np.repeat(batch.echo_listed[split], 2, axis=0),
        block_listed=np.repeat(batch.block_listed[split], 2, axis=0),
    )
