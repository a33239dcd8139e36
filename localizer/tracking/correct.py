"""The correction step of the observer, one strategy per sensor (METHOD.md §3, §4).

A corrector pavings the poses consistent with one step's observation, started
from the predicted cells (or from the search domain for a global
localization), and splits the paving into hypotheses whose parts less than a
grid cell apart count as one. :func:`corrector_for` picks the strategy by the
kind of observation, the one place where the observer's sensors are told apart:

- :class:`RangeCorrector`: a range :class:`~localizer.core.scan.Scan`, SIVIA
  over the map's facets;
- :class:`BearingCorrector`: :class:`~localizer.tracking.sightings.LandmarkSightings`,
  the bearing-set paver over the map's landmarks. A step with no more
  sightings than the outlier allowance constrains nothing: its correction is
  the start boxes themselves, flagged ``constrained=False`` (prediction only).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from localizer.bearings.guaranteed import SetOptions, pave_bearings
from localizer.bearings.sethypotheses import SetHypothesis, find_set_hypotheses
from localizer.core.bounds import OutlierAllowance
from localizer.core.map import Map
from localizer.core.scan import Scan
from localizer.errors import InputError
from localizer.ranges.batch import used_mask
from localizer.ranges.budget import plan
from localizer.ranges.engine import resolve_jobs
from localizer.ranges.hypotheses import Hypothesis, find_hypotheses
from localizer.ranges.options import SiviaOptions
from localizer.ranges.paving import Paving, SolveStats, sorted_paving
from localizer.ranges.solver import sivia
from localizer.tracking.sightings import LandmarkSightings

#: What a tracking step observes.
Observation = Scan | LandmarkSightings
#: A hypothesis of either sensor: same extent fields, sensor-specific matching.
AnyHypothesis = Hypothesis | SetHypothesis


@dataclass(frozen=True)
class Correction:
    """The set after one correction.

    Attributes
    ----------
    paving
        Boxes of the corrected set (sorted by their bounds).
    hypotheses
        Components, largest first.
    labels
        ``(k,)`` hypothesis of each box.
    outliers
        ``n_o`` used.
    unexplained
        Per hypothesis, the readings not explained at its pose (its outliers).
    constrained
        ``False`` when the observation constrained nothing (the paving is the start boxes).
    """

    paving: Paving
    hypotheses: list[AnyHypothesis]
    labels: np.ndarray
    outliers: int
    unexplained: tuple[tuple[int, ...], ...]
    constrained: bool = True


class Corrector(Protocol):
    """A correction strategy: the observation's set within ``start`` (``None``: the whole domain)."""

    def correct(self, observation: Observation, start: np.ndarray | None) -> Correction: ...


@dataclass(frozen=True)
class RangeCorrector:
    """SIVIA on a range scan over the map's facets.

    Attributes
    ----------
    map
        The map.
    options
        Solver options (their ``outliers`` unless ``outliers`` is given).
    outliers
        ``n_o`` per scan, a count or a share of its readings used.
    domain
        ``(6,)`` search box.
    join
        Labels of the boxes' groups (parts a grid cell apart are one).
    max_readings
        Readings used per scan, evenly spaced (``None``: all); the
        hypotheses' outliers are indices of the whole scan.
    """

    map: Map
    options: SiviaOptions
    outliers: OutlierAllowance | None
    domain: np.ndarray
    join: Callable[[np.ndarray], np.ndarray]
    max_readings: int | None = None

    def correct(self, observation: Observation, start: np.ndarray | None) -> Correction:
        """The scan's paving within ``start``, and its hypotheses."""
        assert isinstance(observation, Scan)
        scan, index = observation.evenly(self.max_readings)
        opt = self.options
        n_used = int(used_mask(scan, opt.model, opt.range_max).sum())
        n_o = opt.outliers if self.outliers is None else self.outliers.of(n_used)
        n_o = max(0, min(n_o, n_used - 1))
        sopt = replace(opt, outliers=n_o)
        # As localize_ranges, but hypotheses join the parts of the set less than a cell apart.
        solve = plan(self.map.facets, scan, self.domain, sopt)
        pav = sivia(self.map.facets[solve.facet_index], scan, self.domain, solve.options, start_boxes=start)
        pav = sorted_paving(pav)
        hyps, labels = find_hypotheses(
            pav,
            self.map.facets,
            scan,
            n_o,
            self.join(pav.boxes),
            jobs=resolve_jobs(opt.jobs),
            engine_name=opt.engine,
        )
        finite = np.isfinite(scan.ranges)
        unexplained = tuple(tuple(int(i) for i in index[~h.consistent & finite]) for h in hyps)
        return Correction(pav, list(hyps), labels, n_o, unexplained)


@dataclass(frozen=True)
class BearingCorrector:
    """The bearing-set paver on landmark sightings.

    Attributes
    ----------
    options
        Precision and budgets (``eps``, ``eps_theta``, ``max_boxes``, ``time_limit``
        of the solver options); ``outliers`` as for ranges.
    outliers
        ``n_o`` per step, a count or a share of its sightings; ``None``: the solver options'.
    domain
        ``(6,)`` search box.
    join
        Labels of the boxes' groups.
    """

    options: SiviaOptions
    outliers: OutlierAllowance | None
    domain: np.ndarray
    join: Callable[[np.ndarray], np.ndarray]

    def correct(self, observation: Observation, start: np.ndarray | None) -> Correction:
        """The sightings' paving within ``start``; the start itself when they constrain nothing."""
        seen = observation
        assert isinstance(seen, LandmarkSightings)
        c = seen.constraints
        n = len(c)
        n_o = self.options.outliers if self.outliers is None else self.outliers.of(n)
        # No clamp to n − 1 (as for ranges): with n ≤ n_o every sighting may be a misread,
        # so the step says nothing, and claiming otherwise would break the guarantee.
        n_o = max(0, min(n_o, n))
        opt = self.options
        sopt = SetOptions(
            eps=opt.eps,
            eps_theta=opt.eps_theta,
            outliers=n_o,
            max_boxes=opt.max_boxes,
            time_limit=opt.time_limit,
        )
        if n <= n_o:
            pav = _unconstrained(self.domain, start)
        else:
            pav = pave_bearings(c, self.domain, sopt, start_boxes=start)  # already in sorted order
        hyps, labels = find_set_hypotheses(pav, c, n_o, self.join(pav.boxes))
        unexplained = tuple(tuple(int(i) for i in h.outliers) for h in hyps)
        return Correction(pav, list(hyps), labels, n_o, unexplained, constrained=n > n_o)


def _unconstrained(domain: np.ndarray, start: np.ndarray | None) -> Paving:
    """The start boxes (or the domain) as boundary: nothing proven, nothing excluded."""
    boxes = domain[None, :].copy() if start is None else np.array(start, dtype=float).reshape(-1, 6)
    periodic = bool(domain[5] - domain[4] >= 2 * np.pi)
    stats = SolveStats(0, 0, 0.0, "complete", 0)
    return sorted_paving(Paving(boxes, np.zeros(len(boxes), bool), domain, periodic, stats))


def corrector_for(
    observation: Observation,
    m: Map,
    options: SiviaOptions,
    outliers: OutlierAllowance | None,
    domain: np.ndarray,
    join: Callable[[np.ndarray], np.ndarray],
    max_readings: int | None = None,
) -> Corrector:
    """The correction strategy for this kind of observation.

    Raises
    ------
    InputError
        For landmark sightings on a map without landmarks.
    """
    if isinstance(observation, LandmarkSightings):
        if not len(m.landmarks):
            raise InputError("map has no landmarks to take bearings to", f"map {m.name!r}")
        return BearingCorrector(options, outliers, domain, join)
    return RangeCorrector(m, options, outliers, domain, join, max_readings)
