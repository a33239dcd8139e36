"""Occupancy grids traced into oriented facets: boundary, simplification, orientation.

The boundary between occupied cells and all other cells is traced as
polygons, simplified within a tolerance and cut into facets that reflect
towards the non-occupied side (on the left of ``A → B``).
"""

from __future__ import annotations

import numpy as np
import shapely

from localizer.errors import InputError


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def _occupied_polygons(occupied: np.ndarray, resolution: float) -> list[shapely.Polygon]:
    """Polygons of the occupied cells, in the grid frame (lower-left corner at 0, 0).

    Traced by marching squares on the cell centres at level 1/2, with the
    corners it cuts put back (:func:`uncut_corners`): edges follow the cell
    boundaries, and occupied cells that touch only at a corner are joined by
    the cuts there (a diagonal wall drawn as a staircase of cells must not let
    rays through).
    """
    import contourpy

    height = occupied.shape[0]
    rows, cols = np.nonzero(occupied)
    r0, r1, c0, c1 = rows.min(), rows.max(), cols.min(), cols.max()
    # Only the bounding box of the occupied cells, with one empty cell around it so
    # that every contour closes. Coordinates in cells until the end.
    z = np.zeros((r1 - r0 + 3, c1 - c0 + 3))
    z[1:-1, 1:-1] = occupied[r0 : r1 + 1, c0 : c1 + 1][::-1]  # flip: row 0 is the top
    xs = c0 - 1 + np.arange(z.shape[1]) + 0.5
    ys = height - 1 - r1 - 1 + np.arange(z.shape[0]) + 0.5
    gen = contourpy.contour_generator(xs, ys, z, name="serial", fill_type="OuterOffset")
    # A saddle's centre value is exactly 1/2: a level just below joins its occupied cells.
    points, offsets = gen.filled(0.5 - 1e-6, 1.5)
    padded = np.zeros((occupied.shape[0] + 2, occupied.shape[1] + 2), dtype=bool)
    padded[1:-1, 1:-1] = occupied[::-1]  # padded[j + 1, i + 1]: the cell [i, i + 1] x [j, j + 1]
    polygons = []
    for pts, off in zip(points, offsets, strict=True):
        # Every vertex is the midpoint of a cell edge: snap off the level's offset.
        rings = [uncut_corners(r, padded) for r in np.split(np.round(pts * 2.0) / 2.0, off[1:-1])]
        rings = [(r + 0.0) * resolution for r in rings]  # + 0.0: no -0.0
        polygons.append(shapely.Polygon(rings[0], rings[1:]))
    return polygons


def uncut_corners(ring: np.ndarray, padded: np.ndarray) -> np.ndarray:
    """Put back the cell corners that marching squares cut, except at saddles; drop collinear vertices.

    ``ring`` is closed, in cells, with every vertex the midpoint of a cell edge;
    ``padded[j + 1, i + 1]`` says whether the cell ``[i, i + 1] × [j, j + 1]``
    is occupied. A diagonal step of half a cell cuts the corner between its
    two ends; the corner goes back (the trace then follows the cell edges, so
    axis-aligned walls stay axis-aligned after simplifying) unless its four
    cells are a saddle, where the cut is what joins two cells that touch only
    at that corner.

    Examples
    --------
    >>> one = np.zeros((3, 3), dtype=bool); one[1, 1] = True
    >>> uncut_corners(np.array([[0.5, 0], [1, 0.5], [0.5, 1], [0, 0.5], [0.5, 0]]), one).tolist()
    [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]]
    """
    pts = ring[:-1]
    nxt = np.roll(pts, -1, axis=0)
    out = []
    for a, b in zip(pts, nxt, strict=True):
        out.append(a)
        d = np.abs(b - a)
        if d[0] != 0.5 or d[1] != 0.5:
            continue
        # One end lies on a vertical grid line (integer x), the other on a horizontal one.
        corner = np.array([a[0], b[1]]) if a[0] == np.floor(a[0]) else np.array([b[0], a[1]])
        i, j = int(corner[0]), int(corner[1])
        cells = padded[j : j + 2, i : i + 2]  # the four cells around the corner
        if not (cells[0, 0] == cells[1, 1] and cells[0, 1] == cells[1, 0] and cells[0, 0] != cells[0, 1]):
            out.append(corner)
    pts = np.array(out)
    # Exact arithmetic on half cells: a vertex between two parallel edges goes.
    prev, nxt = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    u, v = pts - prev, nxt - pts
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    pts = pts[cross != 0]
    return np.concatenate([pts, pts[:1]])


def _cell_centres(mask: np.ndarray, resolution: float) -> np.ndarray:
    rows, cols = np.nonzero(mask)
    height = mask.shape[0]
    return np.stack([(cols + 0.5) * resolution, (height - 1 - rows + 0.5) * resolution], axis=1)


def _boundary_samples(occupied: np.ndarray, resolution: float) -> tuple[np.ndarray, int]:
    """Midpoints and ends of the cell edges between occupied and other cells (grid frame)."""
    # Padded and flipped: row r covers y in [r - 1, r] cells, column c covers x in [c - 1, c].
    grid = np.zeros((occupied.shape[0] + 2, occupied.shape[1] + 2), dtype=bool)
    grid[1:-1, 1:-1] = occupied[::-1]
    # Rows r and r + 1 differ in column c: the edge y = r, x in [c - 1, c].
    hr, hc = np.nonzero(grid[1:, :] != grid[:-1, :])
    # Columns c and c + 1 differ in row r: the edge x = c, y in [r - 1, r].
    vr, vc = np.nonzero(grid[:, 1:] != grid[:, :-1])
    h_ends = np.concatenate([np.stack([hc - 1.0, hr + 0.0], axis=1), np.stack([hc + 0.0, hr + 0.0], axis=1)])
    v_ends = np.concatenate([np.stack([vc + 0.0, vr - 1.0], axis=1), np.stack([vc + 0.0, vr + 0.0], axis=1)])
    mids = np.concatenate([np.stack([hc - 0.5, hr + 0.0], axis=1), np.stack([vc + 0.0, vr - 0.5], axis=1)])
    ends = np.unique(np.concatenate([h_ends, v_ends]), axis=0)
    return np.concatenate([mids, ends]) * resolution, len(mids)


def _inset_ring(points: np.ndarray, inset: float) -> np.ndarray:
    """Move a ring's vertices ``inset`` to the right of its edges (mitre joins, limited)."""
    edges = np.roll(points, -1, axis=0) - points
    right = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.hypot(edges[:, 0], edges[:, 1])[:, None]
    before = np.roll(right, 1, axis=0)  # the normal of the edge arriving at each vertex
    # The mitre vertex lies on both offset lines; past a 120-degree turn it is
    # held at twice the inset, so that sliver tips do not shoot out.
    cos_turn = np.sum(before * right, axis=1)
    return points + inset * (before + right) / np.maximum(1.0 + cos_turn, 0.5)[:, None]


def _rings_to_facets(polygons: list[shapely.Polygon], inset: float = 0.0) -> tuple[np.ndarray, list[str]]:
    """Facets of every ring, oriented so that the non-occupied side is on the left.

    With ``inset``, every ring is moved that far into the occupied side.
    """
    chunks: list[np.ndarray] = []
    labels: list[str] = []
    for b, poly in enumerate(polygons):
        rings = [(np.asarray(poly.exterior.coords), f"region[{b}].exterior", False)]
        holes = enumerate(poly.interiors)
        rings += [(np.asarray(h.coords), f"region[{b}].holes[{k}]", True) for k, h in holes]
        for coords, name, is_hole in rings:
            # Occupied on the right: exteriors clockwise, holes (free inside) anticlockwise.
            if (_signed_area(coords) > 0) != is_hole:
                coords = coords[::-1]
            points = coords[:-1]
            keep = np.any(points != np.roll(points, -1, axis=0), axis=1)  # no zero-length edge
            points = points[keep]
            if len(points) < 2:
                continue
            if inset > 0:
                points = _inset_ring(points, inset)
            chunks.append(np.concatenate([points, np.roll(points, -1, axis=0)], axis=1))
            labels += [f"{name}[{k}]" for k in range(len(points))]
    facets = np.concatenate(chunks) if chunks else np.zeros((0, 4))
    return facets, labels


def _simplify(polygons: list[shapely.Polygon], tolerance: float) -> list[shapely.Polygon]:
    """Simplify all polygons together, keeping each within ``tolerance`` of its trace.

    Topology-preserving simplification never shrinks a ring below a triangle, so
    a sliver thinner than the tolerance can come out as a triangle that strays
    further than ``tolerance``; such polygons are simplified again on their own
    with a halved tolerance, down to the unsimplified trace.
    """
    traced = np.array(polygons, dtype=object)
    simplified = shapely.get_parts(
        shapely.simplify(shapely.MultiPolygon(polygons), tolerance, preserve_topology=True)
    )
    if len(simplified) != len(traced):  # not expected; simplify each polygon on its own
        simplified = shapely.simplify(traced, tolerance, preserve_topology=True)
    step = tolerance
    for _ in range(8):
        stray = shapely.hausdorff_distance(shapely.boundary(traced), shapely.boundary(simplified))
        bad = stray > tolerance * (1 + 1e-9) + 1e-12
        if not bad.any():
            break
        step /= 2
        simplified[bad] = shapely.simplify(traced[bad], step, preserve_topology=True)
    else:
        simplified[bad] = traced[bad]
    return [p for p in simplified if not p.is_empty]


def grid_to_facets(
    occupied: np.ndarray, resolution: float, tolerance: float, min_cells: int = 1, inset: float = 0.0
) -> tuple[np.ndarray, list[str], dict[str, float]]:
    """Trace, simplify and orient the boundary of the occupied cells of a grid.

    Parameters
    ----------
    occupied
        ``(height, width)`` boolean grid, row 0 at the top.
    resolution
        Cell size (m).
    tolerance
        Largest distance (m) the simplified boundary may move from the traced one.
    min_cells
        Occupied regions (cells sharing an edge or a corner) of fewer cells are left out.
    inset
        Move the facets this far (m) into the occupied side after simplifying:
        half a cell puts them on the centres of the boundary cells.

    Returns
    -------
    facets, labels, stats
        Facets ``(m, 4)`` in the grid frame (lower-left corner of the grid at
        the origin), each with the non-occupied side on its left; a label per
        facet; and ``regions``, ``regions_dropped``, ``cells_dropped``,
        ``boundary_edges``, ``max_error``, ``rms_error`` (the distances from
        the cell boundary to the facets before any ``inset``).

    Examples
    --------
    >>> f, _, stats = grid_to_facets(np.ones((2, 2), dtype=bool), 1.0, 0.0)
    >>> f.tolist()  # the square on its cell edges, clockwise: the outside is on the left
    [[0.0, 0.0, 0.0, 2.0], [0.0, 2.0, 2.0, 2.0], [2.0, 2.0, 2.0, 0.0], [2.0, 0.0, 0.0, 0.0]]
    >>> stats["max_error"]
    0.0
    >>> f, _, _ = grid_to_facets(np.eye(2, dtype=bool), 1.0, 0.0)  # cells touching at a corner
    >>> len(f)  # joined by the trace's cuts around the shared corner: one region, not two squares
    10
    """
    occupied = np.asarray(occupied, dtype=bool)
    if not occupied.any():
        raise InputError("the grid has no occupied cells: nothing to turn into walls")
    polygons = _occupied_polygons(occupied, resolution)
    kept_mask = occupied
    regions_dropped = cells_dropped = 0
    if min_cells > 1:
        centres = _cell_centres(occupied, resolution)
        tree = shapely.STRtree(polygons)
        point_idx, poly_idx = tree.query(shapely.points(centres), predicate="within")
        counts = np.bincount(poly_idx, minlength=len(polygons))
        small = counts < min_cells
        if small.any():
            dropped_cells = point_idx[small[poly_idx]]
            rows, cols = np.nonzero(occupied)
            kept_mask = occupied.copy()
            kept_mask[rows[dropped_cells], cols[dropped_cells]] = False
            regions_dropped, cells_dropped = int(small.sum()), len(dropped_cells)
            polygons = [p for p, s in zip(polygons, small, strict=True) if not s]
    if not polygons:
        raise InputError(f"every occupied region has fewer than {min_cells} cells: no walls left")
    parts = _simplify(polygons, tolerance)
    facets, labels = _rings_to_facets(parts)
    samples, n_edges = _boundary_samples(kept_mask, resolution)
    tree = shapely.STRtree(shapely.linestrings(facets.reshape(-1, 2, 2)))
    _, dist = tree.query_nearest(shapely.points(samples), return_distance=True, all_matches=False)
    if inset > 0:
        facets, labels = _rings_to_facets(parts, inset)
    stats = {
        "regions": len(parts),
        "regions_dropped": regions_dropped,
        "cells_dropped": cells_dropped,
        "boundary_edges": n_edges,
        "max_error": float(dist.max()),
        "rms_error": float(np.sqrt(np.mean(dist**2))),
    }
    return facets, labels, stats
