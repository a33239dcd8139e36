"""Range scans as plain data: the beams of one reading set, with per-beam bounds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from localizer.core.bounds import RangeErrorModel


@dataclass(frozen=True)
class BeamDefaults:
    """Values for what a scan file does not say, per beam.

    Attributes
    ----------
    range_error
        Bound model ``δ = absolute + relative · d`` used where a beam has no ``range_error``.
    beam_width
        Full aperture ``2γ`` in radians, where a beam has no ``beam_width_*``.
    angle_error
        Extra uncertainty on each beam's direction (radians), added to ``γ``.
    override
        Use ``range_error`` and ``beam_width`` for every beam, even where the file gives a value.
    """

    range_error: RangeErrorModel = field(default_factory=lambda: RangeErrorModel(0.0, 0.02))
    beam_width: float = math.radians(20.0)
    angle_error: float = 0.0
    override: bool = False


@dataclass(frozen=True)
class Scan:
    """A set of range readings taken at one pose.

    Attributes
    ----------
    ranges
        ``(n,)`` measured distances; ``inf`` for a beam with no return.
    angles
        ``(n,)`` beam directions ``α`` in the robot frame (rad).
    mounts
        ``(n, 2)`` sensor positions in the robot frame (m).
    half_widths
        ``(n,)`` beam half-apertures ``γ`` (rad), angle uncertainty included.
    range_errors
        ``(n,)`` absolute bounds ``δ`` (m); ``nan`` for no-return beams.
    sensors
        Names echoed in outputs.
    range_max
        Maximum range of the sensor, when known.
    warnings
        Readings dropped as invalid, one message each.
    notes
        Warnings about the scan as a whole (nothing dropped), one message each.
    file_range_errors, file_beam_widths
        How many beams took their range error, and their aperture, from the file
        (the others took the defaults).
    """

    ranges: np.ndarray
    angles: np.ndarray
    mounts: np.ndarray
    half_widths: np.ndarray
    range_errors: np.ndarray
    sensors: tuple[str, ...] = ()
    range_max: float | None = None
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    file_range_errors: int = 0
    file_beam_widths: int = 0

    def __post_init__(self) -> None:
        if not self.sensors:
            object.__setattr__(self, "sensors", tuple(f"beam{k}" for k in range(len(self.ranges))))

    def __len__(self) -> int:
        return len(self.ranges)

    @property
    def has_return(self) -> np.ndarray:
        """Boolean mask of the beams that returned an echo."""
        return np.isfinite(self.ranges)

    def evenly(self, count: int | None) -> tuple[Scan, np.ndarray]:
        """At most ``count`` readings, evenly spaced (every ``ceil(n / count)``-th; all for ``None``).

        Fewer readings constrain less but keep every guarantee: the poses
        consistent with all readings are consistent with any subset.

        Returns
        -------
        scan, index
            The readings kept and their indices in this scan.

        Examples
        --------
        >>> s = Scan(np.arange(360.0), np.zeros(360), np.zeros((360, 2)), np.zeros(360), np.zeros(360))
        >>> [len(s.evenly(c)[0]) for c in (180, 100, None)], s.evenly(180)[1][:3].tolist()
        ([180, 90, 360], [0, 2, 4])
        """
        n = len(self)
        if count is None or n <= count:
            return self, np.arange(n)
        keep = np.arange(n) % -(-n // count) == 0
        return self.subset(keep), np.flatnonzero(keep)

    def subset(self, mask: np.ndarray) -> Scan:
        """The scan restricted to the beams selected by ``mask``."""
        idx = np.flatnonzero(mask)
        return replace(
            self,
            ranges=self.ranges[idx],
            angles=self.angles[idx],
            mounts=self.mounts[idx],
            half_widths=self.half_widths[idx],
            range_errors=self.range_errors[idx],
            sensors=tuple(self.sensors[i] for i in idx),
        )


@dataclass
class RawBeam:
    """One reading as a file gives it; ``None`` where the file leaves a value to the defaults."""

    range: float
    angle: float
    x: float = 0.0
    y: float = 0.0
    beam_width: float | None = None
    range_error: float | None = None
    sensor: str | None = None


def build_scan(
    beams: Sequence[RawBeam],
    defaults: BeamDefaults,
    range_max: float | None = None,
    warnings: Sequence[str] = (),
    notes: Sequence[str] = (),
) -> Scan:
    """Assemble a :class:`Scan`, filling in per-beam defaults."""
    n = len(beams)
    ranges = np.array([b.range for b in beams], dtype=float).reshape(n)
    finite = np.isfinite(ranges)
    if range_max is not None:
        # REP 117: a reading at or above range_max is "no return", not a distance.
        finite &= ranges < range_max
        ranges = np.where(finite, ranges, np.inf)
    # The file's value wins where it gives one, unless the defaults are to override it.
    own_width = [b.beam_width is not None and not defaults.override for b in beams]
    own_error = [b.range_error is not None and not defaults.override for b in beams]
    width = np.array(
        [b.beam_width if own else defaults.beam_width for b, own in zip(beams, own_width, strict=True)],
        dtype=float,
    ).reshape(n)
    err = np.array(
        [
            b.range_error if own else defaults.range_error.bound(b.range)
            for b, own in zip(beams, own_error, strict=True)
        ],
        dtype=float,
    ).reshape(n)
    err = np.where(finite, err, np.nan)
    return Scan(
        ranges=ranges,
        angles=np.array([b.angle for b in beams], dtype=float).reshape(n),
        mounts=np.array([(b.x, b.y) for b in beams], dtype=float).reshape(n, 2),
        half_widths=width / 2.0 + defaults.angle_error,
        range_errors=err,
        sensors=tuple(b.sensor if b.sensor is not None else f"beam{k}" for k, b in enumerate(beams)),
        range_max=range_max,
        warnings=tuple(warnings),
        notes=tuple(notes),
        file_range_errors=int(
            sum(own and np.isfinite(b.range) for b, own in zip(beams, own_error, strict=True))
        ),
        file_beam_widths=int(sum(own_width)),
    )
