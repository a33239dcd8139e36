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
from localizer.errors import InputError
from localizer.geometry.raycast import cast_rays, nearest_in_cone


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
        raise InputError("a ring needs at least one sensor", "--sensors")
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
    """Noise-free readings at ``pose``: central ray, or first echo in the cone."""
    origins, directions = world_beams(layout, pose)
    if model == "cone":
        dist, _ = nearest_in_cone(facets, origins, directions, layout.half_widths)
    else:
        dist, _ = cast_rays(facets, origins, directions)
    return dist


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
        The scan and a boolean mask of the corrupted beams.
    """
    if not 0 <= noise <= 1:
        raise InputError("noise fraction must be in [0, 1]", "--noise")
    true = true_ranges(facets, layout, pose, model)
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
            raise InputError(f"only {len(pool)} beams have a return to corrupt", "--outliers")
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
    )
    return scan, corrupted
