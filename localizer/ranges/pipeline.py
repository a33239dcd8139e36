"""Localization from range readings, end to end: paving, then hypotheses."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from localizer.core.bounds import Domain
from localizer.core.map import Map
from localizer.core.scan import Scan
from localizer.ranges.budget import plan
from localizer.ranges.engine import resolve_jobs
from localizer.ranges.hypotheses import Hypothesis, HypothesisProgress, find_hypotheses
from localizer.ranges.options import Progress, SiviaOptions
from localizer.ranges.paving import Paving, sorted_paving
from localizer.ranges.solver import full_domain, sivia

#: Part of ``time_limit`` the solver may use; the hypotheses get the rest (and what the solver left).
SOLVER_SHARE = 0.8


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
    hypotheses_cut
        Hypotheses left unrefined when the time limit ran out (``Hypothesis.cut``).
    """

    paving: Paving
    hypotheses: list[Hypothesis]
    labels: np.ndarray
    options: SiviaOptions
    postprocess_s: float
    hypotheses_cut: int = 0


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
    progress: Callable[[Progress | HypothesisProgress], None] | None = None,
    start_boxes: np.ndarray | None = None,
) -> RangeLocalization:
    """Pave the feasible poses of ``scan`` in ``m`` and split them into hypotheses.

    ``options.time_limit`` bounds both stages: the solver stops at
    :data:`SOLVER_SHARE` of it, and the hypotheses not refined by the limit
    are returned ``cut`` (the paving, and so the guarantee, is whatever the
    solver reached). ``progress`` receives the solver's
    :class:`~localizer.ranges.options.Progress`, then
    :class:`~localizer.ranges.hypotheses.HypothesisProgress`.

    ``start_boxes`` (``(k, 6)`` boxes inside the search box) starts the solver from
    those boxes instead of the whole search box (see :func:`localizer.sivia.sivia`).

    Examples
    --------
    >>> from localizer.io.mapfile import map_from_dict
    >>> from localizer.io.scanfile import Scan
    >>> room = map_from_dict({"free_space": [[[0, 0], [2, 0], [2, 2], [0, 2]]]})
    >>> s = Scan(np.array([1.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.2]), np.array([0.02]))
    >>> r = localize_ranges(room, s, Domain((0.5, 1.5), (0.5, 1.5), (-0.1, 0.1)))
    >>> bool(r.paving.contains(np.array([[1.0, 1.0, 0.0]]))[0])  # 1 m from the east wall
    True
    """
    started = time.perf_counter()
    opts = options or SiviaOptions()
    box = search_domain(m, domain)
    # Batch sizes within the memory budget; facets out of every beam's reach left
    # out when the map would otherwise be too wide for it (budget.plan).
    solve = plan(m.facets, scan, box, opts)
    solver_opts, deadline = solve.options, None
    if opts.time_limit is not None:
        deadline = started + opts.time_limit
        left = SOLVER_SHARE * opts.time_limit - (time.perf_counter() - started)
        solver_opts = replace(solver_opts, time_limit=max(left, 0.0))
    paving = sivia(m.facets[solve.facet_index], scan, box, solver_opts, progress, start_boxes)
    jobs = resolve_jobs(opts.jobs)
    paving = sorted_paving(paving, jobs)
    t0 = time.perf_counter()
    hyps, labels = find_hypotheses(
        paving,
        m.facets,
        scan,
        opts.outliers,
        deadline=deadline,
        progress=progress,
        started=started,
        jobs=jobs,
        engine_name=opts.engine,
    )
    cut = sum(h.cut for h in hyps)
    return RangeLocalization(paving, hyps, labels, opts, time.perf_counter() - t0, cut)
