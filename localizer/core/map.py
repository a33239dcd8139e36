"""Maps as plain data: oriented facets and point landmarks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: Shortest facet accepted (m): far below any real wall, far above the solver's
#: geometric slack (1e-9 m), so that a facet always has a direction.
MIN_FACET_LENGTH = 1e-6


@dataclass(frozen=True)
class Map:
    """A 2-D map reduced to oriented facets and landmarks.

    Attributes
    ----------
    name
        Map name (from the file, or its stem).
    facets
        ``(m, 4)`` float array of ``ax, ay, bx, by``; each reflects on the left of ``A → B``.
    facet_labels
        Where each facet came from, e.g. ``"free_space[0].exterior[2]"``.
    landmark_ids
        Landmark identifiers, unique.
    landmarks
        ``(k, 2)`` float array of landmark positions.
    warnings
        What the loader found suspicious (facets facing no free space), one message each.
    landmark_classes
        Class of each landmark (``""`` where it has none), or empty when no landmark has one.
    """

    name: str
    facets: np.ndarray
    facet_labels: tuple[str, ...] = ()
    landmark_ids: tuple[str, ...] = ()
    landmarks: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    warnings: tuple[str, ...] = ()
    landmark_classes: tuple[str, ...] = ()

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of all facets and landmarks."""
        pts = [self.facets[:, :2], self.facets[:, 2:], self.landmarks]
        allp = np.concatenate([p.reshape(-1, 2) for p in pts])
        return (
            float(allp[:, 0].min()),
            float(allp[:, 0].max()),
            float(allp[:, 1].min()),
            float(allp[:, 1].max()),
        )

    def landmark_index(self) -> dict[str, int]:
        """Map from landmark id to its row in :attr:`landmarks`."""
        return {lid: i for i, lid in enumerate(self.landmark_ids)}

    def class_members(self) -> dict[str, tuple[int, ...]]:
        """Map from each landmark class to the rows of its landmarks, classes in order of first use.

        Examples
        --------
        >>> m = Map("m", np.zeros((0, 4)), (), ("a", "b", "c"), np.zeros((3, 2)), (), ("pole", "", "pole"))
        >>> m.class_members()
        {'pole': (0, 2)}
        """
        out: dict[str, list[int]] = {}
        for i, cls in enumerate(self.landmark_classes):
            if cls:
                out.setdefault(cls, []).append(i)
        return {cls: tuple(rows) for cls, rows in out.items()}


def facets_from_segments(segments: np.ndarray, labels: Sequence[str] | None = None) -> np.ndarray:
    """Turn two-sided wall segments into facet pairs (both orientations).

    Examples
    --------
    >>> facets_from_segments(np.array([[0.0, 0, 1, 0]])).tolist()
    [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    """
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    out = np.empty((2 * len(seg), 4))
    out[0::2] = seg
    out[1::2] = seg[:, [2, 3, 0, 1]]
    return out
