"""Options of a range localization, and the one place for the solver's size-dependent policies.

The memory planner (:mod:`localizer.ranges.budget`) sizes batches with the
same rules the solver follows, so each rule lives here once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Facets from which the distance field and disc bounds run before the facet tests.
FIELD_FROM_FACETS = 32
#: Facets from which candidates are listed lazily (needs the distance field).
LAZY_FROM_FACETS = 65
#: Facets from which the cell grid counts beams per cell (it cost more than it saved below).
CELLS_FROM_FACETS = 65
#: Facets from which a point check looks only at the facets near each sector.
POINTCHECK_GRID_FROM_FACETS = 65
#: Batches the solver takes off its stack at a time on the compiled core, which evaluates them on
#: two threads when it has more than one (the numpy engine takes one at a time). Fixed whatever the
#: threads, so that the order of the work, hence the paving, does not depend on them.
BATCHES_AT_ONCE = 16


def batches_at_once(engine: str) -> int:
    """Batches the solver takes off its stack at a time on ``engine`` (``"compiled"`` or ``"numpy"``).

    Either way the paving holds the same boxes; only their order differs.
    """
    return BATCHES_AT_ONCE if engine == "compiled" else 1


def field_step(facets: np.ndarray) -> float:
    """Grid step (m) of the distance field over ``facets``: 1/300 of the extent, within [0.05, 0.5].

    Examples
    --------
    >>> field_step(np.array([[0.0, 0.0, 60.0, 0.0]]))
    0.2
    """
    f = np.asarray(facets, dtype=float)
    extent = float(max(np.ptp(f[:, 0::2]), np.ptp(f[:, 1::2]), 1e-3))
    return min(max(extent / 300.0, 0.05), 0.5)


def uses_field(options: SiviaOptions, facets: int) -> bool:
    """Whether a run over ``facets`` facets uses the distance field."""
    return options.distance_field if options.distance_field is not None else facets >= FIELD_FROM_FACETS


def uses_lazy(options: SiviaOptions, facets: int) -> bool:
    """Whether a run over ``facets`` facets lists candidates lazily."""
    if not uses_field(options, facets):
        return False
    return options.lazy if options.lazy is not None else facets >= LAZY_FROM_FACETS


def uses_cells(options: SiviaOptions, facets: int) -> bool:
    """Whether a run over ``facets`` facets counts beams per cell."""
    return options.cells if options.cells is not None else facets >= CELLS_FROM_FACETS


@dataclass(frozen=True)
class SiviaOptions:
    """Precision, robustness and budgets of a run.

    Attributes
    ----------
    eps
        Precision in x and y (m): boxes narrower than this are not bisected.
    eps_theta
        Precision in heading (rad).
    outliers
        ``n_o``, the number of readings allowed to be wrong.
    model
        ``"sector"`` (an echo in the crown sector) or ``"cone"`` (the first echo:
        also no facet nearer than ``d − δ`` in the beam; readings with no return
        say that the beam is free up to the maximum range).
    range_max
        Maximum range for no-return readings in the cone model, where the scan
        does not give one; without either they constrain nothing.
    max_boxes
        Stop (with a valid, flagged outer approximation) after evaluating this many boxes.
    time_limit
        Stop after this many seconds, likewise; ``None`` for no limit.
    batch_boxes
        Boxes evaluated together; bounds memory with ``batch_triples``.
    batch_triples
        Beam × facet tests held at once.
    frontier_bytes
        Bytes the boxes of one batch may hold while they wait to be evaluated
        (their decisions and open tests, :func:`~localizer.ranges.budget.frontier_bytes`):
        a batch holding more is halved. The memory planner sets it.
    contract
        Shrink each triple's headings and positions to where its facet can
        answer, drop triples left with none, and shrink boxes in ``x, y, θ`` to
        where enough beams can hold before bisecting.
    inherit
        Children start from their parent's beam decisions and candidate facets
        (off: every child re-tests every beam against every facet).
    inside_test
        Try to prove boxes inside (off: an outer-only paving, every kept box boundary).
    distance_field
        Use the distance-field and disc bounds before the facet tests; ``None``
        decides by map size (:data:`FIELD_FROM_FACETS`).
    lazy
        List a beam's candidate facets only once the disc holding its sector
        over the box has a radius below ``enum_radius`` (the facets in that
        disc); before, only the distance field decides it. ``None``: on from
        :data:`LAZY_FROM_FACETS`. Needs the distance field.
    enum_radius
        Disc radius (m) below which candidates are listed, in lazy mode.
    cells
        Count the beams that can hold in each cell of a 4 × 4 × 4 grid over
        each box, drop the cells short of ``n − n_o``, and split boxes into
        the halves that keep cells, each with the candidates that reach it
        (off: plain bisection). Needs ``contract``. ``None``: on from
        :data:`CELLS_FROM_FACETS` (on the shipped examples of 5–38 facets its count cost more
        than it saved: 0.8–0.9× the time).
    engine
        ``"auto"``, ``"compiled"`` or ``"numpy"`` (:mod:`localizer.ranges.engine`):
        the same decisions either way, the compiled core faster.
    jobs
        Threads of the compiled core; ``None``: every core this process may use.
        The paving does not depend on it.
    """

    eps: float = 0.02
    eps_theta: float = math.radians(1.0)
    outliers: int = 0
    model: str = "sector"
    range_max: float | None = None
    max_boxes: int = 5_000_000
    time_limit: float | None = None
    batch_boxes: int = 65536
    batch_triples: int = 4_000_000
    frontier_bytes: int = 2**62
    contract: bool = True
    inherit: bool = True
    inside_test: bool = True
    distance_field: bool | None = None
    lazy: bool | None = None
    enum_radius: float = 4.0
    cells: bool | None = None
    engine: str = "auto"
    jobs: int | None = None


@dataclass(frozen=True)
class Progress:
    """What a progress callback receives after each batch."""

    boxes_processed: int
    frontier: int
    inside: int
    boundary: int
    elapsed_s: float
