"""The guarantee of bearing sets, checked against an independent point checker.

1. Completeness: when at least ``n − n_o`` measurements are within their
   bounds, the true pose lies in inside ∪ boundary, and so does every pose near
   it that the checker proves feasible.
2. Inside soundness: every pose sampled in an inside box (corners included)
   is feasible according to the checker.

Layouts, poses, bounds, misidentified landmarks, spurious bearings (unknown
association) and range rings are random.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localizer.bearings.constraints import BearingConstraints
from localizer.bearings.guaranteed import SetOptions, pave_bearings
from localizer.bearings.sethypotheses import find_set_hypotheses
from tests.support.bearingcheck import assert_paving_sound, explained

# Far from the origin too: rounding must not break the guarantee there.
OFFSETS = (0.0, 0.0, 1000.0, -25000.0)


def _problem(seed: int, anonymous: bool, with_range: bool, generous: bool = False):
    """A random layout, pose and measurement set, with the truth and the allowance.

    ``generous`` bounds (4–8°) make inside boxes likely at a coarse precision.
    """
    rng = np.random.default_rng(seed)
    off = float(OFFSETS[seed % len(OFFSETS)])
    k = int(rng.integers(3, 9))
    size = float(rng.uniform(5, 20))
    lm = rng.uniform(0, size, (k, 2)) + off
    pose = np.array([*(rng.uniform(0.2 * size, 0.8 * size, 2) + off), rng.uniform(0, 2 * math.pi)])
    delta = math.radians(float(rng.uniform(4.0, 8.0) if generous else rng.uniform(0.3, 5.0)))
    dist = np.hypot(lm[:, 0] - pose[0], lm[:, 1] - pose[1])
    true_bearing = np.arctan2(lm[:, 1] - pose[1], lm[:, 0] - pose[0]) - pose[2]
    beta = true_bearing + rng.uniform(-0.999, 0.999, k) * delta
    index = np.arange(k)
    ranges = np.where(rng.random(k) < 0.6, dist * (1 + rng.uniform(-0.019, 0.019, k)), np.nan)
    range_bound = 0.02 * np.nan_to_num(ranges, nan=0.0)
    bad = int(rng.integers(0, 3))
    if anonymous:
        # Bearings to things that are not landmarks.
        beta = np.concatenate([beta, rng.uniform(-math.pi, math.pi, bad)])
        ranges = np.concatenate([ranges, rng.uniform(0.5, size, bad)])
        range_bound = np.concatenate([range_bound, np.full(bad, 0.1)])
        index = None
    elif bad:
        # Misidentified landmarks: the file names another one.
        wrong = rng.choice(k, size=min(bad, k), replace=False)
        index = index.copy()
        index[wrong] = (index[wrong] + rng.integers(1, k, len(wrong))) % k
    if not with_range:
        ranges = None
    c = BearingConstraints.build(lm, beta, delta, index, ranges, range_bound if with_range else 0.0)
    n_o = bad + int(rng.integers(0, 2))
    margin = 0.3 * size
    domain = np.array(
        [off - margin, off + size + margin, off - margin, off + size + margin, 0.0, 2 * math.pi]
    )
    return c, pose, n_o, domain


def _check(c: BearingConstraints, pose: np.ndarray, slack: float) -> int:
    return int(
        explained(
            pose, c.landmarks, c.bearings, c.bearing_error, c.candidates, c.ranges, c.range_error, slack
        ).sum()
    )


CASES = [
    (seed, anon, rng_, False) for seed in range(12) for anon in (False, True) for rng_ in (False, True)
] + [(seed, anon, False, True) for seed in range(12, 20) for anon in (False, True)]


@pytest.mark.parametrize(("seed", "anonymous", "with_range", "generous"), CASES)
def test_truth_covered_and_inside_feasible(
    seed: int, anonymous: bool, with_range: bool, generous: bool
) -> None:
    c, pose, n_o, domain = _problem(seed, anonymous, with_range, generous)
    eps = 0.1 if generous else 0.25
    opts = SetOptions(eps=eps, eps_theta=math.radians(3), outliers=n_o, max_boxes=400_000)
    pav = pave_bearings(c, domain, opts)
    if generous:
        assert pav.inside.any(), "no inside box to check"
    need = len(c) - n_o
    # The truth is feasible by construction, and the checker agrees.
    assert _check(c, pose, slack=1e-9) >= need
    assert pav.contains(pose)[0], "the true pose is outside inside ∪ boundary"
    rng = np.random.default_rng(1000 + seed)
    # Poses near the truth that the checker proves feasible (with a margin) are covered.
    # ... and every pose sampled in an inside box is feasible (the checker, with margins).
    assert_paving_sound(pav, pose, lambda q, slack: _check(c, q, slack=slack), need, rng)


@pytest.mark.parametrize("seed", range(6))
def test_hypothesis_matching_names_the_right_landmarks(seed: int) -> None:
    """With unknown association, the hypothesis holding the truth matches each bearing to its landmark."""
    c, pose, n_o, domain = _problem(seed, anonymous=True, with_range=True)
    k = len(c.landmarks)
    pav = pave_bearings(c, domain, SetOptions(eps=0.1, eps_theta=math.radians(2), outliers=n_o))
    hyps, _ = find_set_hypotheses(pav, c, n_o)
    home = [h for h in hyps if h.x[0] <= pose[0] <= h.x[1] and h.y[0] <= pose[1] <= h.y[1]]
    assert home
    h = min(home, key=lambda h: math.hypot(h.pose[0] - pose[0], h.pose[1] - pose[1]))
    assert h.pose_feasible
    matched = h.landmark[:k]
    # Ranges and bearings single out each landmark unless two sit close together.
    close = np.min(
        np.hypot(*(c.landmarks[:, None, :] - c.landmarks[None, :, :]).transpose(2, 0, 1)) + 1e9 * np.eye(k),
        axis=1,
    )
    clear = close > 2.0
    assert (matched[clear] == np.arange(k)[clear]).mean() >= 0.5


def test_symmetric_layout_gives_several_hypotheses() -> None:
    """Four identical landmarks on a square: the same bearings fit four headings and places."""
    lm = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    pose = np.array([3.0, 4.0, 0.4])
    beta = np.arctan2(lm[:, 1] - pose[1], lm[:, 0] - pose[0]) - pose[2]
    c = BearingConstraints.build(lm, beta, math.radians(1.0))
    pav = pave_bearings(c, np.array([0.5, 9.5, 0.5, 9.5, 0, 2 * math.pi]), SetOptions(eps=0.1))
    hyps, _ = find_set_hypotheses(pav, c, 0)
    assert pav.contains(pose)[0]
    feasible = [h for h in hyps if h.pose_feasible]
    assert len(feasible) >= 4
    # Heading offsets from the truth, measured from just below 0 so that 2π − ε reads as −ε.
    headings = sorted(float(np.mod(h.pose[2] - pose[2] + 0.25, 2 * math.pi)) - 0.25 for h in feasible[:4])
    assert np.allclose(headings, [0, math.pi / 2, math.pi, 3 * math.pi / 2], atol=0.05)
