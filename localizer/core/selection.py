"""Which scans of a log to use."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ScanSelection:
    """Which laser records to use: ``start:stop:step`` as in Python (``stop`` ``None`` = to the end)."""

    start: int = 0
    stop: int | None = None
    step: int = 1

    def indices(self, n: int) -> range:
        """The selected indices among ``n`` records."""
        return range(n)[slice(self.start, self.stop, self.step)]
