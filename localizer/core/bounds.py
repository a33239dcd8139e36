"""Bound models and search boxes: plain data the solvers take."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RangeErrorModel:
    """Bound on a range error: ``δ = absolute + relative · d`` (metres).

    Examples
    --------
    >>> RangeErrorModel(0.01, 0.02).bound(2.0)
    0.05
    """

    absolute: float = 0.0
    relative: float = 0.0

    def bound(self, distance: float) -> float:
        """The bound ``δ`` for a reading of ``distance`` metres."""
        return self.absolute + self.relative * distance


@dataclass(frozen=True)
class Domain:
    """A search box over poses: ``x``, ``y`` in metres and ``theta`` in radians."""

    x: tuple[float, float]
    y: tuple[float, float]
    theta: tuple[float, float] | None = None
