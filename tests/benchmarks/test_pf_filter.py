"""The particle-filter peer's building blocks (benchmarks/pf_filter.py), against independent computations."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from pf_filter import (
    FilterSettings,
    LikelihoodField,
    ParticleFilter,
    low_variance_resample,
    sample_motion,
    summarise,
)


def brute_distance(px: np.ndarray, py: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Distance to the nearest segment, point by point, by projection."""
    out = np.empty(len(px))
    for i, (x, y) in enumerate(zip(px, py, strict=True)):
        best = math.inf
        for ax, ay, bx, by in segs:
            dx, dy = bx - ax, by - ay
            t = min(max(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0), 1.0)
            best = min(best, math.hypot(x - ax - t * dx, y - ay - t * dy))
        out[i] = best
    return out


@pytest.mark.parametrize("seed", range(3))
def test_likelihood_field_is_the_capped_distance(seed: int) -> None:
    rng = np.random.default_rng(seed)
    segs = rng.uniform(-5, 5, (12, 4))
    field = LikelihoodField.build(segs, step=0.05, max_dist=2.0)
    px, py = rng.uniform(-7, 7, 400), rng.uniform(-7, 7, 400)
    want = np.minimum(brute_distance(px, py, segs), 2.0)
    # Read at the nearest grid point: off by at most half a cell diagonal (distance is 1-Lipschitz).
    assert np.all(np.abs(field.distance(px, py) - want) <= 0.05 * math.sqrt(0.5) + 1e-9)
    far = field.distance(np.array([100.0, -100.0]), np.array([0.0, 50.0]))
    assert far.tolist() == [2.0, 2.0]


@pytest.mark.parametrize("seed", range(3))
def test_noise_free_motion_is_the_composition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50), rng.uniform(-math.pi, math.pi, 50)])
    u = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-2, 2)])
    out = sample_motion(p, u, (0.0, 0.0, 0.0, 0.0), rng)
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    np.testing.assert_allclose(out[:, 0], p[:, 0] + c * u[0] - s * u[1], atol=1e-12)
    np.testing.assert_allclose(out[:, 1], p[:, 1] + s * u[0] + c * u[1], atol=1e-12)
    np.testing.assert_allclose(np.remainder(out[:, 2] - p[:, 2] - u[2] + math.pi, 2 * math.pi), math.pi)


def test_motion_noise_has_amcl_spread() -> None:
    # Straight 1 m: translation noise sqrt(alpha3) m, heading noise sqrt(2 alpha2) rad.
    rng = np.random.default_rng(7)
    out = sample_motion(np.zeros((200_000, 3)), np.array([1.0, 0.0, 0.0]), (0.0, 0.01, 0.04, 0.0), rng)
    assert abs(np.hypot(out[:, 0], out[:, 1]).std() - 0.2) < 0.005
    assert abs(out[:, 2].std() - math.sqrt(0.02)) < 0.003


@pytest.mark.parametrize("seed", range(5))
def test_low_variance_resampling_counts(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w = rng.exponential(size=40) ** 3
    w /= w.sum()
    idx = low_variance_resample(w, rng)
    counts = np.bincount(idx, minlength=len(w))
    # Systematic resampling keeps each count within one of n·w.
    assert len(idx) == len(w) and np.all(np.abs(counts - len(w) * w) < 1 + 1e-9)


def test_uniform_start_stays_in_the_free_cells() -> None:
    rng = np.random.default_rng(0)
    free = np.array([[0.025, 0.025], [1.025, 2.025]])
    pf = ParticleFilter.uniform(free, 0.05, FilterSettings(particles=1000), rng)
    d = np.min(np.abs(pf.particles[:, None, :2] - free[None]).max(axis=2), axis=1)
    assert np.all(d <= 0.025) and np.isclose(pf.weights.sum(), 1.0)


def test_summary_of_a_wrapped_cloud() -> None:
    p = np.array([[0.0, 0.0, math.pi - 0.05], [0.0, 0.0, -math.pi + 0.05]])
    c = summarise(p, np.array([0.5, 0.5]), 0.1, 0.1)
    assert abs(abs(c.mean[2]) - math.pi) < 1e-9 and abs(c.std[2] - 0.05) < 1e-3 and c.share_within == 1.0
