"""Set inversion via interval analysis (SIVIA) with q-relaxed intersection.

``sivia(facets, scan, domain, options)`` brackets the set ``Q`` of poses
consistent with at least ``n − n_o`` readings between the inside boxes and
inside ∪ boundary (METHOD.md §1.5). The frontier is processed in batches of
boxes as flat arrays; each box carries, per beam, whether it is already
proven consistent or inconsistent, and the facets not yet proven out
("candidates"), so a child only evaluates what its parent left open. Open
triples are contracted (headings, then positions), boxes are contracted to
where enough beams can hold, and a count over a grid of cells in each box
(``cellgrid``) drops the cells short of ``n − n_o`` beams and the candidates
that cannot reach a child.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from localizer import cellgrid
from localizer import interval as iv
from localizer.distfield import DistanceField, FacetGrid, point_segment_distance
from localizer.errors import InputError
from localizer.interval import Interval
from localizer.paving import Paving, SolveStats
from localizer.scans import Scan
from localizer.sector import (
    BeamTable,
    FacetTable,
    always,
    contract_theta,
    contract_xy,
    never_radius,
    pair_discs,
    ray_directions,
    triple_frame,
    witness_points,
)

# Per (box, beam) there are two decisions: the echo (some facet answers from the
# crown sector) and, in the cone model, the free inner sector (no facet nearer).
OPEN, YES, NO = 0, 1, -1
ECHO, BLOCK = 0, 1
FULL_TURN_HI = float(np.nextafter(2 * np.pi, np.inf))


@dataclass(frozen=True)
class SiviaOptions:
    """Precision, robustness and budgets of a run.

    Attributes
    ----------
    eps
        Precision in x and y (m): boxes narrower than this are not bisected.
    eps_theta
        Precision in heading (rad).
    outliers
        ``n_o``, the number of readings allowed to be wrong.
    model
        ``"sector"`` (an echo in the crown sector) or ``"cone"`` (the first echo:
        also no facet nearer than ``d − δ`` in the beam; readings with no return
        say that the beam is free up to the maximum range).
    range_max
        Maximum range for no-return readings in the cone model, where the scan
        does not give one; without either they constrain nothing.
    max_boxes
        Stop (with a valid, flagged outer approximation) after evaluating this many boxes.
    time_limit
        Stop after this many seconds, likewise; ``None`` for no limit.
    batch_boxes
        Boxes evaluated together; bounds memory with ``batch_triples``.
    batch_triples
        Beam × facet tests held at once.
    contract
        Shrink each triple's headings and positions to where its facet can
        answer, drop triples left with none, and shrink boxes in ``x, y, θ`` to
        where enough beams can hold before bisecting.
    inherit
        Children start from their parent's beam decisions and candidate facets
        (off: every child re-tests every beam against every facet).
    inside_test
        Try to prove boxes inside (off: an outer-only paving, every kept box boundary).
    distance_field
        Use the distance-field and disc bounds before the facet tests; ``None``
        decides by map size (on from 32 facets).
    lazy
        List a beam's candidate facets only once the disc holding its sector
        over the box has a radius below ``enum_radius`` (the facets in that
        disc); before, only the distance field decides it. ``None``: on from
        65 facets. Needs the distance field.
    enum_radius
        Disc radius (m) below which candidates are listed, in lazy mode.
    cells
        Count the beams that can hold in each cell of a 4 × 4 × 4 grid over
        each box, drop the cells short of ``n − n_o``, and split boxes into
        the halves that keep cells, each with the candidates that reach it
        (off: plain bisection). Needs ``contract``. ``None``: on from 65
        facets (on the shipped examples of 5–38 facets its count cost more
        than it saved: 0.8–0.9× the time).
    """

    eps: float = 0.02
    eps_theta: float = math.radians(1.0)
    outliers: int = 0
    model: str = "sector"
    range_max: float | None = None
    max_boxes: int = 5_000_000
    time_limit: float | None = None
    batch_boxes: int = 65536
    batch_triples: int = 4_000_000
    contract: bool = True
    inherit: bool = True
    inside_test: bool = True
    distance_field: bool | None = None
    lazy: bool | None = None
    enum_radius: float = 4.0
    cells: bool | None = None


@dataclass(frozen=True)
class Progress:
    """What a progress callback receives after each batch."""

    boxes_processed: int
    frontier: int
    inside: int
    boundary: int
    elapsed_s: float


@dataclass
class _Batch:
    boxes: np.ndarray  # (N, 6)
    echo: np.ndarray  # (N, n) int8: OPEN, YES, NO
    block: np.ndarray  # (N, n) int8: OPEN, YES (blocked), NO (free)
    tb: np.ndarray  # triples: box, beam, facet, kind (ECHO or BLOCK)
    ti: np.ndarray
    tj: np.ndarray
    tk: np.ndarray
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
class _Beams:
    """The beams the solver uses, with the radius bound of each one's free inner sector."""

    table: BeamTable
    used: np.ndarray  # indices into the scan
    needs_echo: np.ndarray  # False for no-return readings (cone model)
    free_hi: np.ndarray  # inner sector [0, free_hi] must be free (cone model); 0 = no constraint


def full_domain(
    bounds: tuple[float, float, float, float], theta: tuple[float, float] | None = None
) -> np.ndarray:
    """The search box ``(6,)`` from x/y bounds and a heading range (full turn by default)."""
    t0, t1 = (0.0, FULL_TURN_HI) if theta is None else theta
    return np.array([bounds[0], bounds[1], bounds[2], bounds[3], t0, t1], dtype=float)


def is_full_turn(domain: np.ndarray) -> bool:
    """Whether the domain's heading range covers a whole turn."""
    return bool(domain[5] - domain[4] >= 2 * np.pi)


def _beam_table(scan: Scan, model: str, range_max: float | None) -> _Beams:
    has_return = scan.has_return
    rmax = scan.range_max if scan.range_max is not None else range_max
    if model == "cone" and rmax is not None:
        used = np.flatnonzero(has_return | np.isinf(scan.ranges))
    else:
        used = np.flatnonzero(has_return)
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
    return _Beams(table, used, echo, free)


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
        raise InputError(f"{opt.model!r} is not a model (sector or cone)", "--model")
    start = time.perf_counter()
    bt = _beam_table(scan, opt.model, opt.range_max)
    n = len(bt.used)
    if n == 0:
        raise InputError("no reading with a return: nothing to localize with")
    if opt.outliers >= n:
        raise InputError(f"--outliers {opt.outliers} leaves no reading to trust ({n} readings)")
    table = FacetTable.from_facets(facets)
    m = len(facets)
    if m == 0:
        raise InputError("map has no facets")
    domain = np.asarray(domain, dtype=float)
    scale = np.array([opt.eps, opt.eps, opt.eps_theta])
    n_o = opt.outliers
    use_field = opt.distance_field if opt.distance_field is not None else m >= 32
    lazy = use_field and (opt.lazy if opt.lazy is not None else m > 64)
    opt = replace(opt, cells=opt.cells if opt.cells is not None else m > 64)
    field = _build_field(facets, opt.enum_radius) if use_field else None
    boxes0 = None if start_boxes is None else np.array(start_boxes, dtype=float).reshape(-1, 6)
    root = _root_batch(domain, bt, m, boxes=boxes0, lazy=lazy)
    stack = [root]
    kept_boxes: list[np.ndarray] = []
    kept_inside: list[np.ndarray] = []
    processed = pair_tests = max_depth = 0
    n_inside = n_boundary = 0
    stop = "complete"
    while stack:
        batch = stack.pop()
        if len(batch.boxes) > opt.batch_boxes or (len(batch.tb) > opt.batch_triples and len(batch.boxes) > 1):
            stack.extend(_split_batch(batch))
            continue
        processed += len(batch.boxes)
        max_depth = max(max_depth, batch.depth)
        inside, undecided, tested = _evaluate(batch, bt, table, n, n_o, opt, field)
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
                children = _split_cells(batch, split, scale, reset)
            else:
                children = _bisect(batch, split, scale, reset)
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


def _root_batch(
    domain: np.ndarray, bt: _Beams, m: int, boxes: np.ndarray | None = None, lazy: bool = False
) -> _Batch:
    """A batch whose boxes test every beam against every facet (or list none, lazily)."""
    boxes = domain[None, :].copy() if boxes is None else boxes
    k = len(boxes)
    echo = np.where(bt.needs_echo, OPEN, YES).astype(np.int8)
    block = np.where(bt.free_hi > 0, OPEN, NO).astype(np.int8)
    if lazy:
        none = np.zeros(0, dtype=np.int64)
        return _Batch(
            boxes=boxes,
            echo=np.tile(echo, (k, 1)),
            block=np.tile(block, (k, 1)),
            tb=none,
            ti=none,
            tj=none,
            tk=none.astype(np.int8),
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
    return _Batch(
        boxes=boxes,
        echo=np.tile(echo, (k, 1)),
        block=np.tile(block, (k, 1)),
        tb=np.repeat(np.arange(k, dtype=np.int64), per_box),
        ti=np.tile(np.repeat(pi, m), k),
        tj=np.tile(np.arange(m, dtype=np.int64), len(pi) * k),
        tk=np.tile(np.repeat(pk, m), k),
        depth=0,
        echo_listed=np.ones((k, len(echo)), dtype=bool),
        block_listed=np.ones((k, len(echo)), dtype=bool),
    )


# The last field built, by (facets, enum_radius): a tracker solves scan after scan on one map.
_FIELD_CACHE: dict[tuple[bytes, float], tuple[DistanceField, FacetGrid]] = {}


def _build_field(facets: np.ndarray, enum_radius: float) -> tuple[DistanceField, FacetGrid]:
    f = np.ascontiguousarray(facets, dtype=float)
    key = (f.tobytes(), float(enum_radius))
    if key not in _FIELD_CACHE:
        _FIELD_CACHE.clear()
        _FIELD_CACHE[key] = _make_field(f, enum_radius)
    return _FIELD_CACHE[key]


def _make_field(f: np.ndarray, enum_radius: float) -> tuple[DistanceField, FacetGrid]:
    extent = float(max(np.ptp(f[:, 0::2]), np.ptp(f[:, 1::2]), 1e-3))
    step = min(max(extent / 300.0, 0.05), 0.5)
    grid = FacetGrid.build(f, max(enum_radius, 10 * step))
    return DistanceField.build(grid, step), grid


def _disc_prune(batch: _Batch, bt: _Beams, field: tuple[DistanceField, FacetGrid]) -> None:
    """Decide pairs, list candidates and drop triples by the disc holding each beam's sector over its box.

    No facet within the echo disc: no echo. No facet within the inner-sector
    disc: the beam is free. A facet farther from the disc's centre than its
    radius is no candidate; an unlisted pair whose disc is small enough gets
    the facets in its disc as candidates. Float tests with a generous slack.
    """
    dist_field, grid = field
    facets = grid.facets
    boxes, echo, block, beams = batch.boxes, batch.echo, batch.block, bt.table
    discs = {}
    new_b, new_i, new_j, new_k = [], [], [], []
    for kind, decision, listed, lo, hi in (
        (ECHO, echo, batch.echo_listed, beams.rho_lo, beams.rho_hi),
        (BLOCK, block, batch.block_listed, np.zeros_like(bt.free_hi), bt.free_hi),
    ):
        pb, pi = np.nonzero(decision == OPEN)
        if len(pb) == 0:
            continue
        cx, cy, r = pair_discs(boxes, beams, pb, pi, lo[pi], hi[pi])
        clear = dist_field.lower_bound(cx, cy) > r
        decision[pb[clear], pi[clear]] = NO
        where = np.full(decision.shape, -1, dtype=np.int64)
        where[pb, pi] = np.arange(len(pb))
        discs[kind] = (where, cx, cy, r)
        if listed is not None:
            todo = np.flatnonzero(~clear & ~listed[pb, pi] & (r <= grid.cell))
            if len(todo):
                q, f = grid.near(cx[todo], cy[todo], r[todo])
                listed[pb[todo], pi[todo]] = True
                new_b.append(pb[todo][q])
                new_i.append(pi[todo][q])
                new_j.append(f)
                new_k.append(np.full(len(q), kind, dtype=np.int8))
    b, i, j, k = batch.tb, batch.ti, batch.tj, batch.tk
    keep = np.zeros(len(b), dtype=bool)
    for kind, (where, cx, cy, r) in discs.items():
        sel = np.flatnonzero(k == kind)
        pos = where[b[sel], i[sel]]
        ok = pos >= 0
        sel, pos = sel[ok], pos[ok]
        d = point_segment_distance(cx[pos], cy[pos], facets[j[sel]])
        keep[sel[d <= r[pos] * (1 + 1e-12) + 1e-9]] = True
    decided = np.where(k == ECHO, echo[b, i] != OPEN, block[b, i] != OPEN)
    keep &= ~decided
    batch.tb = np.concatenate([b[keep], *new_b])
    batch.ti = np.concatenate([i[keep], *new_i])
    batch.tj = np.concatenate([j[keep], *new_j])
    batch.tk = np.concatenate([k[keep], *new_k]).astype(np.int8)


def _evaluate(
    batch: _Batch,
    bt: _Beams,
    table: FacetTable,
    n: int,
    n_o: int,
    opt: SiviaOptions,
    field: tuple[DistanceField, FacetGrid] | None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Update the batch's decisions and candidates.

    Returns the inside and undecided masks, and the number of beam × facet tests run.
    """
    batch.cells = batch.tm = None
    if field is not None:
        _disc_prune(batch, bt, field)
    boxes, echo, block = batch.boxes, batch.echo, batch.block
    beams = bt.table
    b, i, j, k = batch.tb, batch.ti, batch.tj, batch.tk
    # Boxes already refuted by enough beams spend nothing on facet tests.
    live = (_inconsistent_count(echo, block) <= n_o)[b]
    b, i, j, k = b[live], i[live], j[live], k[live]
    tested = len(b)
    if len(b):
        frame = triple_frame(boxes, beams, table, b, i, j)
        is_block = k == BLOCK
        rho = Interval(
            np.where(is_block, 0.0, beams.rho_lo[i]), np.where(is_block, bt.free_hi[i], beams.rho_hi[i])
        )
        out, rho_c = never_radius(frame, rho, table.length[j], two_sided=is_block)
        keep = ~out
        b, i, j, k = b[keep], i[keep], j[keep], k[keep]
        frame, rho, rho_c = _select(frame, keep), rho[keep], rho_c[keep]
    # No candidate facet left: no echo is possible / the inner sector is free.
    for kind, decision, listed in ((ECHO, echo, batch.echo_listed), (BLOCK, block, batch.block_listed)):
        _refute_without_candidates(decision, listed, b[k == kind], i[k == kind])
    outside = _inconsistent_count(echo, block) > n_o
    if len(b):
        live = ~outside[b]
        b, i, j, k, rho, rho_c = b[live], i[live], j[live], k[live], rho[live], rho_c[live]
        frame = _select(frame, live)
        if opt.inside_test:
            # The bearing of any witness varies at least as much as the heading: a box
            # wider in heading than the beam cannot be proven, so do not try.
            provable = (boxes[b, 5] - boxes[b, 4]) < 2 * beams.gamma[i]
            if provable.any():
                pb, pi, pj, pk = b[provable], i[provable], j[provable], k[provable]
                prho = rho[provable]
                two = pk == BLOCK
                # A blocking witness must lie strictly nearer than the free radius.
                prho = Interval(np.where(two, 2e-9, prho.lo), prho.hi)
                wit = witness_points(boxes, beams, table, pb, pi, pj, prho)
                proven = always(_select(frame, provable), beams, table, pi, pj, prho, wit, two_sided=two)
                echo[pb[proven & ~two], pi[proven & ~two]] = YES
                block[pb[proven & two], pi[proven & two]] = YES
                outside |= _inconsistent_count(echo, block) > n_o
        still = np.where(k == ECHO, echo[b, i] == OPEN, block[b, i] == OPEN) & ~outside[b]
        if opt.contract:
            sel = still & (k == ECHO)
            sub = _select(frame, sel)
            # Headings first: the ray directions they leave also narrow the positions.
            rays = ray_directions(sub, table, j[sel], rho_c[sel])
            ct = contract_theta(sub, beams, table, i[sel], j[sel], rho_c[sel], rays=rays)
            ok = rays.lo <= rays.hi
            rays = Interval(np.where(ok, rays.lo, sub.psi.lo), np.where(ok, rays.hi, sub.psi.hi))
            cos_r, sin_r = iv.cos_sin(rays)
            sub = replace(sub, psi=rays, sin_psi=sin_r, cos_psi=cos_r)
            cx, cy = contract_xy(sub, beams, table, i[sel], j[sel], rho_c[sel])
            # A triple with no feasible pose left in its box is no candidate any more.
            impossible = (cx.lo > cx.hi) | (cy.lo > cy.hi) | (ct.lo > ct.hi)
            if impossible.any():
                still[np.flatnonzero(sel)[impossible]] = False
                left = still & (k == ECHO)
                _refute_without_candidates(echo, batch.echo_listed, b[left], i[left])
                outside |= _inconsistent_count(echo, block) > n_o
            outside |= _q_relaxed_contract(
                boxes, echo, block, batch.echo_listed, b[sel], i[sel], (cx, cy, ct), n - n_o
            )
            if opt.cells:
                masks = cellgrid.triple_cells(boxes, b[sel], (cx, cy, ct))
                full = _holds_anywhere(echo, block, batch.echo_listed)
                cells = cellgrid.surviving_cells(len(boxes), n, b[sel], i[sel], masks, full, n - n_o)
                outside |= cells == 0
                batch.cells = cells
                tm = np.full(len(b), cellgrid.ALL, dtype=np.uint64)
                tm[sel] = masks
            still &= ~outside[b]
        b, i, j, k = b[still], i[still], j[still], k[still]
        if batch.cells is not None:
            batch.tm = tm[still]
    batch.tb, batch.ti, batch.tj, batch.tk = b, i, j, k
    consistent = ((echo == YES) & (block == NO)).sum(axis=1)
    inside = ~outside & (consistent >= n - n_o)
    return inside, ~outside & ~inside, tested


def _refute_without_candidates(
    decision: np.ndarray, listed: np.ndarray, b: np.ndarray, i: np.ndarray
) -> None:
    """Set to NO the open, listed pairs that have no triple ``(b, i)`` left; in place."""
    has = np.zeros(decision.shape, dtype=bool)
    has[b, i] = True
    decision[(decision == OPEN) & listed & ~has] = NO


def _holds_anywhere(echo: np.ndarray, block: np.ndarray, echo_listed: np.ndarray) -> np.ndarray:
    """Pairs that may hold anywhere in their box, as far as is known.

    A beam whose echo is proven holds anywhere in the box unless it is blocked.
    So does one whose candidates are not listed yet: nothing is known of it.
    """
    return ((echo == YES) | ((echo == OPEN) & ~echo_listed)) & (block != YES)


def _inconsistent_count(echo: np.ndarray, block: np.ndarray) -> np.ndarray:
    return ((echo == NO) | (block == YES)).sum(axis=1)


def _q_relaxed_contract(
    boxes: np.ndarray,
    echo: np.ndarray,
    block: np.ndarray,
    echo_listed: np.ndarray,
    b: np.ndarray,
    i: np.ndarray,
    enclosures: tuple[Interval, ...],
    q: int,
) -> np.ndarray:
    """Shrink each box to where at least ``q`` beams can hold; in place.

    ``enclosures`` are the per-triple enclosures of ``x``, ``y`` (and ``θ``).

    Per beam the enclosure is the hull over its candidate facets (the box itself
    for a beam already proven consistent, nothing for one proven inconsistent).
    A point can satisfy ``q`` beams only if ``q`` enclosures reach it, so the new
    lower bound is the ``q``-th smallest lower bound, the upper the ``q``-th largest.

    Returns
    -------
    emptied
        ``(N,)`` bool: boxes contracted to nothing.
    """
    N, n = echo.shape
    emptied = np.zeros(N, dtype=bool)
    full = _holds_anywhere(echo, block, echo_listed)
    for dim, c in enumerate(enclosures):
        lo = np.full((N, n), np.inf)
        hi = np.full((N, n), -np.inf)
        np.minimum.at(lo, (b, i), c.lo)
        np.maximum.at(hi, (b, i), c.hi)
        lo = np.where(full, boxes[:, [2 * dim]], lo)
        hi = np.where(full, boxes[:, [2 * dim + 1]], hi)
        q_lo = np.partition(lo, q - 1, axis=1)[:, q - 1]
        q_hi = -np.partition(-hi, q - 1, axis=1)[:, q - 1]
        new_lo = np.maximum(boxes[:, 2 * dim], q_lo)
        new_hi = np.minimum(boxes[:, 2 * dim + 1], q_hi)
        emptied |= new_lo > new_hi
        ok = ~emptied
        boxes[ok, 2 * dim] = new_lo[ok]
        boxes[ok, 2 * dim + 1] = new_hi[ok]
    return emptied


def _select(frame: object, mask: np.ndarray) -> object:
    from dataclasses import fields, replace

    return replace(frame, **{f.name: getattr(frame, f.name)[mask] for f in fields(frame)})  # type: ignore[arg-type]


def _split_batch(batch: _Batch) -> list[_Batch]:
    """Halve a batch by boxes (to bound memory); triples follow their boxes."""
    half = len(batch.boxes) // 2
    parts = []
    for lo, hi in ((half, len(batch.boxes)), (0, half)):
        sel = (batch.tb >= lo) & (batch.tb < hi)
        parts.append(
            _Batch(
                boxes=batch.boxes[lo:hi],
                echo=batch.echo[lo:hi],
                block=batch.block[lo:hi],
                tb=batch.tb[sel] - lo,
                ti=batch.ti[sel],
                tj=batch.tj[sel],
                tk=batch.tk[sel],
                depth=batch.depth,
                echo_listed=batch.echo_listed[lo:hi],
                block_listed=batch.block_listed[lo:hi],
            )
        )
    return parts


def _split_cells(
    batch: _Batch, split: np.ndarray, scale: np.ndarray, reset: tuple[_Beams, int, bool] | None = None
) -> _Batch:
    """Children of the boxes selected by ``split``: the halves that keep cells (cellgrid).

    Each box is halved in its widest dimension (relative to the precision), as
    by :func:`_bisect`; each half that keeps cells becomes the hull of them and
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
        child = _root_batch(children[0], reset[0], reset[1], boxes=children, lazy=reset[2])
        child.depth = batch.depth + 1
        return child
    # child_of[box, octant]: the child's index in the new batch, or -1.
    child_of = np.full((len(batch.boxes), 8), -1, dtype=np.int64)
    child_of[rows[parent], octant] = np.arange(len(parent))
    tm = batch.tm if batch.tm is not None else np.full(len(batch.tb), cellgrid.ALL, dtype=np.uint64)
    tb, ti, tj, tk = [], [], [], []
    for o in np.unique(octant):  # only the halves that occur (two octants per split dimension)
        c = child_of[batch.tb, o]
        ok = c >= 0
        ok[ok] = (tm[ok] & cells[c[ok]]) != 0
        tb.append(c[ok])
        ti.append(batch.ti[ok])
        tj.append(batch.tj[ok])
        tk.append(batch.tk[ok])
    src = rows[parent]
    return _Batch(
        boxes=children,
        echo=batch.echo[src],
        block=batch.block[src],
        tb=np.concatenate(tb),
        ti=np.concatenate(ti),
        tj=np.concatenate(tj),
        tk=np.concatenate(tk).astype(np.int8),
        depth=batch.depth + 1,
        echo_listed=batch.echo_listed[src],
        block_listed=batch.block_listed[src],
    )


def _bisect(
    batch: _Batch, split: np.ndarray, scale: np.ndarray, reset: tuple[_Beams, int, bool] | None = None
) -> _Batch:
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
        child = _root_batch(children[0], reset[0], reset[1], boxes=children, lazy=reset[2])
        child.depth = batch.depth + 1
        return child
    new_index = np.full(len(batch.boxes), -1, dtype=np.int64)
    new_index[split] = np.arange(len(parents))
    keep = split[batch.tb]
    nb = new_index[batch.tb[keep]]
    return _Batch(
        boxes=children,
        echo=np.repeat(batch.echo[split], 2, axis=0),
        block=np.repeat(batch.block[split], 2, axis=0),
        tb=np.stack([2 * nb, 2 * nb + 1], axis=1).ravel(),
        ti=np.repeat(batch.ti[keep], 2),
        tj=np.repeat(batch.tj[keep], 2),
        tk=np.repeat(batch.tk[keep], 2),
        depth=batch.depth + 1,
        echo_listed=np.repeat(batch.echo_listed[split], 2, axis=0),
        block_listed=np.repeat(batch.block_listed[split], 2, axis=0),
    )
