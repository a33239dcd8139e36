"""The set-membership observer: predict, regrid, correct, per scan (METHOD.md §4).

State ``X_k``: the boxes (inside ∪ boundary) after scan ``k``. Each new scan:
the boxes are mapped through the odometry increments with their error bounds
(:mod:`predict`), snapped onto grid cells (:mod:`regrid`), and the set
inversion of the step's observation runs from those cells (the correction:
SIVIA on a range scan, the bearing-set paver on landmark sightings, see
:mod:`correct`). A step whose sightings constrain nothing (none seen, or no
more than ``n_o``) keeps the prediction as its set, all boundary, and neither
counts as bad nor ends a run of bad scans. A correction that comes out empty is a bad
scan: up to ``bad_scans`` in a row keep the prediction (status ``skipped``);
one more and the robot is ``lost``, and then, unless re-localization is off,
global localization on the current scan starts afresh (``relocalized``).

The guarantee: if every odometry and range (or bearing) bound held (with at
most ``n_o`` wrong readings per scan), the true pose is in ``X_k`` at every step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from localizer.core.bounds import Domain, OutlierAllowance
from localizer.core.map import Map
from localizer.ranges.options import SiviaOptions
from localizer.ranges.paving import Paving
from localizer.ranges.pipeline import search_domain
from localizer.tracking.correct import AnyHypothesis, Correction, Observation, corrector_for
from localizer.tracking.defaults import TRACK_EPS, TRACK_EPS_THETA, TRACK_MAX_READINGS
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep
from localizer.tracking.predict import predict_through
from localizer.tracking.regrid import FULL_TURN_HI, Grid, box_keys, cell_boxes, regrid
from localizer.tracking.source import TrackStep

#: The solver options of a tracker's corrections by default.
TRACK_SOLVER = SiviaOptions(eps=TRACK_EPS, eps_theta=TRACK_EPS_THETA)

TRACKING, AMBIGUOUS, SKIPPED, LOST, RELOCALIZED = "tracking", "ambiguous", "skipped", "lost", "relocalized"


@dataclass(frozen=True)
class InitialRegion:
    """A known start region: ``|x − x0|, |y − y0| ≤ radius`` and ``|θ − θ0| ≤ theta_radius``."""

    pose: tuple[float, float, float]
    radius: float
    theta_radius: float

    def box(self) -> np.ndarray:
        """The ``(6,)`` box of the region (heading not wrapped)."""
        x, y, t = self.pose
        r, a = self.radius, self.theta_radius
        return np.array([x - r, x + r, y - r, y + r, t - a, t + a], dtype=float)


@dataclass(frozen=True)
class TrackOptions:
    """Everything the observer needs besides the map and the steps.

    Attributes
    ----------
    sivia
        Solver options of each correction (precision, model, budgets);
        their ``outliers`` is used unless ``outliers`` is given here. A
        bearing correction uses their ``eps``, ``eps_theta``, ``max_boxes`` and ``time_limit``.
    odometry
        Error bounds of the increments.
    outliers
        ``n_o`` of each scan, as a count or a share of its readings used (of its
        sightings, for landmark bearings); ``None``: the solver's.
    domain
        Search domain (default: the map's bounds, full turn).
    init
        Known start region; ``None`` for global localization on the first scan.
    bad_scans
        ``K``: consecutive empty corrections allowed before the robot is lost.
    relocalize
        Re-initialize by global localization once lost (off: stop there).
    cell_xy, cell_theta
        Grid cell size of the prediction (default: 4 ``eps`` and 4 ``eps_theta``).
    max_cells
        Bound on the predicted cells; the grid is coarsened to keep it.
    max_readings
        Readings of a range scan used per correction, evenly spaced (``None``: all).

    The defaults (:mod:`~localizer.tracking.defaults`) are a tracker's: a
    coarser precision than one localization's, at most 180 readings a scan.
    """

    sivia: SiviaOptions = field(default_factory=lambda: TRACK_SOLVER)
    odometry: OdometryErrorModel = field(default_factory=OdometryErrorModel)
    outliers: OutlierAllowance | None = None
    domain: Domain | None = None
    init: InitialRegion | None = None
    bad_scans: int = 2
    relocalize: bool = True
    cell_xy: float | None = None
    cell_theta: float | None = None
    max_cells: int = 20_000
    max_readings: int | None = TRACK_MAX_READINGS


@dataclass(frozen=True)
class TrackRecord:
    """What the observer says after one scan.

    Attributes
    ----------
    step
        The input step.
    status
        ``tracking``, ``ambiguous``, ``skipped``, ``lost`` or ``relocalized``.
    boxes
        ``(k, 6)`` the state set after this scan (for ``skipped``, the prediction kept).
    inside
        ``(k,)`` which boxes are proven feasible.
    hypotheses, labels
        Components of the set and each box's component (none for ``skipped`` and ``lost``).
    predicted_cells
        Cells SIVIA started from (0 for a global localization).
    complete
        Whether the correction refined every box to the precision.
    outliers
        ``n_o`` used for this scan.
    time_s
        Wall time of the step.
    unexplained
        Per hypothesis, the readings its pose does not explain (its outliers).
    """

    step: TrackStep
    status: str
    boxes: np.ndarray
    inside: np.ndarray
    hypotheses: list[AnyHypothesis]
    labels: np.ndarray
    predicted_cells: int
    complete: bool
    outliers: int
    time_s: float
    unexplained: tuple[tuple[int, ...], ...] = ()

    @property
    def volume(self) -> float:
        """Volume of the set (m²·rad)."""
        b = self.boxes
        return float(((b[:, 1] - b[:, 0]) * (b[:, 3] - b[:, 2]) * (b[:, 5] - b[:, 4])).sum())

    def covers(self, pose: tuple[float, float, float]) -> bool:
        """Whether ``pose`` lies in the set (heading modulo a full turn)."""
        return bool(as_paving(self.boxes, self.inside).contains(np.array([pose]))[0])

    def distance(self, pose: tuple[float, float, float]) -> float:
        """Distance (m) from the position of ``pose`` to the set projected on ``x, y`` (``inf`` if empty)."""
        b = self.boxes
        if len(b) == 0:
            return math.inf
        dx = np.maximum(np.maximum(b[:, 0] - pose[0], pose[0] - b[:, 1]), 0.0)
        dy = np.maximum(np.maximum(b[:, 2] - pose[1], pose[1] - b[:, 3]), 0.0)
        return float(np.hypot(dx, dy).min())


def join_labels(boxes: np.ndarray, grid: Grid) -> np.ndarray:
    """Labels of the groups of boxes that share a grid cell, transitively.

    Parts of one set a few ``eps`` apart (a fragmented boundary) then count
    as one hypothesis; parts more than a cell apart stay apart.
    """
    k = len(boxes)
    if k == 0:
        return np.zeros(0, dtype=np.int64)
    owner, keys = box_keys(boxes, grid)
    _, cell = np.unique(keys, return_inverse=True)
    label = np.arange(k, dtype=np.int64)
    while True:
        cell_min = np.full(int(cell.max()) + 1, k, dtype=np.int64)
        np.minimum.at(cell_min, cell, label[owner])
        new = label.copy()
        np.minimum.at(new, owner, cell_min[cell])
        new = new[new]  # pointer jumping: follow the chain to its root
        if np.array_equal(new, label):
            break
        label = new
    _, dense = np.unique(label, return_inverse=True)
    return dense.astype(np.int64)


def as_paving(boxes: np.ndarray, inside: np.ndarray) -> Paving:
    """A paving of state boxes (headings in ``[0, 2π]``), for its containment test."""
    return Paving(boxes, inside, np.array([0, 0, 0, 0, 0.0, FULL_TURN_HI]), periodic=True)


class Observer:
    """Set observer over one map; feed it steps in order with :meth:`update`.

    Parameters
    ----------
    m
        The map.
    options
        Bounds, precision, initialization and the bad-scan policy.
    """

    def __init__(self, m: Map, options: TrackOptions | None = None):
        self.map = m
        self.options = opt = options or TrackOptions()
        self.domain = search_domain(m, opt.domain)
        cxy = opt.cell_xy if opt.cell_xy is not None else 4 * opt.sivia.eps
        ct = opt.cell_theta if opt.cell_theta is not None else 4 * opt.sivia.eps_theta
        self.grid = Grid.over(self.domain, cxy, ct)
        self.boxes: np.ndarray | None = None  # None: no set (start, or lost)
        self.inside = np.zeros(0, dtype=bool)
        self.bad = 0
        self.started = False
        self.stopped = False
        self.status: str | None = None  # of the last step that produced a set
        # Increments since the set in ``boxes``, over steps that constrained nothing.
        self.pending: tuple[OdometryStep, ...] = ()

    def _solve(self, observation: Observation, start: np.ndarray | None) -> Correction:
        opt = self.options
        fix = corrector_for(
            observation,
            self.map,
            opt.sivia,
            opt.outliers,
            self.domain,
            lambda b: join_labels(b, self.grid),
            opt.max_readings,
        )
        return fix.correct(observation, start)

    def predict(self, boxes: np.ndarray, step: TrackStep) -> np.ndarray:
        """The predicted cells ``(K, 6)`` from ``boxes`` through the step's odometry.

        After steps that constrained nothing, the prediction runs from the last
        corrected set through their increments too, snapped once: snapping at
        each of them would grow the set by up to a cell per step.
        """
        pred = predict_through(boxes, (*self.pending, *step.odometry), self.options.odometry)
        keys, grid = regrid(pred, self.grid, self.options.max_cells)
        return cell_boxes(keys, grid)

    def _record(
        self, step: TrackStep, status: str | None, res: Correction, cells: int, t0: float
    ) -> TrackRecord:
        hyps = res.hypotheses
        if status is None:
            status = TRACKING if len(hyps) == 1 else AMBIGUOUS
        self.boxes, self.inside, self.pending = res.paving.boxes, res.paving.inside, ()
        self.status = status
        return TrackRecord(
            step,
            status,
            self.boxes,
            self.inside,
            hyps,
            res.labels,
            cells,
            res.paving.complete,
            res.outliers,
            time.perf_counter() - t0,
            res.unexplained,
        )

    def _empty(self, step: TrackStep, status: str, boxes: np.ndarray, cells: int, n_o: int, t0: float):
        return TrackRecord(
            step,
            status,
            boxes,
            np.zeros(len(boxes), bool),
            [],
            np.zeros(len(boxes), np.int64),
            cells,
            True,
            n_o,
            time.perf_counter() - t0,
        )

    def _predicted_only(self, step: TrackStep, res: Correction, cells: int, t0: float) -> TrackRecord:
        """A step whose observation constrains nothing: the prediction is the set, the status unchanged.

        The bad-scan count is neither raised nor reset; after a ``relocalized``
        step the status follows the hypotheses' count.
        """
        boxes, inside, pending = self.boxes, self.inside, (*self.pending, *step.odometry)
        if self.bad:
            rec = self._empty(step, SKIPPED, res.paving.boxes, cells, res.outliers, t0)
        else:
            keep = self.status if self.status in (TRACKING, AMBIGUOUS) else None
            rec = self._record(step, keep, res, cells, t0)
        # The record shows the prediction; the state stays the last corrected set.
        self.boxes, self.inside, self.pending = boxes, inside, pending
        return rec

    def update(self, step: TrackStep) -> TrackRecord:
        """Process one step and return what is known after it."""
        t0 = time.perf_counter()
        opt = self.options
        first = not self.started
        self.started = True
        if self.boxes is None:
            start = None
            if first and opt.init is not None:
                keys, grid = regrid(opt.init.box()[None, :], self.grid, opt.max_cells)
                start = cell_boxes(keys, grid)
            res = self._solve(step.observation, start)
            n_cells = 0 if start is None else len(start)
            if not res.constrained and not first:
                # Nothing to re-localize with: still lost.
                return self._empty(step, LOST, np.zeros((0, 6)), 0, res.outliers, t0)
            if not res.constrained and start is None:
                # A global start that saw nothing: the whole domain, not one place found.
                return self._record(step, AMBIGUOUS, res, n_cells, t0)
            if not res.hypotheses:
                return self._empty(step, LOST, np.zeros((0, 6)), 0, res.outliers, t0)
            self.bad = 0
            return self._record(step, None if first else RELOCALIZED, res, n_cells, t0)
        cells = self.predict(self.boxes, step)
        res = self._solve(step.observation, cells) if len(cells) else None
        if res is not None and not res.constrained:
            return self._predicted_only(step, res, len(cells), t0)
        if res is not None and res.hypotheses:
            self.bad = 0
            return self._record(step, None, res, len(cells), t0)
        n_o = 0 if res is None else res.outliers
        self.bad += 1
        if self.bad <= opt.bad_scans and len(cells):
            self.boxes, self.inside, self.pending = cells, np.zeros(len(cells), bool), ()
            return self._empty(step, SKIPPED, cells, len(cells), n_o, t0)
        self.boxes, self.pending = None, ()
        if not opt.relocalize:
            self.stopped = True
            return self._empty(step, LOST, np.zeros((0, 6)), len(cells), n_o, t0)
        res = self._solve(step.observation, None)
        if not res.constrained or not res.hypotheses:
            return self._empty(step, LOST, np.zeros((0, 6)), len(cells), res.outliers, t0)
        self.bad = 0
        return self._record(step, RELOCALIZED, res, len(cells), t0)


def track(m: Map, steps: Iterable[TrackStep], options: TrackOptions | None = None) -> Iterator[TrackRecord]:
    """Run the observer over ``steps``; stops after ``lost`` when re-localization is off."""
    obs = Observer(m, options)
    for step in steps:
        rec = obs.update(step)
        yield rec
        if obs.stopped:
            return
