"""Simulated landmark bearings: what a robot at a known pose would measure.

The output is the bearings CSV of SPEC.md (``landmark,bearing_deg,sigma_deg``),
so that it feeds ``localize bearings`` unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.angles import wrap_angle
from localizer.core.map import Map
from localizer.errors import InputError, OptionError

#: A simulated outlier lies at least this far from the true bearing (rad), and
#: at least ten standard deviations, so that it is wrong, not merely noisy.
MIN_OUTLIER_OFFSET = math.radians(5.0)


def visible_landmarks(m: Map, pose: tuple[float, float, float], fov: float | None = None) -> np.ndarray:
    """Indices of the landmarks inside the field of view ``fov`` (full angle, rad) at ``pose``.

    Examples
    --------
    >>> from localizer.io.mapfile import map_from_dict
    >>> m = map_from_dict({"landmarks": [{"id": "a", "x": 1, "y": 0}, {"id": "b", "x": -1, "y": 0}]})
    >>> visible_landmarks(m, (0.0, 0.0, 0.0), fov=math.pi).tolist()
    [0]
    """
    x, y, theta = pose
    d = m.landmarks - np.array([x, y])
    dist = np.hypot(d[:, 0], d[:, 1])
    rel = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - theta)
    seen = dist > 1e-9
    if fov is not None and fov < 2 * math.pi:
        seen &= np.abs(rel) <= 0.5 * fov
    return np.flatnonzero(seen)


@dataclass(frozen=True)
class SimulatedBearings:
    """Bearings a camera would report: one per landmark seen.

    Attributes
    ----------
    landmark_ids
        The landmark each bearing is to.
    bearings
        ``(k,)`` bearings in the robot frame (rad, in ``(−π, π]``).
    sigma
        Standard deviation of their noise (rad); 0 for exact bearings.
    """

    landmark_ids: tuple[str, ...]
    bearings: np.ndarray
    sigma: float


def simulate_bearings(
    m: Map,
    pose: tuple[float, float, float],
    sigma: float,
    outliers: int,
    rng: np.random.Generator,
    fov: float | None = None,
) -> SimulatedBearings:
    """Bearings to the landmarks of ``m`` seen from ``pose``.

    Parameters
    ----------
    m
        The map; its landmarks are observed in map order.
    pose
        ``(x, y, theta)`` of the robot (m, m, rad).
    sigma
        Standard deviation of the Gaussian bearing noise (rad); 0 for exact
        bearings, written with an empty ``sigma_deg``.
    outliers
        Number of bearings replaced by wrong ones (uniform in the field of
        view, at least :data:`MIN_OUTLIER_OFFSET` and 10 σ from the truth).
    rng
        Random generator (seeded by the caller for reproducible output).
    fov
        Full field of view (rad); ``None`` or ``2π`` sees all round.

    Returns
    -------
    SimulatedBearings
        The bearings, in map order of the landmarks seen (write them with
        :func:`localizer.io.bearingsfile.bearings_to_csv`).

    Raises
    ------
    InputError
        If the map has no landmarks, none is in view, ``sigma`` is negative,
        ``fov`` is not positive, or there are fewer bearings than ``outliers``.

    Examples
    --------
    >>> from localizer.io.mapfile import map_from_dict
    >>> m = map_from_dict({"landmarks": [{"id": "a", "x": 1, "y": 0}, {"id": "b", "x": 0, "y": 2}]})
    >>> s = simulate_bearings(m, (0.0, 0.0, 0.0), 0.0, 0, np.random.default_rng(0))
    >>> s.landmark_ids, np.degrees(s.bearings).tolist(), s.sigma
    (('a', 'b'), [0.0, 90.0], 0.0)
    """
    if not len(m.landmarks):
        raise InputError("has no landmarks to take bearings to", f"map {m.name!r}")
    if not math.isfinite(sigma) or sigma < 0:
        raise OptionError("must not be negative", "sigma")
    if fov is not None and not fov > 0:
        raise OptionError("must be positive", "fov")
    if outliers < 0:
        raise OptionError("must not be negative", "outliers")
    x, y, theta = pose
    seen = visible_landmarks(m, pose, fov)
    if not len(seen):
        raise OptionError("no landmark in the field of view from this pose", "pose")
    if outliers > len(seen):
        raise OptionError(f"only {len(seen)} landmarks in view to corrupt", "outliers")
    d = m.landmarks[seen] - np.array([x, y])
    true = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - theta)
    noisy = true + (rng.normal(0.0, sigma, len(seen)) if sigma > 0 else 0.0)
    half = math.pi if fov is None or fov >= 2 * math.pi else 0.5 * fov
    if outliers:
        chosen = rng.choice(len(seen), size=outliers, replace=False)
        gap = max(MIN_OUTLIER_OFFSET, 10.0 * sigma)
        for k in chosen:
            value = rng.uniform(-half, half)
            for _ in range(100):  # a narrow field of view may leave little room
                if abs(float(wrap_angle(value - true[k]))) >= gap:
                    break
                value = rng.uniform(-half, half)
            noisy[k] = value
    ids = tuple(m.landmark_ids[k] for k in seen)
    return SimulatedBearings(ids, np.asarray(wrap_angle(noisy), dtype=float), float(sigma))


def as_classes(m: Map, landmark_ids: tuple[str, ...]) -> tuple[str, ...]:
    """What a sensor that tells only classes reports: each landmark's class, or its id where it has none.

    Examples
    --------
    >>> m = Map("m", np.zeros((0, 4)), (), ("R1", "R2", "B1"), np.zeros((3, 2)), (), ("pole", "pole", ""))
    >>> as_classes(m, ("R2", "B1", "R1"))
    ('pole', 'B1', 'pole')
    """
    if not m.landmark_classes:
        return landmark_ids
    cls = dict(zip(m.landmark_ids, m.landmark_classes, strict=True))
    return tuple(cls.get(lid) or lid for lid in landmark_ids)
