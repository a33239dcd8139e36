"""Set inversion for bearings: every pose consistent with all but ``n_o`` measurements.

SIVIA over boxes of poses ``(x, y, θ)``, vectorised over the boxes of a batch
(METHOD.md §1.5, §3). For each box and measurement it keeps the landmarks that
may still explain the measurement (children inherit the list: a landmark that
never explains it over a box never does over a part of it) and the
measurements already decided. A box is *outside* when more than ``n_o``
measurements are certainly inconsistent, *inside* when at least ``n − n_o``
are certainly consistent, and is bisected along its widest dimension
(``ε`` and ``ε_θ`` counted alike) otherwise, until it is narrower than the
precision. Stopped early by a budget, the frontier is kept as boundary: the
result is still an outer approximation, flagged incomplete.

The paving guarantees ``inside ⊆ Q ⊆ inside ∪ boundary`` where ``Q`` is the
set of poses at which at least ``n − n_o`` measurements are explained.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from localizer.bearings.constraints import BearingConstraints, pair_tests, views
from localizer.core.angles import TWO_PI
from localizer.errors import OptionError
from localizer.ranges.paving import Paving, SolveStats, sorted_paving

_OPEN, _YES, _NO = 0, 1, -1


@dataclass(frozen=True)
class SetOptions:
    """Precision, robustness and budgets of a bearing set inversion.

    Attributes
    ----------
    eps, eps_theta
        Boxes narrower than ``eps`` (m) in ``x`` and ``y`` and ``eps_theta`` (rad)
        in heading are not bisected.
    outliers
        ``n_o``: measurements allowed to be wrong (q-relaxed intersection).
    max_boxes
        Stop after evaluating this many boxes (the result is then incomplete).
    time_limit
        Stop after this many seconds (``None``: no limit).
    batch
        Boxes evaluated together (memory follows ``batch × N × K``).
    """

    eps: float = 0.02
    eps_theta: float = math.radians(1.0)
    outliers: int = 0
    max_boxes: int = 5_000_000
    time_limit: float | None = None
    batch: int = 8192

    def __post_init__(self) -> None:
        if not self.eps > 0:
            raise OptionError("the precision must be positive", "eps")
        if not self.eps_theta > 0:
            raise OptionError("the heading precision must be positive", "eps_theta")
        if self.outliers < 0:
            raise OptionError("the outlier allowance must not be negative", "outliers")
        if self.max_boxes < 1:
            raise OptionError("the box budget must be at least 1", "max_boxes")


@dataclass
class _Frontier:
    """Boxes still to evaluate, with what their parents decided."""

    boxes: np.ndarray
    status: np.ndarray  # (B, N) int8: open, certainly consistent, certainly inconsistent
    cand: np.ndarray  # (B, N, K) bool: landmarks that may still explain each measurement
    depth: np.ndarray


def _decide(c: BearingConstraints, f: _Frontier, with_dist: bool) -> tuple[np.ndarray, int]:
    """Update ``f.status``/``f.cand`` in place; return the per-box open mask and the tests run."""
    open_ = f.status == _OPEN
    b, i, k = np.nonzero(f.cand & open_[:, :, None])
    if len(b) == 0:
        return open_, 0
    v = views(f.boxes, c.landmarks, with_dist)
    never, always = pair_tests(c, v, b, i, k)
    f.cand[b[never], i[never], k[never]] = False
    proved = np.zeros(open_.shape, dtype=bool)
    proved[b[always], i[always]] = True
    f.status[open_ & proved] = _YES
    f.status[open_ & ~proved & ~f.cand.any(axis=2)] = _NO
    return f.status == _OPEN, len(b)


def pave_bearings(
    c: BearingConstraints,
    domain: np.ndarray,
    options: SetOptions | None = None,
    start_boxes: np.ndarray | None = None,
) -> Paving:
    """Pave the poses consistent with the measurements ``c`` over the search box ``domain``.

    Parameters
    ----------
    c
        The measurements and their candidate landmarks.
    domain
        ``(6,)`` search box ``x_lo, x_hi, y_lo, y_hi, theta_lo, theta_hi``.
    options
        Precision, outlier allowance and budgets.
    start_boxes
        ``(k, 6)`` boxes to start from instead of ``domain`` (a tracker's
        predicted cells), as for :func:`localizer.ranges.solver.sivia`: the
        paving then brackets ``Q ∩ ⋃ start_boxes``; ``domain`` still fixes the
        heading convention of the result. They count against ``max_boxes`` as
        they are evaluated.

    Returns
    -------
    Paving
        Boxes sorted by their bounds (the result does not depend on the batch size).

    Examples
    --------
    >>> lm = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0]])
    >>> pose = np.array([0.5, -0.5, 0.3])
    >>> beta = np.arctan2(lm[:, 1] - pose[1], lm[:, 0] - pose[0]) - pose[2]
    >>> c = BearingConstraints.build(lm, beta, np.radians(1.0), np.arange(3))
    >>> p = pave_bearings(c, np.array([-2.0, 2.0, -2.0, 2.0, 0.0, 2 * np.pi]), SetOptions(eps=0.05))
    >>> bool(p.contains(pose)[0]), p.complete, p.outer_volume < 0.05
    (True, True, True)
    """
    opts = options or SetOptions()
    dom = np.asarray(domain, dtype=float).reshape(6)
    n, kk = len(c), len(c.landmarks)
    n_o = opts.outliers
    with_dist = bool(np.isfinite(c.ranges).any())
    scale = np.array([opts.eps, opts.eps, opts.eps_theta])
    t0 = time.perf_counter()
    roots = dom[None, :].copy() if start_boxes is None else np.array(start_boxes, dtype=float).reshape(-1, 6)
    k0 = len(roots)
    stack: list[_Frontier] = []
    if k0:
        stack.append(
            _Frontier(
                roots,
                np.zeros((k0, n), dtype=np.int8),
                np.broadcast_to(c.candidates.reshape(1, n, kk), (k0, n, kk)).copy(),
                np.zeros(k0, dtype=np.int64),
            )
        )
    kept_boxes: list[np.ndarray] = []
    kept_inside: list[np.ndarray] = []
    processed = tests = max_depth = 0
    stop = "complete"
    while stack:
        f = stack.pop()
        if len(f.boxes) > opts.batch:
            # Depth first, one batch at a time: the frontier stays small.
            stack.append(
                _Frontier(
                    f.boxes[opts.batch :], f.status[opts.batch :], f.cand[opts.batch :], f.depth[opts.batch :]
                )
            )
            f = _Frontier(
                f.boxes[: opts.batch], f.status[: opts.batch], f.cand[: opts.batch], f.depth[: opts.batch]
            )
        if processed >= opts.max_boxes or (
            opts.time_limit is not None and time.perf_counter() - t0 > opts.time_limit
        ):
            stop = "max_boxes" if processed >= opts.max_boxes else "time_limit"
            kept_boxes.extend([f.boxes, *(g.boxes for g in stack)])
            kept_inside.extend([np.zeros(len(f.boxes), bool), *(np.zeros(len(g.boxes), bool) for g in stack)])
            break
        processed += len(f.boxes)
        max_depth = max(max_depth, int(f.depth.max()))
        _, ran = _decide(c, f, with_dist)
        tests += ran
        fails = (f.status == _NO).sum(axis=1)
        holds = (f.status == _YES).sum(axis=1)
        alive = fails <= n_o
        inside = alive & (holds >= n - n_o)
        undecided = alive & ~inside
        widths = (f.boxes[:, 1::2] - f.boxes[:, 0::2]) / scale
        small = widths.max(axis=1) <= 1.0
        final = inside | (undecided & small)
        kept_boxes.append(f.boxes[final])
        kept_inside.append(inside[final])
        split = np.flatnonzero(undecided & ~small)
        if len(split):
            stack.append(_bisect(f, split, widths[split]))
    boxes = np.concatenate(kept_boxes) if kept_boxes else np.zeros((0, 6))
    inside_all = np.concatenate(kept_inside) if kept_inside else np.zeros(0, bool)
    stats = SolveStats(processed, max_depth, time.perf_counter() - t0, stop, tests)
    return sorted_paving(Paving(boxes, inside_all, dom, bool(dom[5] - dom[4] >= TWO_PI), stats))


def _bisect(f: _Frontier, rows: np.ndarray, widths: np.ndarray) -> _Frontier:
    """Both halves of the boxes ``rows`` of ``f`` along their widest scaled dimension."""
    parent = f.boxes[rows]
    dim = np.argmax(widths, axis=1)
    r = np.arange(len(rows))
    lo_col, hi_col = 2 * dim, 2 * dim + 1
    mid = 0.5 * (parent[r, lo_col] + parent[r, hi_col])
    left, right = parent.copy(), parent.copy()
    left[r, hi_col] = mid
    right[r, lo_col] = mid
    twice = np.concatenate([rows, rows])
    return _Frontier(
        np.concatenate([left, right]),
        f.status[twice].copy(),
        f.cand[twice].copy(),
        f.depth[twice] + 1,
    )
