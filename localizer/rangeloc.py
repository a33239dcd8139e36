"""Localization from range readings, end to end: paving, then hypotheses."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from localizer.hypotheses import Hypothesis, find_hypotheses
from localizer.maps import Map
from localizer.paving import Paving
from localizer.scans import Scan
from localizer.sivia import Progress, SiviaOptions, full_domain, sivia
from localizer.units import Domain


@dataclass(frozen=True)
class RangeLocalization:
    """Everything a range localization produced.

    Attributes
    ----------
    paving
        The guaranteed paving.
    hypotheses
        One per connected component, largest first.
    labels
        ``(k,)`` hypothesis index of each box.
    options
        The options used.
    postprocess_s
        Time spent on components and matching (s).
    """

    paving: Paving
    hypotheses: list[Hypothesis]
    labels: np.ndarray
    options: SiviaOptions
    postprocess_s: float


def search_domain(m: Map, domain: Domain | None) -> np.ndarray:
    """The ``(6,)`` search box: the given domain, or the map's bounding box and a full turn."""
    if domain is None:
        xmin, xmax, ymin, ymax = m.bounds
        return full_domain((xmin, xmax, ymin, ymax))
    return full_domain((*domain.x, *domain.y), domain.theta)


def localize_ranges(
    m: Map,
    scan: Scan,
    domain: Domain | None = None,
    options: SiviaOptions | None = None,
    progress: Callable[[Progress], None] | None = None,
) -> RangeLocalization:
    """Pave the feasible poses of ``scan`` in ``m`` and split them into hypotheses.

    Examples
    --------
    >>> from localizer.maps import map_from_dict
    >>> from localizer.scans import Scan
    >>> room = map_from_dict({"free_space": [[[0, 0], [2, 0], [2, 2], [0, 2]]]})
    >>> s = Scan(np.array([1.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.2]), np.array([0.02]))
    >>> r = localize_ranges(room, s, Domain((0.5, 1.5), (0.5, 1.5), (-0.1, 0.1)))
    >>> bool(r.paving.contains(np.array([[1.0, 1.0, 0.0]]))[0])  # 1 m from the east wall
    True
    """
    opts = options or SiviaOptions()
    box = search_domain(m, domain)
    paving = sivia(m.facets, scan, box, opts, progress)
    t0 = time.perf_counter()
    hyps, labels = find_hypotheses(paving, m.facets, scan, opts.outliers)
    return RangeLocalization(paving, hyps, labels, opts, time.perf_counter() - t0)
