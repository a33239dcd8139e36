"""Guaranteed pose sets from bearings, end to end: paving, hypotheses, point estimates.

The point estimate of the linear near-optimal solver is computed beside the
set for comparison: with known landmarks from all the measurements (rejecting
up to ``n_o`` of them), with unknown ones at each hypothesis from the matching
found there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from localizer.bearings.constraints import BearingConstraints
from localizer.bearings.guaranteed import SetOptions, pave_bearings
from localizer.bearings.results import BearingSolution
from localizer.bearings.robust import solve_robust_batch
from localizer.bearings.sethypotheses import SetHypothesis, find_set_hypotheses
from localizer.bearings.solve import solve_batch
from localizer.ranges.paving import Paving

#: Hypotheses given a point estimate of their own when the association is unknown.
ESTIMATES_PER_SCAN = 10


@dataclass(frozen=True)
class BearingSet:
    """Everything a guaranteed bearing localization produced.

    Attributes
    ----------
    constraints
        The measurements used.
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

    constraints: BearingConstraints
    paving: Paving
    hypotheses: list[SetHypothesis]
    labels: np.ndarray
    options: SetOptions
    postprocess_s: float

    @property
    def anonymous(self) -> bool:
        """Whether some measurement may be explained by more than one landmark."""
        return bool((self.constraints.candidates.sum(axis=1) > 1).any())

    @property
    def association(self) -> str:
        """``known`` (one landmark each), ``unknown`` (any landmark each) or ``by class`` (in between)."""
        per = self.constraints.candidates.sum(axis=1)
        if not (per > 1).any():
            return "known"
        return "unknown" if (per == self.constraints.candidates.shape[1]).all() else "by class"


@dataclass(frozen=True)
class PointEstimate:
    """The point solver's answer beside the set.

    Attributes
    ----------
    hypothesis
        The hypothesis whose matching it used (``None``: the file's association).
    solution
        The solver's result; its bearings are the measurements in ``used``.
    used
        ``(m,)`` indices of the measurements given to the solver.
    landmarks
        ``(m, 2)`` the landmark positions it used.
    in_set
        Whether the estimate lies in inside ∪ boundary.
    """

    hypothesis: int | None
    solution: BearingSolution
    used: np.ndarray
    landmarks: np.ndarray
    in_set: bool


def localize_bearing_set(
    c: BearingConstraints, domain: np.ndarray, options: SetOptions | None = None
) -> BearingSet:
    """Pave the poses consistent with ``c`` over ``domain`` and split them into hypotheses."""
    opts = options or SetOptions()
    paving = pave_bearings(c, domain, opts)
    t0 = time.perf_counter()
    hyps, labels = find_set_hypotheses(paving, c, opts.outliers)
    return BearingSet(c, paving, hyps, labels, opts, time.perf_counter() - t0)


def _solve(
    lm: np.ndarray, beta: np.ndarray, sigmas: np.ndarray, method: str, outliers: int
) -> BearingSolution:
    if outliers > 0 and len(beta) > 4:
        batch = solve_robust_batch(lm[None], beta[None], None, sigmas[None], method, outliers)
    else:
        batch = solve_batch(lm[None], beta[None], None, sigmas[None], method)
    return batch.scan(0)


def point_estimates(
    result: BearingSet, sigmas: np.ndarray, method: str = "shimshoni"
) -> list[PointEstimate]:
    """The point solver's estimates to compare with the set.

    Parameters
    ----------
    result
        The set.
    sigmas
        ``(N,)`` bearing standard deviations (rad; NaN: estimated from the residuals).
    method
        The point solver's method.
    """
    c = result.constraints
    sig = np.asarray(sigmas, dtype=float).reshape(len(c))
    out = []
    if not result.anonymous:
        used = np.flatnonzero(c.candidates.any(axis=1))
        if len(used) >= 3:
            lm = c.landmarks[np.argmax(c.candidates[used], axis=1)]
            sol = _solve(lm, c.bearings[used], sig[used], method, result.options.outliers)
            out.append(PointEstimate(None, sol, used, lm, _in_set(result.paving, sol)))
        return out
    for k, h in enumerate(result.hypotheses[:ESTIMATES_PER_SCAN]):
        used = np.flatnonzero(h.landmark >= 0)
        if len(used) < 3 or len(np.unique(h.landmark[used])) < len(used):
            continue
        lm = c.landmarks[h.landmark[used]]
        sol = _solve(lm, c.bearings[used], sig[used], method, 0)
        out.append(PointEstimate(k, sol, used, lm, _in_set(result.paving, sol)))
    return out


def _in_set(paving: Paving, sol: BearingSolution) -> bool:
    return bool(np.isfinite(sol.pose).all() and paving.contains(sol.pose[None])[0])
