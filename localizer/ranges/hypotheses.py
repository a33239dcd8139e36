"""Hypotheses: one per connected component of inside ∪ boundary (METHOD.md §1.7)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from localizer.core.angles import TWO_PI
from localizer.core.scan import Scan
from localizer.geometry.distfield import FacetGrid
from localizer.ranges.components import label_touching
from localizer.ranges.extent import SMALL_COMPONENT, box_centres, by_size, component_extents
from localizer.ranges.options import POINTCHECK_GRID_FROM_FACETS
from localizer.ranges.paving import Paving
from localizer.ranges.pointbatch import explain_poses, poses_per_call
from localizer.ranges.pointcheck import pairs_per_pose

# Cell size (m) of the facet grid of the point checks on large maps.
_GRID_CELL = 2.0
# Box centres tried per component when its weighted centre does not explain the readings.
_TRIES = 32
# Components refined between two looks at the clock (fewer when one call checks few poses).
_CHUNK = 64


@dataclass(frozen=True)
class Hypothesis:
    """One connected part of the paving: a matching hypothesis.

    Attributes
    ----------
    pose
        ``(3,)`` representative pose: the centre of the component's box nearest to
        its volume-weighted centre (inside boxes first) at which the readings are
        consistent; the weighted centre itself when no such box centre is found.
    x, y
        Bounding intervals (m).
    theta_from, theta_width
        Heading arc: from ``theta_from`` (in ``[0, 2π)``) counter-clockwise over ``theta_width``.
    volume, inside_volume
        Volume of the component and of its inside boxes (m²·rad).
    inside_boxes, boundary_boxes
        Box counts.
    facet
        ``(n,)`` facet explaining each reading at ``pose`` (``-1``: outlier there, or no return).
    consistent
        ``(n,)`` whether each reading is consistent at ``pose``.
    pose_feasible
        Whether ``pose`` itself satisfies the outlier bound; ``None`` when the
        component was not refined (``cut``).
    centre
        ``(3,)`` volume-weighted centre, circular mean heading in ``[0, 2π)`` (it
        may lie outside a thin or curved component).
    cut
        The time ran out before this component was refined: ``pose`` is its
        centre, unchecked, and ``facet`` / ``consistent`` say nothing (all
        ``-1`` / ``False``). Its bounds, volume and counts are exact.
    """

    pose: np.ndarray
    x: tuple[float, float]
    y: tuple[float, float]
    theta_from: float
    theta_width: float
    volume: float
    inside_volume: float
    inside_boxes: int
    boundary_boxes: int
    facet: np.ndarray
    consistent: np.ndarray
    pose_feasible: bool | None
    centre: np.ndarray
    cut: bool = False


@dataclass(frozen=True)
class HypothesisProgress:
    """What a progress callback receives while the hypotheses are refined."""

    refined: int
    total: int
    elapsed_s: float


def nearest_first(dist: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:
    """The first ``k`` of ``idx`` (ascending) by ``dist[idx]``, ties by index: a stable argsort's.

    A large set is cut to the values up to its ``k``-th smallest before the sort,
    which keeps every tie at that value, so the order is the same.

    Examples
    --------
    >>> nearest_first(np.array([3.0, 1.0, 2.0, 1.0] * 50), np.arange(200), 3).tolist()
    [1, 3, 5]
    """
    if k <= 0:
        return idx[:0]
    d = dist[idx]
    if len(idx) > 4 * k:
        t = np.partition(d, k - 1)[k - 1]
        if t == t:  # a NaN there: fewer than k numbers, sort them all
            near = np.flatnonzero(d <= t)
            return idx[near[np.argsort(d[near], kind="stable")[:k]]]
    return idx[np.argsort(d, kind="stable")[:k]]


def _distance(centres: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """How far box centres ``(..., 3)`` lie from a pose ``(..., 3)``: metres plus radians of heading."""
    d_theta = np.abs((centres[..., 2] - mean[..., 2] + np.pi) % TWO_PI - np.pi)
    return np.hypot(centres[..., 0] - mean[..., 0], centres[..., 1] - mean[..., 1]) + d_theta


def _candidates(centres: np.ndarray, ins_first: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Box centres to try, nearest the weighted centre first (``dist``: each box's :func:`_distance`
    from it), inside boxes first (``(≤ _TRIES, 3)``)."""
    if len(dist) <= 8 * _TRIES:
        pick = np.lexsort((dist, ~ins_first))[:_TRIES]
    else:  # the same, without sorting the whole component
        first = nearest_first(dist, np.flatnonzero(ins_first), _TRIES)
        rest = nearest_first(dist, np.flatnonzero(~ins_first), _TRIES - len(first))
        pick = np.concatenate([first, rest])
    q = centres[pick].copy()
    q[:, 2] = np.mod(q[:, 2], TWO_PI)
    return q


def _small_candidates(
    paving: Paving, groups: list[np.ndarray], centres: np.ndarray, dist: np.ndarray
) -> dict[int, np.ndarray]:
    """:func:`_candidates` of every component of at most ``SMALL_COMPONENT`` boxes, a size at a time
    (every box of such a component is a candidate: ``SMALL_COMPONENT <= _TRIES``); ``centres`` and
    ``dist`` of every box of the paving."""
    out: dict[int, np.ndarray] = {}
    for comps, sel in by_size(groups, SMALL_COMPONENT):
        pick = np.lexsort((dist[sel], ~paving.inside[sel]), axis=1)
        q = np.take_along_axis(centres[sel], pick[..., None], axis=1)
        q[..., 2] = np.mod(q[..., 2], TWO_PI)
        out.update(zip(comps.tolist(), q, strict=True))
    return out


def _representatives(
    facets: np.ndarray,
    scan: Scan,
    means: np.ndarray,
    candidates: list[np.ndarray],
    need: int,
    grid: FacetGrid | None,
    per_call: int,
    jobs: int = 1,
    engine_name: str = "auto",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A feasible pose per component: its weighted centre, else the first of its candidates that is.

    The poses of many components are checked in one call (``per_call`` poses at
    most); candidates go in rounds of as many per component as one call holds,
    so that a large map, where one call checks one pose, still stops at the
    first feasible one.

    Returns
    -------
    poses, facet, consistent, feasible
        ``(k, 3)``, ``(k, n)``, ``(k, n)``, ``(k,)``; a component with no
        feasible pose keeps its weighted centre and the matching there.
    """
    facet, ok = explain_poses(facets, scan, means, grid, per_call, jobs, engine_name)
    poses = means.copy()
    feasible = ok.sum(axis=1) >= need
    todo = np.flatnonzero(~feasible)
    per_round = max(1, min(_TRIES, per_call))
    first = 0
    while len(todo) and first < _TRIES:
        trial = [candidates[k][first : first + per_round] for k in todo]
        sizes = np.array([len(t) for t in trial])
        if not sizes.sum():
            break
        f, o = explain_poses(facets, scan, np.concatenate(trial), grid, per_call, jobs, engine_name)
        good = o.sum(axis=1) >= need
        ends = np.cumsum(sizes)
        left = []
        for k, t, end in zip(todo, trial, ends, strict=True):
            hits = np.flatnonzero(good[end - len(t) : end])
            if len(hits):
                j = end - len(t) + hits[0]
                poses[k], facet[k], ok[k], feasible[k] = t[hits[0]], f[j], o[j], True
            elif first + per_round < len(candidates[k]):
                left.append(k)
        todo = np.array(left, dtype=np.int64)
        first += per_round
    return poses, facet, ok, feasible


def find_hypotheses(
    paving: Paving,
    facets: np.ndarray,
    scan: Scan,
    outliers: int,
    labels: np.ndarray | None = None,
    deadline: float | None = None,
    progress: Callable[[HypothesisProgress], None] | None = None,
    started: float | None = None,
    jobs: int = 1,
    engine_name: str = "auto",
) -> tuple[list[Hypothesis], np.ndarray]:
    """Split the paving into hypotheses and explain the readings at each.

    Parameters
    ----------
    paving, facets, scan, outliers
        The paving, the facets and readings it was solved with, and ``n_o``.
    labels
        ``(k,)`` integers from 0 grouping the boxes instead of their connected
        components (a tracker joins parts that lie within a cell).
    deadline
        A :func:`time.perf_counter` value: components not refined by then
        (largest first) are returned ``cut``, with exact bounds and volumes but
        no checked pose or matching. ``None``: refine them all.
    progress
        Called after each chunk of components refined.
    started
        The :func:`time.perf_counter` value progress times count from (default: now).
    jobs
        Threads for the connected components and the point checks (the hypotheses do not
        depend on it).
    engine_name
        The point checks' engine (:attr:`~localizer.ranges.options.SiviaOptions.engine`): the
        compiled core's or numpy's, the same hypotheses.

    Returns
    -------
    hypotheses, labels
        Hypotheses ordered by decreasing volume, and ``(k,)`` the hypothesis
        index of each box of the paving.
    """
    t0 = time.perf_counter() if started is None else started
    boxes = paving.boxes
    if len(boxes) == 0:
        return [], np.zeros(0, dtype=np.int64)
    if labels is None:
        labels = label_touching(boxes, paving.periodic, jobs=jobs)
    else:
        labels = np.asarray(labels, dtype=np.int64)
    vol = paving.volumes
    labels, groups = ranked_components(boxes, vol, labels)
    n_comp = len(groups)
    extents, means = component_extents(paving, vol, groups)
    # Every box's centre and distance from its component's centre, at once: elementwise, so each
    # component's numbers are the ones it alone would get, without a call per component.
    centres = box_centres(boxes)
    dist = _distance(centres, means[labels])
    small_candidates = _small_candidates(paving, groups, centres, dist)
    used = scan.has_return
    used_scan = scan.subset(used)
    need = int(used.sum()) - outliers
    # On large maps each reading looks only at the facets near its sector.
    grid = FacetGrid.build(facets, _GRID_CELL) if len(facets) >= POINTCHECK_GRID_FROM_FACETS else None
    per_call = poses_per_call(pairs_per_pose(facets, used_scan, grid))
    chunk = max(1, min(_CHUNK, per_call // (_TRIES + 1)))
    hyps: list[Hypothesis] = []
    for c0 in range(0, n_comp, chunk):
        if deadline is not None and time.perf_counter() > deadline:
            hyps += [
                Hypothesis(
                    means[c],
                    **vars(extents[c]),
                    facet=np.full(len(scan), -1),
                    consistent=np.zeros(len(scan), dtype=bool),
                    pose_feasible=None,
                    centre=means[c],
                    cut=True,
                )
                for c in range(c0, n_comp)
            ]
            break
        comps = range(c0, min(c0 + chunk, n_comp))
        cands = [
            small_candidates[c]
            if c in small_candidates
            else _candidates(centres[groups[c]], paving.inside[groups[c]], dist[groups[c]])
            for c in comps
        ]
        poses, f_used, ok_used, feasible = _representatives(
            facets, used_scan, means[c0 : comps.stop], cands, need, grid, per_call, jobs, engine_name
        )
        for k, c in enumerate(comps):
            facet = np.full(len(scan), -1)
            consistent = np.zeros(len(scan), dtype=bool)
            facet[used] = f_used[k]
            consistent[used] = ok_used[k]
            hyps.append(
                Hypothesis(
                    poses[k],
                    **vars(extents[c]),
                    facet=facet,
                    consistent=consistent,
                    pose_feasible=bool(feasible[k]),
                    centre=means[c],
                )
            )
        if progress is not None:
            progress(HypothesisProgress(len(hyps), n_comp, time.perf_counter() - t0))
    return hyps, labels


def ranked_components(
    boxes: np.ndarray, vol: np.ndarray, labels: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Components renumbered by decreasing volume (ties: leftmost first), and each one's boxes.

    Returns
    -------
    labels, groups
        ``(k,)`` the new component number of each box, and per component (in that order)
        the indices of its boxes, ascending.

    Examples
    --------
    >>> b = np.array([[0.0, 1, 0, 1, 0, 1], [5, 7, 0, 1, 0, 1], [1, 2, 0, 1, 0, 1]])
    >>> labels, groups = ranked_components(b, np.array([1.0, 3.0, 1.0]), np.array([0, 1, 0]))
    >>> labels.tolist(), [g.tolist() for g in groups]
    ([1, 0, 1], [[1], [0, 2]])
    """
    n_comp = int(labels.max()) + 1
    comp_vol = np.bincount(labels, weights=vol, minlength=n_comp)
    # Each component's leftmost x from its boxes in label order (np.minimum.at took 44 ms on
    # 752,047 boxes); a label no box has keeps +inf.
    by_label, cuts = _by_label(labels, n_comp)
    first_x = np.full(n_comp, np.inf)
    some = cuts[1:] > cuts[:-1]
    first_x[some] = np.minimum.reduceat(np.take(boxes[:, 0], by_label), cuts[:-1][some])
    order = np.lexsort((first_x, -comp_vol))
    rank = np.empty(n_comp, dtype=np.int64)
    rank[order] = np.arange(n_comp)
    # The groups in their new order are the groups of the sort above, reordered.
    return rank[labels], [by_label[cuts[c] : cuts[c + 1]] for c in order.tolist()]


def _by_label(labels: np.ndarray, n_comp: int) -> tuple[np.ndarray, np.ndarray]:
    """The boxes by label, ascending within a label (a stable sort), and where each label starts
    ``(n_comp + 1,)``. Labels below 2^16 are sorted as 16-bit integers: numpy's stable sort of
    those is a radix sort, the same order in a third of the time."""
    keys = labels.astype(np.uint16) if n_comp <= 1 << 16 else labels
    by_label = np.argsort(keys, kind="stable")
    return by_label, np.searchsorted(np.take(labels, by_label), np.arange(n_comp + 1))
