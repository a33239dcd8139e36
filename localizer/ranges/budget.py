"""Memory bounds of a range localization, settled before the solver starts.

The solver holds, per batch of boxes, one record per (box, beam) pair and one
per (box, beam, facet) test still open; with the distance field it also holds
a grid over the map; the boxes waiting to be bisected keep their open tests.
:func:`plan` picks batch sizes that keep all of these within
:data:`MEMORY_BUDGET` whatever the scan, and refuses (one line, exit 2) the
few problems whose first box or distance field alone would not fit, after
leaving out the facets that no beam can reach from the search domain.

The per-item figures are peak resident bytes measured on the solver (see
``tests/test_resources.py``, which checks the bound on worst cases); the bytes
per open test depend on the engine (:func:`bytes_per_test`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from localizer.core.scan import Scan
from localizer.errors import InputError, OptionError
from localizer.ranges.engine import resolve_engine
from localizer.ranges.options import BATCHES_AT_ONCE, SiviaOptions, field_step, uses_field, uses_lazy

#: Peak memory a run may use (bytes), all included.
MEMORY_BUDGET = 3 * 2**30
# Measured peaks, with margin: bytes per open (box, beam, facet) test in a
# batch, per (box, beam) pair, per point of the distance field.
_BYTES_PER_TEST = 1800
# The compiled engine evaluates a batch in one kernel call without numpy's per-test
# temporaries: on the same run (60 beams, office map, batches of 868k tests) the peak
# grew by 227 bytes per test against numpy's 622; with a wider margin than numpy's:
_BYTES_PER_TEST_COMPILED = 800
_BYTES_PER_PAIR = 400
_BYTES_PER_FIELD_POINT = 100
# Bytes a box waiting in the frontier holds per open test (its facet, beam, box and
# kind indices) and per beam (its decisions).
_BYTES_PER_OPEN_TEST = 25
_BYTES_PER_DECISION = 4
# Parts of the budget for the batch evaluated and for the frontier waiting (the
# rest: kept boxes, components, outputs, the map).
_BATCH_SHARE = 0.4
_STACK_SHARE = 0.3


class TooManyTestsError(InputError):
    """A scan too large for the map within the budget (the caller names the scan file)."""


@dataclass(frozen=True)
class SolvePlan:
    """What the solver gets: the facets it needs and options that fit the budget.

    Attributes
    ----------
    facet_index
        ``(m',)`` rows of the map's facets passed to the solver (all, unless
        some cannot matter from the search domain and memory required it).
    options
        The options, batch sizes capped.
    """

    facet_index: np.ndarray
    options: SiviaOptions


def _field_points(facets: np.ndarray) -> float:
    """Points of the solver's distance field over ``facets`` (its step rule: :func:`field_step`)."""
    dx = float(np.ptp(facets[:, 0::2])) if len(facets) else 0.0
    dy = float(np.ptp(facets[:, 1::2])) if len(facets) else 0.0
    step = field_step(facets) if len(facets) else field_step(np.zeros((1, 4)))
    return (dx / step + 3) * (dy / step + 3)


def _reach(scan: Scan, options: SiviaOptions) -> float:
    """How far from the robot's centre any beam can see a facet (m)."""
    ranges = np.where(scan.has_return, scan.ranges + np.nan_to_num(scan.range_errors), 0.0)
    far = float(ranges.max()) if len(ranges) else 0.0
    rmax = scan.range_max if scan.range_max is not None else options.range_max
    if options.model == "cone" and rmax is not None:
        far = max(far, float(rmax))
    mount = float(np.hypot(scan.mounts[:, 0], scan.mounts[:, 1]).max()) if len(scan) else 0.0
    return far + mount + 1e-6


def facets_in_reach(facets: np.ndarray, domain: np.ndarray, reach: float) -> np.ndarray:
    """Rows of the facets whose bounding box comes within ``reach`` of the domain's ``(x, y)`` box.

    A facet farther than that is outside every beam's sector for every pose of
    the domain: leaving it out changes no decision of the solver.

    Examples
    --------
    >>> f = np.array([[0.0, 0, 1, 0], [50, 50, 51, 50]])
    >>> facets_in_reach(f, np.array([0, 1, 0, 1, 0, 6.3]), 5.0).tolist()
    [0]
    """
    x0, x1, y0, y1 = domain[0] - reach, domain[1] + reach, domain[2] - reach, domain[3] + reach
    fx0, fx1 = np.minimum(facets[:, 0], facets[:, 2]), np.maximum(facets[:, 0], facets[:, 2])
    fy0, fy1 = np.minimum(facets[:, 1], facets[:, 3]), np.maximum(facets[:, 1], facets[:, 3])
    return np.flatnonzero((fx1 >= x0) & (fx0 <= x1) & (fy1 >= y0) & (fy0 <= y1))


def _densest_disc(facets: np.ndarray, radius: float) -> int:
    """An upper bound on the facets a disc of ``radius`` can meet (counted on a grid of 2·radius)."""
    if not len(facets):
        return 0
    cell = 2.0 * radius
    lo = np.floor(np.minimum(facets[:, :2], facets[:, 2:]) / cell).astype(np.int64)
    hi = np.floor(np.maximum(facets[:, :2], facets[:, 2:]) / cell).astype(np.int64)
    # A disc meets at most 2 x 2 cells; a facet is counted in every cell of its bounding box.
    spans = (hi - lo + 1).prod(axis=1)
    if spans.max() > 64:  # long facets: count each everywhere, a coarse but safe bound
        return len(facets)
    rows = np.repeat(np.arange(len(facets)), spans)
    local = np.arange(len(rows)) - np.repeat(np.cumsum(spans) - spans, spans)
    w = (hi - lo + 1)[rows, 0]
    cx, cy = lo[rows, 0] + local % w, lo[rows, 1] + local // w
    _, counts = np.unique(np.stack([cx, cy], axis=1), axis=0, return_counts=True)
    return int(min(len(facets), 4 * counts.max()))


def plan(facets: np.ndarray, scan: Scan, domain: np.ndarray, options: SiviaOptions) -> SolvePlan:
    """Batch sizes within :data:`MEMORY_BUDGET`, and the facets to solve with.

    Raises
    ------
    TooManyTestsError
        If even one box would not fit: too many readings for the map.
    InputError
        If the map's distance field would not fit: a map too wide within reach
        of the domain (give a smaller search domain).
    """
    n = max(int(scan.has_return.sum()) if options.model == "sector" else len(scan), 1)
    batch_bytes = _BATCH_SHARE * MEMORY_BUDGET
    per_test = bytes_per_test(options.engine)
    index = np.arange(len(facets))
    use_field = uses_field(options, len(facets))
    if use_field and _field_points(facets) * _BYTES_PER_FIELD_POINT > MEMORY_BUDGET / 2:
        # Only the facets a beam can reach from the domain: the field then spans less.
        index = facets_in_reach(facets, domain, _reach(scan, options))
        if _field_points(facets[index]) * _BYTES_PER_FIELD_POINT > MEMORY_BUDGET / 2:
            dx, dy = np.ptp(facets[index, 0::2]), np.ptp(facets[index, 1::2])
            raise OptionError(
                f"the map spans {dx:.0f} m x {dy:.0f} m within reach of the search domain: too wide for "
                f"the solver's memory budget ({MEMORY_BUDGET / 2**30:g} GiB); give a smaller search domain "
                "or crop the map",
                "domain",
            )
    m = len(index)
    lazy = uses_lazy(options, m)
    # The tests of one box are evaluated together: the first box holds n x m of them, or, when
    # candidates are listed lazily, n x the facets of the densest disc.
    per_box = n * (_densest_disc(facets[index], options.enum_radius) if lazy else m)
    if per_box * per_test > batch_bytes:
        raise TooManyTestsError(
            f"{n} readings x {m if not lazy else 'up to ' + str(per_box // n)} facets = {per_box} tests "
            f"for one box: more than the memory budget allows ({int(batch_bytes / per_test)}); "
            "use fewer readings (subsample the scan)",
        )
    # The frontier keeps up to BATCHES_AT_ONCE batches per bisection level (the compiled engine
    # takes that many off its stack at a time, the numpy engine one), each box with its decisions
    # and open tests: each batch gets its share, counted on what it holds. (A box deep in the
    # search holds a few of the tests the first box held: bounding every box by the first one's
    # made batches of 16 boxes on ACES, and 7-10 % more time than these.) The same share on
    # both engines, so the same batches.
    depth = _depth(domain, options)
    share = _STACK_SHARE * MEMORY_BUDGET / (depth * BATCHES_AT_ONCE)
    opts = replace(
        options,
        batch_boxes=int(max(16, min(options.batch_boxes, batch_bytes / (_BYTES_PER_PAIR * n)))),
        batch_triples=int(min(options.batch_triples, batch_bytes / per_test)),
        frontier_bytes=int(min(options.frontier_bytes, share)),
    )
    return SolvePlan(index, opts)


def frontier_bytes(boxes: int, beams: int, tests: int) -> int:
    """Bytes ``boxes`` boxes of ``beams`` beams with ``tests`` open tests in all hold while they wait
    in the solver's frontier (their decisions and their tests' indices)."""
    return boxes * beams * _BYTES_PER_DECISION + tests * _BYTES_PER_OPEN_TEST


def bytes_per_test(engine: str) -> int:
    """Peak bytes per open test of a batch on the engine that ``engine`` resolves to (with margin)."""
    return _BYTES_PER_TEST_COMPILED if resolve_engine(engine) == "compiled" else _BYTES_PER_TEST


def _depth(domain: np.ndarray, options: SiviaOptions) -> int:
    """Bisection levels from the domain down to the precision (the frontier's depth)."""
    widths = np.asarray(domain[1::2], dtype=float) - np.asarray(domain[0::2], dtype=float)
    eps = np.array([options.eps, options.eps, options.eps_theta])
    return int(np.sum(np.ceil(np.log2(np.maximum(widths / eps, 1.0))))) + 1
