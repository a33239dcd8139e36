"""The visibility rule of the solver, for simulated readings (METHOD.md §1.1, §1.3).

A sensor sees a facet only from its reflecting side (the left of ``A → B``).
Under the sector model a facet seen from behind does not answer (the model has
no occlusion, so it does not block either); under the cone model every facet
blocks, and the first echo must come from a facet seen from the front. A beam
whose first facet is seen from behind cannot be explained by ``sivia`` under
either model: the pose is inside an obstacle or outside the map, or the facet
faces the wrong way, and the simulator says so.
"""

from __future__ import annotations

import numpy as np

from localizer.geometry.raycast import cast_rays, nearest_in_cone


def facing(facets: np.ndarray, origins: np.ndarray) -> np.ndarray:
    """``(n, m)`` bool: whether origin ``i`` is on the reflecting side of facet ``j`` (det(A−T, B−T) ≥ 0).

    Examples
    --------
    >>> facing(np.array([[1.0, -1, 1, 1]]), np.array([[0.0, 0], [2, 0]])).tolist()
    [[True], [False]]
    """
    a = facets[None, :, :2] - origins[:, None, :]
    b = facets[None, :, 2:] - origins[:, None, :]
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0] >= 0


def visible_ranges(
    facets: np.ndarray, origins: np.ndarray, directions: np.ndarray, half_widths: np.ndarray, model: str
) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free readings under the solver's visibility rule, and the beams that meet a facet's back first.

    Returns
    -------
    distance, from_behind
        ``(n,)`` readings (``inf`` for no return) and ``(n,)`` bool.
    """
    f = np.asarray(facets, dtype=float).reshape(-1, 4)
    n = len(origins)
    dist = np.full(n, np.inf)
    from_behind = np.zeros(n, dtype=bool)
    if len(f) == 0:
        return dist, from_behind
    front = facing(f, origins)
    for k in range(n):
        o, d, g = origins[k : k + 1], directions[k : k + 1], half_widths[k : k + 1]
        if model == "cone":
            nearest, _ = nearest_in_cone(f, o, d, g)
            seen, _ = nearest_in_cone(f[front[k]], o, d, g)
        else:
            nearest, _ = cast_rays(f, o, d)
            seen, _ = cast_rays(f[front[k]], o, d)
        dist[k] = seen[0]
        from_behind[k] = nearest[0] < seen[0]
    return dist, from_behind
