"""Landmark sightings of one tracking step: bearings (and optional ranges) with their bounds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localizer.bearings.constraints import BearingConstraints


@dataclass(frozen=True)
class LandmarkSightings:
    """What a landmark sensor saw at one step.

    Attributes
    ----------
    constraints
        The bearings, their bounds ``δβ``, optional ranges with ``δr``, and the
        landmarks that may explain each (one for a known identity, all of them
        with unknown association).
    labels
        The landmark id (or, with unknown association, the label) of each sighting, for reports.

    Examples
    --------
    >>> c = BearingConstraints.build(np.array([[1.0, 0.0]]), np.array([0.2]), 0.05, np.array([0]))
    >>> len(LandmarkSightings(c, ("L1",)))
    1
    """

    constraints: BearingConstraints
    labels: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.constraints)

    @staticmethod
    def none(landmarks: np.ndarray) -> LandmarkSightings:
        """A step at which no landmark was seen (the observer predicts only)."""
        empty = np.zeros(0)
        return LandmarkSightings(BearingConstraints.build(landmarks, empty, empty, np.zeros(0, int)), ())
