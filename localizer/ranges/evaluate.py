"""One batch's evaluation: the guaranteed tests and contractions of every open triple.

For each (box, beam) the echo decision (and, in the cone model, the free
inner sector) becomes YES, NO or stays OPEN; a box is outside once more than
``n_o`` beams are NO, inside once ``n − n_o`` are YES (METHOD.md §1.5). Open
triples are contracted (headings, then positions), boxes to where enough beams
can hold, and the cell grid drops the cells short of ``n − n_o`` beams.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from localizer.geometry import interval as iv
from localizer.geometry.distfield import DistanceField, FacetGrid, Nearest, point_segment_distance
from localizer.geometry.interval import Interval
from localizer.ranges import cellgrid
from localizer.ranges.batch import BLOCK, ECHO, NO, OPEN, YES, Batch, Beams, Triples
from localizer.ranges.options import SiviaOptions, field_step
from localizer.ranges.sector import (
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

# The last field built, by (facets, enum_radius): a tracker solves scan after scan on one map.
_FIELD_CACHE: dict[tuple[bytes, float], tuple[DistanceField, FacetGrid]] = {}


def build_field(
    facets: np.ndarray, enum_radius: float, nearest: Nearest | None = None
) -> tuple[DistanceField, FacetGrid]:
    """The distance field and facet grid of ``facets`` (the last one built is kept).

    ``nearest``: see :meth:`DistanceField.build`; every choice gives the same field.
    """
    f = np.ascontiguousarray(facets, dtype=float)
    key = (f.tobytes(), float(enum_radius))
    if key not in _FIELD_CACHE:
        _FIELD_CACHE.clear()
        _FIELD_CACHE[key] = _make_field(f, enum_radius, nearest)
    return _FIELD_CACHE[key]


def _make_field(
    f: np.ndarray, enum_radius: float, nearest: Nearest | None
) -> tuple[DistanceField, FacetGrid]:
    step = field_step(f)
    grid = FacetGrid.build(f, max(enum_radius, 10 * step))
    return DistanceField.build(grid, step, nearest), grid


def facets_within(
    cx: np.ndarray, cy: np.ndarray, r: np.ndarray, facets: np.ndarray, disc: np.ndarray, facet: np.ndarray
) -> np.ndarray:
    """Whether facet ``facet[k]`` may meet disc ``disc[k]`` (``-1``: no disc: no); a float test with slack."""
    ok = disc >= 0
    out = np.zeros(len(disc), dtype=bool)
    d = point_segment_distance(cx[disc[ok]], cy[disc[ok]], facets[facet[ok]])
    out[np.flatnonzero(ok)] = d <= r[disc[ok]] * (1 + 1e-12) + 1e-9
    return out


def disc_prune(
    batch: Batch,
    bt: Beams,
    field: tuple[DistanceField, FacetGrid],
) -> None:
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
    b, i, j, k = batch.triples.columns()
    keep = np.zeros(len(b), dtype=bool)
    for kind, (where, cx, cy, r) in discs.items():
        sel = np.flatnonzero(k == kind)
        keep[sel] = facets_within(cx, cy, r, facets, where[b[sel], i[sel]], j[sel])
    decided = np.where(k == ECHO, echo[b, i] != OPEN, block[b, i] != OPEN)
    keep &= ~decided
    batch.triples = Triples(
        np.concatenate([b[keep], *new_b]),
        np.concatenate([i[keep], *new_i]),
        np.concatenate([j[keep], *new_j]),
        np.concatenate([k[keep], *new_k]).astype(np.int8),
    )


def evaluate(
    batch: Batch,
    bt: Beams,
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
        disc_prune(batch, bt, field)
    boxes, echo, block = batch.boxes, batch.echo, batch.block
    beams = bt.table
    b, i, j, k = batch.triples.columns()
    # Boxes already refuted by enough beams spend nothing on facet tests.
    live = (inconsistent_count(echo, block) <= n_o)[b]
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
        frame, rho, rho_c = frame.take(keep), rho[keep], rho_c[keep]
    # No candidate facet left: no echo is possible / the inner sector is free.
    for kind, decision, listed in ((ECHO, echo, batch.echo_listed), (BLOCK, block, batch.block_listed)):
        refute_without_candidates(decision, listed, b[k == kind], i[k == kind])
    outside = inconsistent_count(echo, block) > n_o
    if len(b):
        live = ~outside[b]
        b, i, j, k, rho, rho_c = b[live], i[live], j[live], k[live], rho[live], rho_c[live]
        frame = frame.take(live)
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
                proven = always(frame.take(provable), beams, table, pi, pj, prho, wit, two_sided=two)
                echo[pb[proven & ~two], pi[proven & ~two]] = YES
                block[pb[proven & two], pi[proven & two]] = YES
                outside |= inconsistent_count(echo, block) > n_o
        still = np.where(k == ECHO, echo[b, i] == OPEN, block[b, i] == OPEN) & ~outside[b]
        if opt.contract:
            sel = still & (k == ECHO)
            sub = frame.take(sel)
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
                refute_without_candidates(echo, batch.echo_listed, b[left], i[left])
                outside |= inconsistent_count(echo, block) > n_o
            outside |= q_relaxed_contract(
                boxes, echo, block, batch.echo_listed, b[sel], i[sel], (cx, cy, ct), n - n_o
            )
            if opt.cells:
                masks = cellgrid.triple_cells(boxes, b[sel], (cx, cy, ct))
                full = holds_anywhere(echo, block, batch.echo_listed)
                cells = cellgrid.surviving_cells(len(boxes), n, b[sel], i[sel], masks, full, n - n_o)
                outside |= cells == 0
                batch.cells = cells
                tm = np.full(len(b), cellgrid.ALL, dtype=np.uint64)
                tm[sel] = masks
            still &= ~outside[b]
        b, i, j, k = b[still], i[still], j[still], k[still]
        if batch.cells is not None:
            batch.tm = tm[still]
    batch.triples = Triples(b, i, j, k)
    consistent = ((echo == YES) & (block == NO)).sum(axis=1)
    inside = ~outside & (consistent >= n - n_o)
    return inside, ~outside & ~inside, tested


def refute_without_candidates(decision: np.ndarray, listed: np.ndarray, b: np.ndarray, i: np.ndarray) -> None:
    """Set to NO the open, listed pairs that have no triple ``(b, i)`` left; in place."""
    has = np.zeros(decision.shape, dtype=bool)
    has[b, i] = True
    decision[(decision == OPEN) & listed & ~has] = NO


def holds_anywhere(echo: np.ndarray, block: np.ndarray, echo_listed: np.ndarray) -> np.ndarray:
    """Pairs that may hold anywhere in their box, as far as is known.

    A beam whose echo is proven holds anywhere in the box unless it is blocked.
    So does one whose candidates are not listed yet: nothing is known of it.
    """
    return ((echo == YES) | ((echo == OPEN) & ~echo_listed)) & (block != YES)


def inconsistent_count(echo: np.ndarray, block: np.ndarray) -> np.ndarray:
    return ((echo == NO) | (block == YES)).sum(axis=1)


def q_relaxed_contract(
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
    full = holds_anywhere(echo, block, echo_listed)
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
