"""Simulated range readings: what a robot at a known pose would measure.

Readings are the exact range of the central beam (``model="sector"``) or the
first echo in the cone (``model="cone"``), perturbed by noise that stays inside
the stated bound, so that the result feeds ``localize sivia`` and the guarantee
holds for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.bounds import RangeErrorModel
from localizer.core.scan import Scan
from localizer.errors import OptionError
from localizer.simulate.visibility import visible_ranges


@dataclass(frozen=True)
class SensorLayout:
    """Where the range sensors sit on the robot and where they point.

    Attributes
    ----------
    mounts
        ``(n, 2)`` positions in the robot frame (m).
    angles
        ``(n,)`` directions in the robot frame (rad).
    half_widths
        ``(n,)`` half-apertures ``γ`` (rad).
    names
        One name per sensor.
    """

    mounts: np.ndarray
    angles: np.ndarray
    half_widths: np.ndarray
    names: tuple[str, ...]


def sonar_ring(count: int = 24, radius: float = 0.0, beam_width: float = math.radians(20)) -> SensorLayout:
    """A ring of ``count`` evenly spaced sensors pointing outwards.

    Examples
    --------
    >>> ring = sonar_ring(4, radius=0.2)
    >>> np.round(ring.mounts, 6).tolist()[1], np.degrees(ring.angles).round(6).tolist()
    ([0.0, 0.2], [0.0, 90.0, 180.0, 270.0])
    """
    if count < 1:
        raise OptionError("a ring needs at least one sensor", "sensors")
    angles = np.arange(count) * (2 * np.pi / count)
    mounts = radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return SensorLayout(
        mounts=np.where(np.abs(mounts) < 1e-15, 0.0, mounts),
        angles=angles,
        half_widths=np.full(count, beam_width / 2),
        names=tuple(f"s{k}" for k in range(count)),
    )


def layout_from_scan(scan: Scan) -> SensorLayout:
    """The sensor layout of an existing scan (its ranges are ignored)."""
    return SensorLayout(scan.mounts, scan.angles, scan.half_widths, scan.sensors)


def world_beams(layout: SensorLayout, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Sensor positions ``(n, 2)`` and beam directions ``(n,)`` in the world frame."""
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    mx, my = layout.mounts[:, 0], layout.mounts[:, 1]
    origins = np.stack([x + c * mx - s * my, y + s * mx + c * my], axis=1)
    return origins, theta + layout.angles


def true_ranges(
    facets: np.ndarray, layout: SensorLayout, pose: tuple[float, float, float], model: str = "sector"
) -> np.ndarray:
    """Noise-free readings at ``pose`` (central ray, or first echo in the cone), as the solver sees facets."""
    return true_ranges_checked(facets, layout, pose, model)[0]


def true_ranges_checked(
    facets: np.ndarray, layout: SensorLayout, pose: tuple[float, float, float], model: str = "sector"
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`true_ranges`, and ``(n,)`` which beams first meet a facet from behind (:mod:`.visibility`)."""
    origins, directions = world_beams(layout, pose)
    return visible_ranges(facets, origins, directions, layout.half_widths, model)


def pose_warnings(
    facets: np.ndarray, names: tuple[str, ...], from_behind: np.ndarray, pose: tuple[float, float, float]
) -> list[str]:
    """A warning when the pose is outside the map, or beams first meet a facet from behind."""
    k = np.flatnonzero(from_behind)
    if len(facets):
        lo, hi = facets.reshape(-1, 2, 2).min(axis=(0, 1)), facets.reshape(-1, 2, 2).max(axis=(0, 1))
        if not (lo[0] <= pose[0] <= hi[0] and lo[1] <= pose[1] <= hi[1]):
            return [
                f"pose ({pose[0]:g}, {pose[1]:g}) is outside the map (x {lo[0]:g} to {hi[0]:g}, "
                f"y {lo[1]:g} to {hi[1]:g}); sivia searches the map's bounds by default"
            ]
    if not len(k):
        return []
    listed = ", ".join(names[i] for i in k[:5]) + (f" and {len(k) - 5} more" if len(k) > 5 else "")
    return [
        f"pose ({pose[0]:g}, {pose[1]:g}) is not in free space: {len(k)} of {len(from_behind)} beams "
        f"({listed}) first meet a facet from behind (the pose is inside an obstacle or outside the map, "
        "or those facets face the wrong way); sivia cannot explain such readings"
    ]


def simulate_scan(
    facets: np.ndarray,
    layout: SensorLayout,
    pose: tuple[float, float, float],
    range_error: RangeErrorModel,
    rng: np.random.Generator,
    *,
    max_range: float = 10.0,
    model: str = "sector",
    noise: float = 1.0,
    outliers: int = 0,
    outlier_kind: str = "mixed",
) -> tuple[Scan, np.ndarray]:
    """Simulate one scan at ``pose``.

    Parameters
    ----------
    facets
        ``(m, 4)`` map facets.
    layout
        The sensors.
    pose
        ``(x, y, theta)`` of the robot.
    range_error
        The error bound model; each beam's written ``range_error`` is this bound
        evaluated at the reading, and the noise never exceeds it.
    rng
        Random generator (seeded by the caller for reproducible output).
    max_range
        Beams whose true range is at or beyond this are no return (``inf``); every
        reading with a return is below it (noise is clipped, within the bound).
    model
        ``"sector"`` (central ray) or ``"cone"`` (first echo in the cone).
    noise
        Fraction of the bound used by the uniform noise, in ``[0, 1]``.
    outliers
        Number of beams to corrupt (chosen at random among those with a return).
    outlier_kind
        ``"max"`` (failed sensor reads max range), ``"short"`` (unmapped
        obstacle in front), or ``"mixed"``.

    Returns
    -------
    scan, corrupted
        The scan and a boolean mask of the corrupted beams; ``scan.notes`` warns
        when beams meet a facet from behind first (the pose is not in free space).
    """
    if not 0 <= noise <= 1:
        raise OptionError("noise fraction must be in [0, 1]", "noise")
    true, from_behind = true_ranges_checked(facets, layout, pose, model)
    n = len(true)
    has_return = np.isfinite(true) & (true < max_range)
    rel, ab = range_error.relative, range_error.absolute
    u = rng.uniform(-1.0, 1.0, n) * noise
    # Beams without a return make inf and 0·inf here; they are replaced below.
    with np.errstate(invalid="ignore"):
        # |d - true| <= ab + rel*d holds for every d in [true - span_lo, true + span_hi].
        span_hi = (ab + rel * true) / (1 - rel)
        span_lo = (ab + rel * true) / (1 + rel)
        meas = np.where(u >= 0, true + u * span_hi, true + u * span_lo)
    # A reading pushed to max_range or beyond by the noise is held just below it: it
    # is still a return, and still within its bound, since it moved towards the truth.
    below_max = np.nextafter(max_range, 0.0)
    meas = np.where(has_return, np.clip(meas, 0.0, below_max), np.inf)
    corrupted = np.zeros(n, dtype=bool)
    if outliers:
        pool = np.flatnonzero(has_return)
        if outliers > len(pool):
            raise OptionError(f"only {len(pool)} beams have a return to corrupt", "outliers")
        chosen = rng.choice(pool, size=outliers, replace=False)
        corrupted[chosen] = True
        kinds = {"max": np.ones(outliers, bool), "short": np.zeros(outliers, bool)}.get(
            outlier_kind, rng.uniform(size=outliers) < 0.5
        )
        short = rng.uniform(0.1, 0.7, outliers) * meas[chosen]
        meas[chosen] = np.where(kinds, max_range * 0.999, short)
    with np.errstate(invalid="ignore"):
        errors = np.where(np.isfinite(meas), ab + rel * meas, np.nan)
    scan = Scan(
        ranges=meas,
        angles=layout.angles.copy(),
        mounts=layout.mounts.copy(),
        half_widths=layout.half_widths.copy(),
        range_errors=errors,
        sensors=layout.names,
        range_max=max_range,
        notes=tuple(pose_warnings(np.asarray(facets, dtype=float), layout.names, from_behind, pose)),
    )
    return scan, corrupted
