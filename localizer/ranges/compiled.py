"""The compiled engine: :func:`localizer.ranges.evaluate.evaluate` with its per-triple work in C.

The kernel (``localizer.ranges._kernel``) evaluates, per open (box, beam,
facet, kind) triple, in one pass: the sensor frame, the ``never`` test with
its radii, the ``always`` test with its witnesses (where the box is narrow
enough in heading to be provable), and the heading and position contractions
(echo triples); then, after the boxes are contracted, each triple's cell
mask. Each triple's results depend on that triple alone, so they are computed
for every triple left by ``never`` and used exactly where the numpy engine
uses them: the decisions are the numpy engine's, step by step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from localizer.core.scan import Scan
from localizer.geometry.distfield import DistanceField, FacetGrid
from localizer.ranges.batch import Batch, Beams, Triples, root_batch
from localizer.ranges.batch import bisect as batch_bisect
from localizer.ranges.engine import KERNEL
from localizer.ranges.evaluate import holds_anywhere
from localizer.ranges.options import SiviaOptions
from localizer.ranges.sector import BeamTable, FacetTable

Field = tuple[DistanceField, FacetGrid]
Evaluate = Callable[
    [Batch, Beams, FacetTable, int, int, SiviaOptions, "Field | None"], tuple[np.ndarray, np.ndarray, int]
]


@dataclass(frozen=True)
class Tables:
    """The beam and facet tables as the kernel reads them: one row each, float64."""

    beams: np.ndarray  # (n, 7): mount_r, mount_phi, alpha, gamma, rho_lo, rho_hi, free_hi
    facets: np.ndarray  # (m, 12): ax, ay, bx, by, length, angle, cos lo/hi, sin lo/hi, cos, sin

    @staticmethod
    def pack(beams: BeamTable, free_hi: np.ndarray, facets: FacetTable) -> Tables:
        """Pack the solver's tables."""
        b = np.stack(
            [beams.mount_r, beams.mount_phi, beams.alpha, beams.gamma, beams.rho_lo, beams.rho_hi, free_hi],
            axis=1,
        )
        cs = [facets.cos.lo, facets.cos.hi, facets.sin.lo, facets.sin.hi]
        # The witnesses' rotation: libm's cos and sin (math's), the values the kernel's own calls gave.
        angles = facets.angle.tolist()
        point = [list(map(math.cos, angles)), list(map(math.sin, angles))]
        f = np.column_stack([facets.a, facets.b, facets.length, facets.angle, *cs, *point])
        return Tables(np.ascontiguousarray(b, dtype=float), np.ascontiguousarray(f, dtype=float))


def triple_tests(
    boxes: np.ndarray,
    triples: Triples,
    tables: Tables,
    inside_test: bool = True,
    contract: bool = True,
    jobs: int = 1,
    detail: bool = False,
) -> tuple[np.ndarray, ...]:
    """Run the kernel over triples.

    Returns
    -------
    out, proven, enclosures[, detail]
        Per triple: ``never`` holds; ``always`` holds (only tried where the box is
        provable and ``never`` fails); the contracted ``x, y, θ`` enclosures
        ``(K, 6)`` of echo triples (empty elsewhere); with ``detail``, the frame,
        radii and ray directions ``(K, 20)`` (lo, hi of ``u, v, ψ, sin ψ, cos ψ, θ,
        tx, ty, ρ_c, rays``).
    """
    return KERNEL.evaluate(
        np.ascontiguousarray(boxes, dtype=float),
        np.asarray(triples.box, dtype=np.int64),
        np.asarray(triples.beam, dtype=np.int64),
        np.asarray(triples.facet, dtype=np.int64),
        np.asarray(triples.kind, dtype=np.int8),
        tables.beams,
        tables.facets,
        inside_test=inside_test,
        contract=contract,
        jobs=jobs,
        detail=detail,
    )


def evaluator(bt: Beams, table: FacetTable, jobs: int) -> tuple[Evaluate, Evaluate | None]:
    """Drop-ins for :func:`~localizer.ranges.evaluate.evaluate` on the kernel: with ``jobs`` threads,
    and for batches evaluated two at a time with half of them each (``None`` for one thread); the
    tables packed once for both."""
    tables = Tables.pack(bt.table, bt.free_hi, table)

    def with_threads(threads: int) -> Evaluate:
        def run(batch, bt, table, n, n_o, opt, field):
            return evaluate_compiled(batch, bt, n, n_o, opt, field, tables, threads)

        return run

    return with_threads(jobs), (with_threads(max(1, jobs // 2)) if jobs > 1 else None)


def evaluate_compiled(
    batch: Batch,
    bt: Beams,
    n: int,
    n_o: int,
    opt: SiviaOptions,
    field: Field | None,
    tables: Tables,
    jobs: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The numpy engine's evaluation in one kernel call after the disc pruning; the same decisions.

    The kernel filters the live triples, runs ``never``, the refutations without
    candidates, ``always``, the contractions, the q-relaxed contraction and the
    cell counts, updates ``boxes``, ``echo`` and ``block`` in place and returns the
    surviving triples with their cell masks.
    """
    batch.cells = batch.tm = None
    if field is not None:
        disc_prune(batch, bt, field, tables, jobs)
    if n != batch.echo.shape[1]:
        raise ValueError(f"{n} beams, but the batch's decisions have {batch.echo.shape[1]}")
    b, i, j, k, tm, cells, inside, undecided, tested = KERNEL.evaluate_batch(
        batch.boxes,
        batch.echo,
        batch.block,
        batch.echo_listed,
        batch.block_listed,
        batch.triples.box,
        batch.triples.beam,
        batch.triples.facet,
        batch.triples.kind,
        tables.beams,
        tables.facets,
        n_o,
        inside_test=opt.inside_test,
        contract=opt.contract,
        cells=opt.cells,
        jobs=jobs,
    )
    batch.triples = Triples(b, i, j, k)
    batch.cells, batch.tm = cells, tm
    return inside, undecided, tested


def q_relaxed_contract(
    boxes: np.ndarray,
    echo: np.ndarray,
    block: np.ndarray,
    echo_listed: np.ndarray,
    b: np.ndarray,
    i: np.ndarray,
    enc: np.ndarray,
    q: int,
) -> np.ndarray:
    """:func:`~localizer.ranges.evaluate.q_relaxed_contract` in the kernel (hulls and order statistics)."""
    full = holds_anywhere(echo, block, echo_listed)
    return KERNEL.q_relaxed(boxes, full, b, i, np.ascontiguousarray(enc), q)


def disc_prune(batch: Batch, bt: Beams, field: Field, tables: Tables | None = None, jobs: int = 0) -> None:
    """:func:`~localizer.ranges.evaluate.disc_prune` in one kernel call: the same decisions and triples.

    ``jobs``: threads (0: as the last call left them).
    """
    dist_field, grid = field
    if tables is None:
        tables = Tables.pack(bt.table, bt.free_hi, FacetTable.from_facets(grid.facets))
    t = batch.triples
    b, i, j, k = KERNEL.disc_prune(
        batch.boxes,
        batch.echo,
        batch.block,
        batch.echo_listed,
        batch.block_listed,
        t.box,
        t.beam,
        t.facet,
        t.kind,
        tables.beams,
        dist_field.x0,
        dist_field.y0,
        dist_field.step,
        np.ascontiguousarray(dist_field.dist, dtype=float),
        *_grid_args(grid),
        jobs=jobs,
    )
    batch.triples = Triples(b, i, j, k)


def grid_near(
    grid: FacetGrid, cx: np.ndarray, cy: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`~localizer.geometry.distfield.FacetGrid.near` in the kernel: the same pairs, same order."""
    return KERNEL.grid_near(
        np.ascontiguousarray(cx, dtype=float),
        np.ascontiguousarray(cy, dtype=float),
        np.ascontiguousarray(radius, dtype=float),
        *_grid_args(grid),
    )


def explain_poses(
    facets: np.ndarray, scan: Scan, poses: np.ndarray, grid: FacetGrid | None, tie: float, jobs: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~localizer.ranges.pointbatch.explain_poses` in the kernel, every pose at once on ``jobs``
    threads: the same facets and verdicts (``tie``: :data:`~localizer.ranges.pointcheck.GAP_TIE`)."""
    return KERNEL.explain_poses(
        np.ascontiguousarray(facets, dtype=float),
        np.ascontiguousarray(scan.mounts, dtype=float),
        np.ascontiguousarray(scan.angles, dtype=float),
        np.ascontiguousarray(scan.half_widths, dtype=float),
        np.ascontiguousarray(scan.ranges, dtype=float),
        np.ascontiguousarray(scan.range_errors, dtype=float),
        np.ascontiguousarray(poses, dtype=float).reshape(-1, 3),
        tie,
        None if grid is None else _grid_args(grid),
        jobs,
    )


def nearest_facet(grid: FacetGrid, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """:func:`~localizer.geometry.distfield.nearest_facet_distance` in the kernel, on every core:
    the same distances."""
    px, py = np.ascontiguousarray(px, dtype=float), np.ascontiguousarray(py, dtype=float)
    return KERNEL.nearest_facet(px, py, *_grid_args(grid), grid.cell)


def _grid_args(grid: FacetGrid) -> tuple:
    """A facet grid as the kernel reads it: origin, cell, size, CSR start and items, facets."""
    return (
        grid.x0,
        grid.y0,
        grid.cell,
        grid.nx,
        grid.ny,
        np.asarray(grid.start, dtype=np.int64),
        np.asarray(grid.items, dtype=np.int64),
        np.ascontiguousarray(grid.facets, dtype=float),
    )


def cells_hull(frames: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """:func:`~localizer.ranges.cellgrid.cells_hull` in the kernel (the same bounds)."""
    return KERNEL.cells_hull(np.ascontiguousarray(frames, dtype=float), np.asarray(cells, dtype=np.uint64))


def bisect(
    batch: Batch, split: np.ndarray, scale: np.ndarray, reset: tuple[Beams, int, bool] | None = None
) -> Batch:
    """:func:`~localizer.ranges.batch.bisect` with the children and their triples made in one kernel
    call: the same batch."""
    if reset is not None:
        return batch_bisect(batch, split, scale, reset)
    rows = np.flatnonzero(split)
    t = batch.triples
    children, ti, tc = KERNEL.bisect(batch.boxes, rows, tuple(float(v) for v in scale), t.box)
    return _children(batch, children, np.repeat(rows, 2), ti, tc)


def split_cells(
    batch: Batch, split: np.ndarray, scale: np.ndarray, reset: tuple[Beams, int, bool] | None = None
) -> Batch:
    """:func:`~localizer.ranges.batch.split_cells` in one kernel call: the same children and triples."""
    t = batch.triples
    children, src, ti, tc = KERNEL.split_cells(
        batch.boxes,
        np.asarray(batch.cells, dtype=np.uint64),
        np.flatnonzero(split),
        tuple(float(v) for v in scale),
        t.box,
        batch.tm,
    )
    if reset is not None:
        child = root_batch(children[0], reset[0], reset[1], boxes=children, lazy=reset[2])
        child.depth = batch.depth + 1
        return child
    return _children(batch, children, src, ti, tc)


def _children(batch: Batch, children: np.ndarray, src: np.ndarray, ti: np.ndarray, tc: np.ndarray) -> Batch:
    """The batch of ``children``: child ``c`` has the decisions of box ``src[c]``, triple ``q`` is
    the parent's triple ``ti[q]`` on child ``tc[q]`` (rows taken in the kernel, the GIL released)."""
    t = batch.triples
    echo, block, echo_listed, block_listed = KERNEL.take_rows(
        (batch.echo, batch.block, batch.echo_listed, batch.block_listed), src
    )
    beam, facet, kind = KERNEL.take_rows((t.beam, t.facet, t.kind), ti)
    return Batch(
        boxes=children,
        echo=echo,
        block=block,
        triples=Triples(tc, beam, facet, kind),
        depth=batch.depth + 1,
        echo_listed=echo_listed,
        block_listed=block_listed,
    )
