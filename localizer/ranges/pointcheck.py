"""Exact consistency of readings at single poses (no intervals, no boxes).

Used after the paving, to explain each reading at a hypothesis's pose: which
facet answers it, and which readings are outliers there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.core.scan import Scan
from localizer.geometry.distfield import FacetGrid
from localizer.ranges import compiled, engine

#: Gaps (m) nearer each other than this explain a reading equally well (at a corner both facets
#: meet the beam at one point, and which gap is smaller is a matter of the pose's last bits, hence
#: of the machine): the lowest facet index among them is reported.
GAP_TIE = 1e-9


def sector_hits(
    facets: np.ndarray, scan: Scan, pose: np.ndarray, grid: FacetGrid | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Which facets meet each reading's crown sector at ``pose`` (sector model).

    The part of facet ``A + s (B − A)``, ``s ∈ [0, 1]``, inside the sector is
    the intersection of two half-planes (the cone edges, linear in ``s``) with
    the annulus ``ρ_lo ≤ |P − T| ≤ ρ_hi`` (quadratic in ``s``).

    Parameters
    ----------
    facets
        ``(m, 4)`` oriented facets.
    scan
        The readings; beams without a return match nothing.
    pose
        ``(3,)`` pose ``x, y, theta``, or ``(n, 3)``: one pose per reading.
    grid
        The facets bucketed (``grid.facets`` must be ``facets``): each reading
        then tests only the facets near its sector, not the whole map.

    Returns
    -------
    hit, gap
        ``(n, m)`` bool: facet ``j`` meets sector ``i`` from its reflecting side;
        ``(n, m)`` float: ``|d − ρ(s*)|`` at the facet point nearest the beam axis
        inside the sector (``inf`` where no hit), to rank candidate facets.

    Examples
    --------
    >>> from localizer.io.scanfile import Scan
    >>> s = Scan(np.array([1.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.1]), np.array([0.05]))
    >>> hit, gap = sector_hits(np.array([[1.0, -1, 1, 1], [1.0, 1, 1, -1]]), s, np.zeros(3))
    >>> hit.tolist()  # only the facet whose left side faces the sensor
    [[True, False]]
    """
    pairs = sector_pairs(facets, scan, pose, grid)
    hit = np.zeros((len(scan), len(facets)), dtype=bool)
    gap = np.full(hit.shape, np.inf)
    hit[pairs.reading, pairs.facet] = pairs.hit
    gap[pairs.reading, pairs.facet] = pairs.gap
    return hit, gap


@dataclass(frozen=True)
class SectorPairs:
    """The (reading, facet) pairs a point check tested, each at most once, and what it found.

    ``hit``: the facet meets the reading's crown sector from its reflecting side;
    ``gap``: as in :func:`sector_hits` (``inf`` where no hit). Pairs not listed
    are misses.
    """

    reading: np.ndarray
    facet: np.ndarray
    hit: np.ndarray
    gap: np.ndarray


def sector_pairs(
    facets: np.ndarray, scan: Scan, pose: np.ndarray, grid: FacetGrid | None = None, engine_name: str = "auto"
) -> SectorPairs:
    """:func:`sector_hits` as the pairs tested: memory follows the pairs, not readings × facets.

    ``engine_name`` (:func:`~localizer.ranges.engine.resolve_engine`'s) picks the grid's search: the
    kernel's or numpy's, the same pairs."""
    pose = np.asarray(pose, dtype=float)
    if pose.ndim == 1:
        x, y, th = (float(v) for v in pose)
    else:  # one pose per reading: many poses checked in one call
        x, y, th = pose[:, 0], pose[:, 1], pose[:, 2]
    c, s = np.cos(th), np.sin(th)
    mx, my = scan.mounts[:, 0], scan.mounts[:, 1]
    T = np.stack([x + c * mx - s * my, y + s * mx + c * my], axis=1)[:, None, :]  # (n, 1, 2)
    d = scan.ranges[:, None]
    delta = np.nan_to_num(scan.range_errors, nan=0.0)[:, None]
    lo_r, hi_r = np.maximum(d - delta, 0.0), d + delta
    if grid is None:
        rows, cols = _reaching_pairs(facets, T, lo_r, hi_r)
    else:
        rows, cols = _pairs_near(
            grid, T[:, 0, :], th + scan.angles, scan.half_widths, lo_r[:, 0], hi_r[:, 0], engine_name
        )
    finite = np.isfinite(d[rows, 0])
    rows, cols = rows[finite], cols[finite]
    A = facets[cols, :2] - T[rows, 0, :]
    D = facets[cols, 2:] - facets[cols, :2]
    side = A[:, 0] * D[:, 1] - A[:, 1] * D[:, 0] >= 0
    rows, cols, A, D = rows[side], cols[side], A[side], D[side]
    if len(rows) == 0:
        return SectorPairs(rows, cols, np.zeros(0, dtype=bool), np.zeros(0))
    qa = (D**2).sum(-1)
    qb = 2 * (A * D).sum(-1)
    qc = (A**2).sum(-1)
    phi, gam, d = (th + scan.angles)[rows], scan.half_widths[rows], scan.ranges[rows]
    lo_r, hi_r = lo_r[rows, 0], hi_r[rows, 0]
    s_lo = np.zeros(len(rows))
    s_hi = np.ones(len(rows))
    for edge, sign in ((phi - gam, 1.0), (phi + gam, -1.0)):
        # cross(e, P) * sign >= 0 with P = A + s D, linear in s: c0 + c1 s >= 0.
        ex, ey = np.cos(edge), np.sin(edge)
        c0 = sign * (ex * A[:, 1] - ey * A[:, 0])
        c1 = sign * (ex * D[:, 1] - ey * D[:, 0])
        s_lo, s_hi = _linear_ge(c0, c1, s_lo, s_hi)
    # Annulus: |A + s D|^2 = a s^2 + b s + c.
    out_lo, out_hi = _quadratic_le(qa, qb, qc - hi_r**2)
    s_lo, s_hi = np.maximum(s_lo, out_lo), np.minimum(s_hi, out_hi)
    in_lo, in_hi = _quadratic_le(qa, qb, qc - lo_r**2)  # inside the inner circle: excluded
    piece1 = (s_lo, np.minimum(s_hi, in_lo))
    piece2 = (np.maximum(s_lo, in_hi), s_hi)
    no_inner = in_lo > in_hi  # the facet line misses the inner disc
    ok1 = no_inner & (s_lo <= s_hi) | (piece1[0] <= piece1[1])
    ok2 = ~no_inner & (piece2[0] <= piece2[1])
    ok = ok1 | ok2
    # Rank: the sector point closest to the axis, then its range error.
    s_mid = np.clip(-(A * D).sum(-1) / np.maximum(qa, 1e-300), 0, 1)
    lo_all = np.where(no_inner, s_lo, np.where(piece1[0] <= piece1[1], piece1[0], piece2[0]))
    hi_all = np.where(no_inner, s_hi, np.where(piece2[0] <= piece2[1], piece2[1], piece1[1]))
    s_star = np.clip(s_mid, lo_all, hi_all)
    P = A + s_star[:, None] * D
    return SectorPairs(rows, cols, ok, np.where(ok, np.abs(np.sqrt((P**2).sum(-1)) - d), np.inf))


def _linear_ge(
    c0: np.ndarray, c1: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Restrict ``[lo, hi]`` to ``c0 + c1 s ≥ 0``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        root = -c0 / c1
    lo = np.where(c1 > 0, np.maximum(lo, root), lo)
    hi = np.where(c1 < 0, np.minimum(hi, root), hi)
    never = (c1 == 0) & (c0 < 0)
    return np.where(never, 1.0, lo), np.where(never, 0.0, hi)


def _reaching_pairs(
    facets: np.ndarray, T: np.ndarray, lo_r: np.ndarray, hi_r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(reading, facet) pairs whose facet comes within ``[lo_r, hi_r]`` of the sensor (a float prefilter)."""
    A = facets[None, :, :2] - T  # (n, m, 2)
    D = facets[None, :, 2:] - facets[None, :, :2]
    qa = (D**2).sum(-1)
    qb = 2 * (A * D).sum(-1)
    qc = (A**2).sum(-1)
    s_near = np.clip(-0.5 * qb / np.maximum(qa, 1e-300), 0.0, 1.0)
    near2 = qa * s_near**2 + qb * s_near + qc
    far2 = np.maximum(qc, qa + qb + qc)
    with np.errstate(invalid="ignore"):
        reach = (near2 <= hi_r**2 * (1 + 1e-9) + 1e-12) & (far2 >= lo_r**2 * (1 - 1e-9) - 1e-12)
    return np.nonzero(reach)


def _disc_radius(lo_r: np.ndarray, hi_r: np.ndarray, gam: np.ndarray) -> np.ndarray:
    """Radius of a disc about the sector's mid-range point that holds the sector (any pose).

    The sector lies within half its radial width plus its chord of that point (as sector.pair_discs).
    """
    mid = 0.5 * (lo_r + hi_r)
    return (0.5 * (hi_r - lo_r) + 2 * mid * np.sin(0.5 * np.minimum(gam, np.pi))) * (1 + 1e-9) + 1e-9


def pairs_per_pose(facets: np.ndarray, scan: Scan, grid: FacetGrid | None = None) -> int:
    """An upper bound on the pairs :func:`sector_pairs` builds per pose (it depends on no pose).

    Without ``grid`` every reading meets every facet; with it, a reading whose
    disc fits a grid cell meets at most the facets of 3 × 3 cells.
    """
    if grid is None:
        return len(scan) * len(facets)
    d = scan.ranges
    delta = np.nan_to_num(scan.range_errors, nan=0.0)
    finite = np.isfinite(d)
    lo_r, hi_r = np.maximum(d[finite] - delta[finite], 0.0), d[finite] + delta[finite]
    wide = int((_disc_radius(lo_r, hi_r, scan.half_widths[finite]) > grid.cell).sum())
    return wide * len(facets) + (int(finite.sum()) - wide) * grid.most_near()


def _pairs_near(
    grid: FacetGrid,
    T: np.ndarray,
    phi: np.ndarray,
    gam: np.ndarray,
    lo_r: np.ndarray,
    hi_r: np.ndarray,
    engine_name: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """(reading, facet) pairs whose facet meets the disc holding the reading's sector (all facets if wide)."""
    finite = np.isfinite(lo_r) & np.isfinite(hi_r)
    lo_r, hi_r = np.where(finite, lo_r, 0.0), np.where(finite, hi_r, 0.0)
    mid = 0.5 * (lo_r + hi_r)
    cx, cy = T[:, 0] + mid * np.cos(phi), T[:, 1] + mid * np.sin(phi)
    radius = np.where(finite, _disc_radius(lo_r, hi_r, gam), np.inf)
    small = np.flatnonzero(radius <= grid.cell)
    wide = np.flatnonzero(finite & (radius > grid.cell))
    # The kernel's search gives the same pairs in the same order (tests/unit/ranges/test_kernel.py).
    near = compiled.grid_near if engine.resolve_engine(engine_name) == "compiled" else FacetGrid.near
    q, f = near(grid, cx[small], cy[small], radius[small])
    m = len(grid.facets)
    rows = np.concatenate([small[q], np.repeat(wide, m)])
    cols = np.concatenate([f, np.tile(np.arange(m), len(wide))])
    return rows, cols


def _quadratic_le(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval of ``s`` with ``a s² + b s + c ≤ 0`` for ``a > 0`` (empty: lo > hi)."""
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sqrt(np.maximum(disc, 0.0))
        lo = (-b - r) / (2 * a)
        hi = (-b + r) / (2 * a)
    empty = disc < 0
    return np.where(empty, 1.0, lo), np.where(empty, 0.0, hi)


def explain(
    facets: np.ndarray, scan: Scan, pose: np.ndarray, grid: FacetGrid | None = None, engine_name: str = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    """For each reading, the facet that best explains it at ``pose`` (``-1``: none): the least gap
    (:func:`sector_hits`), the lowest index among gaps within :data:`GAP_TIE` of it.

    ``grid``, the facets bucketed, only speeds up the search (see :func:`sector_hits`).

    Returns
    -------
    facet, consistent
        ``(n,)`` facet index per reading and ``(n,)`` bool.
    """
    pairs = sector_pairs(facets, scan, pose, grid, engine_name)
    r, f, g = pairs.reading[pairs.hit], pairs.facet[pairs.hit], pairs.gap[pairs.hit]
    # Per reading the lowest facet index among the hits within GAP_TIE of the least gap.
    least = np.full(len(scan), np.inf)
    np.minimum.at(least, r, g)
    near = g <= least[r] + GAP_TIE
    none = np.iinfo(np.int64).max
    facet = np.full(len(scan), none, dtype=np.int64)
    np.minimum.at(facet, r[near], f[near])
    facet[facet == none] = -1
    return facet, facet >= 0
