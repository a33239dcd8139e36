"""Which facets reflect towards free space: a check of the map's orientation.

A facet reflects on the left of ``A → B`` (METHOD.md §1.1). Seen from a point
just in front of a facet, the map around is free space when the rays cast from
there meet other facets from their reflecting side; a ray that meets a facet
from behind has started inside an obstacle, and a ray that meets nothing has
started outside the map. A facet whose every probe ray does one or the other
faces no free space: no sensor in the map can see it, and a scan simulated
against it cannot be explained.
"""

from __future__ import annotations

import numpy as np

#: Probe rays per facet, spread over its front half-plane (angles from the left normal).
_PROBES = np.radians([0.0, -60.0, 60.0, -30.0, 30.0])
#: How far in front of the facet's midpoint the probes start, as a share of its length.
_STEP = 1e-4
#: Maps with more facets are not checked (the check is quadratic in the facets).
MAX_CHECKED_FACETS = 4000


def _first_hits(facets: np.ndarray, origins: np.ndarray, dirs: np.ndarray, skip: np.ndarray):
    """Per ray: the first facet met (``-1`` for none) and whether the ray origin is on its reflecting side."""
    a, ab = facets[None, :, :2], facets[None, :, 2:] - facets[None, :, :2]
    ao = a - origins[:, None, :]
    ex, ey = np.cos(dirs)[:, None], np.sin(dirs)[:, None]
    denom = ex * ab[..., 1] - ey * ab[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao[..., 0] * ab[..., 1] - ao[..., 1] * ab[..., 0]) / denom
        s = (ao[..., 0] * ey - ao[..., 1] * ex) / denom
    hit = (np.abs(denom) > 1e-15) & (t > 0) & (s >= 0) & (s <= 1)
    hit[np.arange(len(origins)), skip] = False
    t = np.where(hit, t, np.inf)
    idx = np.argmin(t, axis=1)
    met = np.isfinite(t[np.arange(len(origins)), idx])
    # det(A − T, B − T) ≥ 0: the origin T on the facet's left, its reflecting side.
    front = (
        ao[np.arange(len(origins)), idx, 0] * ab[0, idx, 1]
        - ao[np.arange(len(origins)), idx, 1] * ab[0, idx, 0]
    ) >= 0
    return np.where(met, idx, -1), front


def facing_no_free_space(facets: np.ndarray) -> np.ndarray:
    """``(m,)`` bool: facets whose reflecting side faces no free space (by the probes of the module notes).

    A facet that has its reverse in the map (a two-sided wall) is never flagged:
    one of the pair faces free space by construction.

    Examples
    --------
    >>> room = np.array([[0.0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]])  # counter-clockwise
    >>> facing_no_free_space(room).tolist(), facing_no_free_space(room[:, [2, 3, 0, 1]]).tolist()
    ([False, False, False, False], [True, True, True, True])
    """
    f = np.asarray(facets, dtype=float).reshape(-1, 4)
    m = len(f)
    if m == 0 or m > MAX_CHECKED_FACETS:
        return np.zeros(m, dtype=bool)
    reverse = {tuple(r) for r in f[:, [2, 3, 0, 1]].tolist()}
    two_sided = np.array([tuple(r) in reverse for r in f.tolist()])
    d = f[:, 2:] - f[:, :2]
    length = np.hypot(d[:, 0], d[:, 1])
    normal = np.arctan2(d[:, 0], -d[:, 1])  # the left normal's direction
    start = 0.5 * (f[:, :2] + f[:, 2:]) + _STEP * length[:, None] * np.stack(
        [np.cos(normal), np.sin(normal)], axis=1
    )
    all_bad = np.ones(m, dtype=bool)
    back_hit = np.zeros(m, dtype=bool)
    hits: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (from facet, facet met, met from behind)
    chunk = max(1, 2_000_000 // max(m, 1))
    for probe in _PROBES:
        for lo in range(0, m, chunk):
            rows = np.arange(lo, min(m, lo + chunk))
            idx, front = _first_hits(f, start[rows], normal[rows] + probe, rows)
            all_bad[rows] &= (idx < 0) | ~front
            back_hit[rows] |= (idx >= 0) & ~front
            hits.append((rows, idx, (idx >= 0) & ~front))
    if all_bad.all() and not two_sided.any():
        return np.ones(m, dtype=bool)  # inside out: every facet faces away from the map
    # A facet met from behind by a probe that started in free space has free space at its back.
    seen_from_behind = np.zeros(m, dtype=bool)
    for rows, idx, behind in hits:
        sel = behind & ~all_bad[rows]
        seen_from_behind[idx[sel]] = True
    # A facet whose probes all start inside an obstacle (some meet a facet's back) faces none.
    return ((all_bad & back_hit) | seen_from_behind) & ~two_sided


def orientation_warnings(facets: np.ndarray, labels: tuple[str, ...], source: str) -> list[str]:
    """One warning about the facets that face no free space, naming a few; none when all are fine."""
    flagged = np.flatnonzero(facing_no_free_space(facets))
    if not len(flagged):
        return []
    names = [labels[k] if k < len(labels) else f"facet {k}" for k in flagged[:3]]
    more = f" and {len(flagged) - 3} more" if len(flagged) > 3 else ""
    if len(flagged) == len(facets):
        return [
            f"{source}: every facet faces away from free space (the map is listed inside out?): a facet "
            "reflects on the left of A→B, so list a room counter-clockwise and an obstacle clockwise"
        ]
    noun = "facet faces" if len(flagged) == 1 else "facets face"
    return [
        f"{source}: {len(flagged)} {noun} no free space ({', '.join(names)}{more}): no sensor in the map "
        "sees them; a facet reflects on the left of A→B"
    ]
