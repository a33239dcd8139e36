"""Set inversion via interval analysis (SIVIA) with q-relaxed intersection.

``sivia(facets, scan, domain, options)`` brackets the set ``Q`` of poses
consistent with at least ``n − n_o`` readings between the inside boxes and
inside ∪ boundary (METHOD.md §1.5). This module is the loop and its stop rules
(the paver); one batch's tests are :mod:`localizer.ranges.evaluate`, the
batches themselves :mod:`localizer.ranges.batch`.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from localizer.core.angles import TWO_PI
from localizer.core.scan import Scan
from localizer.errors import InputError, OptionError
from localizer.geometry.distfield import DistanceField, FacetGrid
from localizer.ranges import cellgrid, compiled, engine
from localizer.ranges.batch import Batch, Beams, beam_table, bisect, root_batch, split_batch, split_cells
from localizer.ranges.budget import frontier_bytes
from localizer.ranges.evaluate import build_field, evaluate
from localizer.ranges.options import (
    Progress,
    SiviaOptions,
    batches_at_once,
    uses_cells,
    uses_field,
    uses_lazy,
)
from localizer.ranges.paving import Paving, SolveStats
from localizer.ranges.sector import FacetTable
from localizer.ranges.threads import Helper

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
    t0 = time.perf_counter()
    prob = _prepare(facets, scan, options or SiviaOptions())
    domain = np.asarray(domain, dtype=float)
    boxes0 = None if start_boxes is None else np.array(start_boxes, dtype=float).reshape(-1, 6)
    stack = [root_batch(domain, prob.beams, prob.m, boxes=boxes0, lazy=prob.lazy)]
    kept = _Kept()
    processed = pair_tests = max_depth = 0
    stop = "complete"
    opt = prob.options
    helper = Helper() if prob.run_shared is not None else None
    try:
        while stack:
            group = _take(stack, opt, prob.width, opt.max_boxes - processed)
            deadline = None if opt.time_limit is None else t0 + opt.time_limit
            steps = _evaluate(group, prob, helper, deadline)
            pushed: list[Batch] = []
            for g, (batch, step) in enumerate(zip(group, steps, strict=True)):
                if step is None:
                    # Not started: the time ran out during the group. Kept as boundary, as the stack is.
                    stop = "time_limit"
                    for rest_batch in [*group[g:], *stack, *pushed]:
                        kept.add(rest_batch.boxes, inside=False)
                    stack = []
                    break
                processed += len(batch.boxes)
                max_depth = max(max_depth, batch.depth)
                pair_tests += step.tested
                kept.add(step.inside, inside=True)
                kept.add(step.final, inside=False)
                elapsed = time.perf_counter() - t0
                children = step.children
                over_budget = children is not None and processed + len(children.boxes) > opt.max_boxes
                over_time = opt.time_limit is not None and elapsed > opt.time_limit
                if children is not None and (over_budget or over_time):
                    # Anytime stop: what is left to refine is kept as boundary, a valid outer approximation.
                    stop = "max_boxes" if over_budget else "time_limit"
                    kept.add(_parents(batch, step, prob), inside=False)
                    for later, rest in zip(group[g + 1 :], steps[g + 1 :], strict=True):
                        if rest is None:  # not started
                            kept.add(later.boxes, inside=False)
                            continue
                        # Evaluated with this group: their results stand, their children are not made.
                        processed += len(later.boxes)
                        pair_tests += rest.tested
                        kept.add(rest.inside, inside=True)
                        kept.add(rest.final, inside=False)
                        if rest.children is not None:
                            kept.add(_parents(later, rest, prob), inside=False)
                    for rest_batch in [*stack, *pushed]:
                        kept.add(rest_batch.boxes, inside=False)
                    stack = []
                    break
                if children is not None:
                    pushed.append(children)
                if progress is not None:
                    frontier = sum(len(b.boxes) for b in (*stack, *pushed))
                    progress(Progress(processed, frontier, kept.n_inside, kept.n_boundary, elapsed))
            # The first batch's children on top: the next group continues where it went deepest.
            stack.extend(reversed(pushed) if stop == "complete" else ())
    finally:
        if helper is not None:
            helper.close()
    stats = SolveStats(
        boxes_processed=processed,
        max_depth=max_depth,
        time_s=time.perf_counter() - t0,
        stop_reason=stop,
        pair_tests=pair_tests,
    )
    boxes, inside_mask = kept.arrays()
    return Paving(boxes=boxes, inside=inside_mask, domain=domain, periodic=is_full_turn(domain), stats=stats)


@dataclass(frozen=True)
class _Step:
    """One batch evaluated: its inside boxes, its final boundary boxes, the tests run, its children."""

    inside: np.ndarray
    final: np.ndarray
    tested: int
    children: Batch | None
    split: np.ndarray


def _take(stack: list[Batch], opt: SiviaOptions, width: int, room: int) -> list[Batch]:
    """Up to ``width`` batches off the stack, halving those over the batch limits, and holding
    together at most ``room`` boxes (at least one box): ``max_boxes`` is then passed by less than
    a batch, whatever the batches' size."""
    group: list[Batch] = []
    taken, limit = 0, max(room, 1)
    while stack and len(group) < width:
        batch = stack.pop()
        k, tests = len(batch.boxes), len(batch.triples)
        waiting = frontier_bytes(k, batch.echo.shape[1], tests)
        too_much = tests > opt.batch_triples or waiting > opt.frontier_bytes or taken + k > limit
        if k > opt.batch_boxes or (too_much and k > 1):
            stack.extend(split_batch(batch))
            continue
        if taken + k > limit:  # a box alone past the room the group has left: for the next group
            stack.append(batch)
            break
        group.append(batch)
        taken += k
    return group


def _evaluate(
    group: list[Batch], prob: _Problem, helper: Helper | None, deadline: float | None
) -> list[_Step | None]:
    """Each batch of the group evaluated and split; with a helper thread, the calling thread and the
    helper take the batches one at a time, each the next one left.

    A batch alone takes every thread of the compiled core; batches together share them. Past
    ``deadline`` no batch is started but the first: the ones evaluated are a first part of the
    group (a thread that takes a batch evaluates it), the rest are ``None``.
    """
    steps: list[_Step | None] = [None] * len(group)
    order = itertools.count()  # next() of a count is atomic under the GIL
    started = [False]
    shared = len(group) > 1 and helper is not None and prob.run_shared is not None
    run = prob.run_shared if shared else prob.run

    def work() -> None:
        while not (started[0] and deadline is not None and time.perf_counter() > deadline):
            k = next(order)
            started[0] = True
            if k >= len(group):
                return
            steps[k] = _step(group[k], prob, run)

    if shared:
        helper.submit(work)
        work()
        helper.result()
    else:
        work()
    return steps


def _step(batch: Batch, prob: _Problem, run: Callable[..., tuple[np.ndarray, np.ndarray, int]]) -> _Step:
    """Evaluate one batch, shrink its final boxes to their cells, and make the children of the rest."""
    opt = prob.options
    inside, undecided, tested = run(batch, prob.beams, prob.table, prob.n, opt.outliers, opt, prob.field)
    small = np.all((batch.boxes[:, 1::2] - batch.boxes[:, 0::2]) <= prob.scale, axis=1)
    final = undecided & small
    split = undecided & ~small
    if batch.cells is not None:
        # Undecided boxes shrink to the hull of their cells that may hold solutions.
        batch.boxes[final] = prob.hull(batch.boxes[final], batch.cells[final])
    children = _children(batch, split, prob) if split.any() else None
    return _Step(batch.boxes[inside], batch.boxes[final], tested, children, split)


def _parents(batch: Batch, step: _Step, prob: _Problem) -> np.ndarray:
    """The boxes a stop leaves unsplit: the hulls of their cells where cells are counted."""
    parents = batch.boxes[step.split]
    if batch.cells is not None:
        parents = prob.hull(parents, batch.cells[step.split])
    return parents


@dataclass(frozen=True)
class _Problem:
    """What every batch of one run is evaluated with: beams, facets, resolved options and engine."""

    beams: Beams
    table: FacetTable
    n: int
    m: int
    scale: np.ndarray
    lazy: bool
    field: tuple[DistanceField, FacetGrid] | None
    options: SiviaOptions
    run: Callable[..., tuple[np.ndarray, np.ndarray, int]]
    hull: Callable[[np.ndarray, np.ndarray], np.ndarray] = cellgrid.cells_hull
    split: Callable[..., Batch] = split_cells
    halve: Callable[..., Batch] = bisect
    # The compiled core's evaluation for batches evaluated together (their share of the
    # threads); None: one thread, or the numpy engine, evaluates batches one after another.
    run_shared: Callable[..., tuple[np.ndarray, np.ndarray, int]] | None = None
    width: int = batches_at_once("numpy")


def _prepare(facets: np.ndarray, scan: Scan, opt: SiviaOptions) -> _Problem:
    """Check the options against the scan and map, and resolve the size-dependent policies."""
    if opt.model not in ("sector", "cone"):
        raise OptionError(f"{opt.model!r} is not a model (sector or cone)", "model")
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
    opt = replace(opt, cells=uses_cells(opt, m))
    use_kernel = engine.resolve_engine(opt.engine) == "compiled"
    nearest = compiled.nearest_facet if use_kernel else None
    field = build_field(facets, opt.enum_radius, nearest) if uses_field(opt, m) else None
    scale = np.array([opt.eps, opt.eps, opt.eps_theta])
    lazy = uses_lazy(opt, m)
    if use_kernel:
        jobs = engine.resolve_jobs(opt.jobs)
        # Batches evaluated together share the threads between the calling thread and the helper.
        run, shared = compiled.evaluator(bt, table, jobs)
        hull, split, halve = compiled.cells_hull, compiled.split_cells, compiled.bisect
        width = batches_at_once("compiled")
        return _Problem(bt, table, n, m, scale, lazy, field, opt, run, hull, split, halve, shared, width)
    return _Problem(bt, table, n, m, scale, lazy, field, opt, evaluate)


def _children(batch: Batch, split: np.ndarray, prob: _Problem) -> Batch:
    """The children of the boxes selected by ``split``: halves that keep cells, or plain halves."""
    reset = None if prob.options.inherit else (prob.beams, prob.m, prob.lazy)
    if batch.cells is not None:
        return prob.split(batch, split, prob.scale, reset)
    return prob.halve(batch, split, prob.scale, reset)


class _Kept:
    """The boxes kept so far, inside or boundary, in the order they were decided."""

    def __init__(self) -> None:
        self.boxes: list[np.ndarray] = []
        self.inside: list[np.ndarray] = []
        self.n_inside = self.n_boundary = 0

    def add(self, boxes: np.ndarray, inside: bool) -> None:
        self.boxes.append(boxes)
        self.inside.append(np.full(len(boxes), inside, dtype=bool))
        if inside:
            self.n_inside += len(boxes)
        else:
            self.n_boundary += len(boxes)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.boxes:
            return np.zeros((0, 6)), np.zeros(0, bool)
        return np.concatenate(self.boxes), np.concatenate(self.inside)
