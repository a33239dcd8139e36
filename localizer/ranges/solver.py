"""Set inversion via interval analysis (SIVIA) with q-relaxed intersection.

``sivia(facets, scan, domain, options)`` brackets the set ``Q`` of poses
consistent with at least ``n − n_o`` readings between the inside boxes and
inside ∪ boundary (METHOD.md §1.5). This module is the loop and its stop rules
(the paver); one batch's tests are :mod:`localizer.ranges.evaluate`, the
batches themselves :mod:`localizer.ranges.batch`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from localizer.core.angles import TWO_PI
from localizer.core.scan import Scan
from localizer.errors import InputError, OptionError
from localizer.ranges import cellgrid, compiled, engine
from localizer.ranges.batch import beam_table, bisect, root_batch, split_batch, split_cells
from localizer.ranges.evaluate import build_field, evaluate
from localizer.ranges.options import Progress, SiviaOptions, uses_cells, uses_field, uses_lazy
from localizer.ranges.paving import Paving, SolveStats
from localizer.ranges.sector import FacetTable

#: Upper end of a full turn of headings, one ulp past 2π so that 2π itself is inside.
FULL_TURN_HI = float(np.nextafter(2 * np.pi, np.inf))


def full_domain(
    bounds: tuple[float, float, float, float], theta: tuple[float, float] | None = None
) -> np.ndarray:
    """The search box ``(6,)`` from x/y bounds and a heading range (full turn by default)."""
    t0, t1 = (0.0, FULL_TURN_HI) if theta is None else theta
    return np.array([bounds[0], bounds[1], bounds[2], bounds[3], t0, t1], dtype=float)


def is_full_turn(domain: np.ndarray) -> bool:
    """Whether the domain's heading range covers a whole turn."""
    return bool(domain[5] - domain[4] >= TWO_PI)


def sivia(
    facets: np.ndarray,
    scan: Scan,
    domain: np.ndarray,
    options: SiviaOptions | None = None,
    progress: Callable[[Progress], None] | None = None,
    start_boxes: np.ndarray | None = None,
) -> Paving:
    """Pave the poses consistent with ``scan`` in the map ``facets`` (sector model).

    Parameters
    ----------
    facets
        ``(m, 4)`` oriented facets.
    scan
        The readings; beams without a return carry no constraint here.
    domain
        ``(6,)`` search box ``x_lo, x_hi, y_lo, y_hi, theta_lo, theta_hi``.
    options
        Precision, ``n_o`` and budgets.
    progress
        Called after each batch (for progress reports).

    start_boxes
        ``(k, 6)`` boxes to start from instead of ``domain`` (a tracker's
        predicted cells): the paving then brackets ``Q ∩ ⋃ start_boxes``. ``domain``
        still fixes the heading convention of the result.

    Returns
    -------
    Paving
        ``inside ⊆ Q ⊆ inside ∪ boundary``; ``stats.stop_reason`` says whether it is complete.

    Raises
    ------
    InputError
        If the options are invalid for this scan.
    """
    opt = options or SiviaOptions()
    if opt.model not in ("sector", "cone"):
        raise OptionError(f"{opt.model!r} is not a model (sector or cone)", "model")
    start = time.perf_counter()
    bt = beam_table(scan, opt.model, opt.range_max)
    n = len(bt.used)
    if n == 0:
        raise InputError("no reading with a return: nothing to localize with")
    if opt.outliers >= n:
        raise OptionError(f"{opt.outliers} leaves no reading to trust ({n} readings)", "outliers")
    table = FacetTable.from_facets(facets)
    m = len(facets)
    if m == 0:
        raise InputError("map has no facets")
    domain = np.asarray(domain, dtype=float)
    scale = np.array([opt.eps, opt.eps, opt.eps_theta])
    n_o = opt.outliers
    use_field = uses_field(opt, m)
    lazy = uses_lazy(opt, m)
    opt = replace(opt, cells=uses_cells(opt, m))
    field = build_field(facets, opt.enum_radius) if use_field else None
    boxes0 = None if start_boxes is None else np.array(start_boxes, dtype=float).reshape(-1, 6)
    run = evaluate
    if engine.resolve_engine(opt.engine) == "compiled":
        run = compiled.evaluator(bt, table, engine.resolve_jobs(opt.jobs))
    root = root_batch(domain, bt, m, boxes=boxes0, lazy=lazy)
    stack = [root]
    kept_boxes: list[np.ndarray] = []
    kept_inside: list[np.ndarray] = []
    processed = pair_tests = max_depth = 0
    n_inside = n_boundary = 0
    stop = "complete"
    while stack:
        batch = stack.pop()
        if len(batch.boxes) > opt.batch_boxes or (
            len(batch.triples) > opt.batch_triples and len(batch.boxes) > 1
        ):
            stack.extend(split_batch(batch))
            continue
        processed += len(batch.boxes)
        max_depth = max(max_depth, batch.depth)
        inside, undecided, tested = run(batch, bt, table, n, n_o, opt, field)
        pair_tests += tested
        small = np.all((batch.boxes[:, 1::2] - batch.boxes[:, 0::2]) <= scale, axis=1)
        final = undecided & small
        split = undecided & ~small
        if batch.cells is not None:
            # Undecided boxes shrink to the hull of their cells that may hold solutions.
            batch.boxes[final] = cellgrid.cells_hull(batch.boxes[final], batch.cells[final])
        kept_boxes += [batch.boxes[inside], batch.boxes[final]]
        kept_inside += [np.ones(int(inside.sum()), bool), np.zeros(int(final.sum()), bool)]
        n_inside += int(inside.sum())
        n_boundary += int(final.sum())
        elapsed = time.perf_counter() - start
        n_split = int(split.sum())
        children = None
        if n_split:
            reset = None if opt.inherit else (bt, m, lazy)
            if batch.cells is not None:
                children = split_cells(batch, split, scale, reset)
            else:
                children = bisect(batch, split, scale, reset)
        over_budget = children is not None and processed + len(children.boxes) > opt.max_boxes
        over_time = opt.time_limit is not None and elapsed > opt.time_limit
        if n_split and (over_budget or over_time):
            stop = "max_boxes" if over_budget else "time_limit"
            parents = batch.boxes[split]
            if batch.cells is not None:
                parents = cellgrid.cells_hull(parents, batch.cells[split])
            kept_boxes.append(parents)
            kept_inside.append(np.zeros(n_split, bool))
            for rest in stack:
                kept_boxes.append(rest.boxes)
                kept_inside.append(np.zeros(len(rest.boxes), bool))
            stack.clear()
            break
        if children is not None:
            stack.append(children)
        if progress is not None:
            frontier = sum(len(b.boxes) for b in stack)
            progress(Progress(processed, frontier, n_inside, n_boundary, elapsed))
    boxes = np.concatenate(kept_boxes) if kept_boxes else np.zeros((0, 6))
    inside_mask = np.concatenate(kept_inside) if kept_inside else np.zeros(0, bool)
    stats = SolveStats(
        boxes_processed=processed,
        max_depth=max_depth,
        time_s=time.perf_counter() - start,
        stop_reason=stop,
        pair_tests=pair_tests,
    )
    return Paving(boxes=boxes, inside=inside_mask, domain=domain, periodic=is_full_turn(domain), stats=stats)
