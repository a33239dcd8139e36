"""Point checks of many poses in one call (the hypothesis stage tries thousands).

One call per pose costs mostly numpy's per-call overhead; here the scan is
repeated once per pose and every (pose, reading) pair is checked together, in
chunks that keep the (reading, facet) pairs of
:func:`localizer.ranges.pointcheck.sector_pairs` few.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from localizer.core.scan import Scan
from localizer.geometry.distfield import FacetGrid
from localizer.ranges import compiled, engine
from localizer.ranges.pointcheck import GAP_TIE, explain, pairs_per_pose

#: Most (reading, facet) pairs one call checks together.
TABLE_ELEMENTS = 2_000_000


def poses_per_call(pairs_per_pose: int) -> int:
    """How many poses one call checks together within :data:`TABLE_ELEMENTS` (at least one).

    ``pairs_per_pose``: :func:`~localizer.ranges.pointcheck.pairs_per_pose`.

    Examples
    --------
    >>> poses_per_call(24 * 5), poses_per_call(360 * 10_000)
    (16666, 1)
    """
    return max(1, TABLE_ELEMENTS // max(pairs_per_pose, 1))


def explain_poses(
    facets: np.ndarray,
    scan: Scan,
    poses: np.ndarray,
    grid: FacetGrid | None = None,
    per_call: int | None = None,
    jobs: int = 1,
    engine_name: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~localizer.ranges.pointcheck.explain` at each of ``poses`` ``(p, 3)``, ``per_call``
    poses to a call (default: :func:`poses_per_call` of this scan and map); with the compiled
    core (``engine_name`` as :func:`~localizer.ranges.engine.resolve_engine` takes it), every pose
    in one call on ``jobs`` threads (the same answers).

    Returns
    -------
    facet, consistent
        ``(p, n)`` facet index per pose and reading (``-1``: none) and ``(p, n)`` bool.

    Examples
    --------
    >>> s = Scan(np.array([1.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.1]), np.array([0.05]))
    >>> f, ok = explain_poses(np.array([[1.0, -1, 1, 1]]), s, np.array([[0.0, 0, 0], [0.5, 0, 0]]))
    >>> f.tolist(), ok.tolist()  # 1 m from the wall at the first pose, 0.5 m at the second
    ([[0], [-1]], [[True], [False]])
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    n, p = len(scan), len(poses)
    facet = np.full((p, n), -1, dtype=np.int64)
    consistent = np.zeros((p, n), dtype=bool)
    if n == 0 or p == 0:
        return facet, consistent
    if engine.resolve_engine(engine_name) == "compiled":
        return compiled.explain_poses(facets, scan, poses, grid, GAP_TIE, jobs)
    step = per_call if per_call is not None else poses_per_call(pairs_per_pose(facets, scan, grid))
    for start in range(0, p, step):
        chunk = poses[start : start + step]
        k = len(chunk)
        tiled = replace(
            scan,
            ranges=np.tile(scan.ranges, k),
            angles=np.tile(scan.angles, k),
            mounts=np.tile(scan.mounts, (k, 1)),
            half_widths=np.tile(scan.half_widths, k),
            range_errors=np.tile(scan.range_errors, k),
            sensors=scan.sensors * k,
        )
        f, ok = explain(facets, tiled, np.repeat(chunk, n, axis=0), grid, engine_name)
        facet[start : start + k] = f.reshape(k, n)
        consistent[start : start + k] = ok.reshape(k, n)
    return facet, consistent
