"""Bounded bearing (and range) measurements of one scan, ready for set inversion.

A measurement ``i`` is a bearing ``β_i`` (robot frame, counter-clockwise)
with bound ``|e| ≤ δβ_i``, optionally a range ``d_i`` to the same landmark with
bound ``δr_i``, and the landmarks that may explain it: one with a known
identity, those of its class when the bearing names a landmark class, every
landmark of the map when the association is unknown (METHOD.md §3). The
tests here are the interval ones: over a box of poses, a (measurement,
landmark) pair is *never* consistent or *always* consistent.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from localizer.bearings.atan2 import always_within, atan2, bearing_error, never_within
from localizer.errors import OptionError
from localizer.geometry.interval import Interval, sqr, sqrt


@dataclass(frozen=True)
class BearingConstraints:
    """The measurements of one scan and who may explain them.

    Attributes
    ----------
    landmarks
        ``(K, 2)`` landmark positions of the map.
    bearings
        ``(N,)`` measured bearings (rad).
    bearing_error
        ``(N,)`` bounds ``δβ`` (rad), each in ``(0, π)``.
    candidates
        ``(N, K)`` which landmarks may explain each measurement.
    ranges
        ``(N,)`` measured ranges (m); NaN where the measurement has none.
    range_error
        ``(N,)`` range bounds ``δr`` (m); ignored where there is no range.
    """

    landmarks: np.ndarray
    bearings: np.ndarray
    bearing_error: np.ndarray
    candidates: np.ndarray
    ranges: np.ndarray
    range_error: np.ndarray

    def __len__(self) -> int:
        return len(self.bearings)

    @staticmethod
    def build(
        landmarks: np.ndarray,
        bearings: np.ndarray,
        bearing_error: float | np.ndarray,
        landmark_index: np.ndarray | None = None,
        ranges: np.ndarray | None = None,
        range_error: float | np.ndarray = 0.0,
        candidate_sets: Sequence[Sequence[int]] | None = None,
    ) -> BearingConstraints:
        """Measurements with known landmarks (``landmark_index`` row per bearing) or unknown (``None``).

        ``candidate_sets``, when given, says instead per bearing which landmark rows may
        explain it (one for a known landmark, a class's landmarks for a class); it is the
        one place where the candidate matrix is made.

        Raises
        ------
        OptionError
            For a bearing bound outside ``(0, π)`` or a negative range bound.

        Examples
        --------
        >>> c = BearingConstraints.build(np.array([[0.0, 0], [1, 0]]), np.array([0.1]), 0.02)
        >>> c.candidates.tolist(), bool(np.isnan(c.ranges[0]))
        ([[True, True]], True)
        >>> lm = np.array([[0.0, 0], [1, 0], [2, 0]])
        >>> BearingConstraints.build(lm, np.zeros(2), 0.02, candidate_sets=[(2,), (0, 1)]).candidates.tolist()
        [[False, False, True], [True, True, False]]
        """
        lm = np.asarray(landmarks, dtype=float).reshape(-1, 2)
        beta = np.asarray(bearings, dtype=float).reshape(-1)
        n = len(beta)
        db = np.broadcast_to(np.asarray(bearing_error, dtype=float), (n,)).copy()
        if n and not ((db > 0) & (db < np.pi)).all():
            raise OptionError("the bearing bound must be positive and below 180 degrees", "bearing_error")
        if candidate_sets is not None:
            if len(candidate_sets) != n:
                raise OptionError("one candidate set is needed per bearing", "candidate_sets")
            cand = np.zeros((n, len(lm)), dtype=bool)
            for i, rows in enumerate(candidate_sets):
                rows = np.asarray(rows, dtype=int).reshape(-1)
                cand[i, rows[rows >= 0]] = True
        elif landmark_index is None:
            cand = np.ones((n, len(lm)), dtype=bool)
        else:
            idx = np.asarray(landmark_index, dtype=int).reshape(-1)
            cand = np.zeros((n, len(lm)), dtype=bool)
            known = idx >= 0
            cand[np.flatnonzero(known), idx[known]] = True
        rng = np.full(n, np.nan) if ranges is None else np.asarray(ranges, dtype=float).reshape(-1).copy()
        dr = np.broadcast_to(np.asarray(range_error, dtype=float), (n,)).copy()
        if (dr[np.isfinite(rng)] < 0).any():
            raise OptionError("the range bound must not be negative", "range_error")
        return BearingConstraints(lm, beta, db, cand, rng, dr)

    def subset(self, keep: np.ndarray) -> BearingConstraints:
        """The measurements selected by ``keep`` (a mask or indices)."""
        return BearingConstraints(
            self.landmarks,
            self.bearings[keep],
            self.bearing_error[keep],
            self.candidates[keep],
            self.ranges[keep],
            self.range_error[keep],
        )


@dataclass(frozen=True)
class Views:
    """Directions and distances from boxes of positions to every landmark.

    Attributes
    ----------
    phi
        ``(B, K)`` enclosures of the world direction to each landmark.
    dist
        ``(B, K)`` enclosures of the distance to each landmark.
    theta
        ``(B,)`` headings.
    """

    phi: Interval
    dist: Interval
    theta: Interval


def views(boxes: np.ndarray, landmarks: np.ndarray, with_dist: bool) -> Views:
    """The :class:`Views` of ``boxes`` (``(B, 6)``) on ``landmarks`` (``(K, 2)``)."""
    x = Interval(boxes[:, 0:1], boxes[:, 1:2])
    y = Interval(boxes[:, 2:3], boxes[:, 3:4])
    dx = Interval.point(landmarks[None, :, 0]) - x
    dy = Interval.point(landmarks[None, :, 1]) - y
    phi = atan2(dy, dx)
    if with_dist:
        dist = sqrt(sqr(dx) + sqr(dy))
    else:
        dist = Interval(np.zeros(phi.lo.shape), np.full(phi.lo.shape, np.inf))
    return Views(phi, dist, Interval(boxes[:, 4], boxes[:, 5]))


def pair_tests(
    c: BearingConstraints, v: Views, b: np.ndarray, i: np.ndarray, k: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(never, always)`` for the triples (box ``b``, measurement ``i``, landmark ``k``).

    *never*: for no pose of the box can landmark ``k`` explain measurement ``i``;
    *always*: for every pose it does (bearing within its bound and, when the
    measurement has a range, the distance within the ring).
    """
    e = bearing_error(v.phi[b, k], v.theta[b], c.bearings[i])
    db = c.bearing_error[i]
    never = never_within(e, db)
    always = always_within(e, db)
    d = c.ranges[i]
    has = np.isfinite(d)
    if has.any():
        dr = np.where(has, c.range_error[i], 0.0)
        dd = np.where(has, d, 0.0)
        # The ring [d − δr, d + δr], enclosed outwards for "never", inwards for "always".
        ring = Interval.point(dd) + Interval(-dr, dr)
        inner_lo = (Interval.point(dd) - Interval.point(dr)).hi
        inner_hi = (Interval.point(dd) + Interval.point(dr)).lo
        r = v.dist[b, k]
        never |= has & ~r.overlaps(ring)
        always &= ~has | ((r.lo >= inner_lo) & (r.hi <= inner_hi))
    return never, always
