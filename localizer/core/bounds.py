"""Bound models and search boxes: plain data the solvers take."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction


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


@dataclass(frozen=True)
class OutlierAllowance:
    """How many readings may be wrong: a count, or a share of the readings used, rounded down.

    The share is exact (a fraction of the written percentage), so 29% of 100
    readings is 29, not 28.

    Examples
    --------
    >>> OutlierAllowance(3).of(24), OutlierAllowance(share=Fraction(29, 100)).of(100)
    (3, 29)
    """

    count: int = 0
    share: Fraction | None = None

    def of(self, readings: int) -> int:
        """The allowance for a scan of ``readings`` readings used."""
        if self.share is None:
            return self.count
        return int(self.share * readings)  # exact, and floor for non-negative values
