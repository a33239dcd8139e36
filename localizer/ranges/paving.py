"""The result of a set inversion: a paving of pose space.

Boxes are stored as one ``(k, 6)`` array ``x_lo, x_hi, y_lo, y_hi, theta_lo, theta_hi``
with a parallel boolean array saying which are *inside* (every pose proven
feasible); the others are *boundary* (undecided at the requested precision).
Poses outside every box are proven infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from localizer.core.order import lex_order


@dataclass(frozen=True)
class SolveStats:
    """Figures of one run of the solver.

    Attributes
    ----------
    boxes_processed
        Boxes evaluated (the root and every child).
    max_depth
        Deepest bisection level reached.
    time_s
        Solver wall time in seconds.
    stop_reason
        ``"complete"``, ``"time_limit"``, ``"max_boxes"`` or ``"interrupted"``.
    pair_tests
        Beam × facet tests evaluated (a cost figure for benchmarks).
    """

    boxes_processed: int = 0
    max_depth: int = 0
    time_s: float = 0.0
    stop_reason: str = "complete"
    pair_tests: int = 0


@dataclass(frozen=True)
class Paving:
    """Boxes bracketing the feasible set: ``inside ⊆ Q ⊆ inside ∪ boundary``.

    Attributes
    ----------
    boxes
        ``(k, 6)`` array of ``x_lo, x_hi, y_lo, y_hi, theta_lo, theta_hi``.
    inside
        ``(k,)`` bool, ``True`` for boxes proven feasible.
    domain
        ``(6,)`` the search box, same layout.
    periodic
        Whether ``theta`` wraps (the domain covers a full turn).
    stats
        Run figures.
    """

    boxes: np.ndarray
    inside: np.ndarray
    domain: np.ndarray
    periodic: bool
    stats: SolveStats = field(default_factory=SolveStats)

    @property
    def complete(self) -> bool:
        """Whether every boundary box is at the requested precision."""
        return self.stats.stop_reason == "complete"

    @property
    def boundary(self) -> np.ndarray:
        """``(k,)`` bool, ``True`` for boundary boxes."""
        return ~self.inside

    @property
    def volumes(self) -> np.ndarray:
        """``(k,)`` box volumes in m²·rad."""
        b = self.boxes
        return (b[:, 1] - b[:, 0]) * (b[:, 3] - b[:, 2]) * (b[:, 5] - b[:, 4])

    @property
    def outer_volume(self) -> float:
        """Volume of inside ∪ boundary."""
        return float(self.volumes.sum())

    @property
    def inside_volume(self) -> float:
        """Volume of the inside boxes."""
        return float(self.volumes[self.inside].sum())

    def contains(self, poses: np.ndarray) -> np.ndarray:
        """Which poses ``(p, 3)`` lie in some box (headings taken modulo a full turn)."""
        poses = np.atleast_2d(np.asarray(poses, dtype=float))
        theta = self.domain[4] + np.mod(poses[:, 2] - self.domain[4], 2 * np.pi)
        out = np.zeros(len(poses), dtype=bool)
        b = self.boxes
        for start in range(0, len(b), 4096):
            c = b[start : start + 4096]
            hit = (
                (poses[:, None, 0] >= c[None, :, 0])
                & (poses[:, None, 0] <= c[None, :, 1])
                & (poses[:, None, 1] >= c[None, :, 2])
                & (poses[:, None, 1] <= c[None, :, 3])
                & (theta[:, None] >= c[None, :, 4])
                & (theta[:, None] <= c[None, :, 5])
            )
            out |= hit.any(axis=1)
        return out


def sorted_paving(paving: Paving, threads: int = 1) -> Paving:
    """The paving with its boxes in lexicographic order (by ``x_lo``, then ``x_hi``, ...).

    The solver's order follows its batches, whose sizes follow the memory
    budget; sorted, the boxes (and every sum over them in a summary) do not
    depend on how the work was cut. ``threads``: for the sort (the order does
    not depend on it).
    """
    order = lex_order(paving.boxes, threads)
    # take copies whole rows (fancy indexing took three to four times as long on 752,047 boxes)
    return replace(paving, boxes=np.take(paving.boxes, order, axis=0), inside=np.take(paving.inside, order))
