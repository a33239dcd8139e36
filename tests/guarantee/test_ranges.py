"""The guarantee, checked against an independent brute-force checker.

1. Completeness: when the bounds hold for at least ``n − n_o`` readings, the
   true pose lies in inside ∪ boundary; and so does every sampled pose that
   the brute-force checker proves feasible.
2. Inside soundness: every pose sampled in an inside box is feasible
   according to the brute-force checker.

Maps, poses, sensor layouts, error bounds and corruptions are random.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from localizer.core.bounds import RangeErrorModel
from localizer.errors import OptionError
from localizer.ranges import engine as engines
from localizer.ranges.options import SiviaOptions
from localizer.ranges.solver import sivia
from localizer.simulate.ranges import simulate_scan, sonar_ring
from tests.support.bruteforce import Checker
from tests.support.randmaps import random_pose, random_room

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _problem(seed: int, corrupt: bool, model: str = "sector", generous: bool = False, engine: str = "numpy"):
    """A random localization problem; ``generous`` bounds make inside boxes likely."""
    rng = np.random.default_rng(seed)
    offset = float(rng.choice([0.0, 0.0, 1000.0, -25000.0]))
    pose = None
    while pose is None:
        m, free = random_room(rng, offset)
        pose = random_pose(rng, free)
    n = int(rng.integers(4, 13))
    layout = sonar_ring(n, radius=float(rng.uniform(0, 0.3)), beam_width=math.radians(rng.uniform(2, 40)))
    layout = type(layout)(
        layout.mounts, layout.angles + rng.uniform(0, 0.5), layout.half_widths, layout.names
    )
    bounds = RangeErrorModel(float(rng.uniform(0, 0.03)), float(rng.uniform(0.005, 0.04)))
    if generous:
        bounds = RangeErrorModel(0.02, 0.08)
    n_bad = int(rng.integers(1, 3)) if corrupt else 0
    try:
        scan, _ = simulate_scan(
            m.facets,
            layout,
            pose,
            bounds,
            rng,
            max_range=float(rng.choice([3.0, 20.0])),
            noise=float(rng.uniform(0.5, 1.0)),
            outliers=n_bad,
            outlier_kind="mixed",
            model=model,
        )
    except OptionError:
        # Fewer returns than readings to corrupt (a short max range in a large room): no problem here.
        assume(False)
    n_used = int(np.isfinite(scan.ranges).sum()) if model == "sector" else len(scan.ranges)
    # The allowance always covers the corrupted readings (the guarantee's premise),
    # and leaves at least one reading to trust.
    outliers = n_bad + int(rng.integers(0, 2))
    if n_bad:
        assume(outliers < n_used)
    else:
        outliers = min(outliers, n_used - 1)
    x, y, t = pose
    half = float(rng.uniform(0.3, 1.0))
    if rng.uniform() < 0.5:
        domain = np.array(
            [x - half, x + half * 0.7, y - half * 0.8, y + half, 0.0, float(np.nextafter(2 * np.pi, 7))]
        )
    else:
        tc = t % (2 * math.pi)
        domain = np.array([x - half, x + half, y - half, y + half, tc - 0.6, tc + 0.4])
    eps, eps_theta = (0.02, math.radians(2)) if generous else (0.05, math.radians(3))
    # The cell grid is on by default only on large maps: force it on these small ones.
    opts = SiviaOptions(
        eps=eps, eps_theta=eps_theta, outliers=outliers, model=model, cells=True, engine=engine
    )
    return m, pose, scan, domain, opts, rng


def _theta_in_domain(t: float, domain: np.ndarray) -> float:
    if domain[5] - domain[4] >= 2 * math.pi:
        return domain[4] + (t - domain[4]) % (2 * math.pi)
    return domain[4] + (t - domain[4]) % (2 * math.pi)


MODELS = pytest.mark.parametrize("model", ["sector", "cone"])
# Both engines: the numpy reference and the compiled core (when built).
ENGINES = pytest.mark.parametrize(
    "engine",
    [
        "numpy",
        pytest.param(
            "compiled",
            marks=pytest.mark.skipif(not engines.available(), reason="localizer.ranges._kernel is not built"),
        ),
    ],
)


@ENGINES
@MODELS
@pytest.mark.parametrize("corrupt", [False, True], ids=["clean", "with-outliers"])
@SETTINGS
@given(seed=st.integers(0, 2**31 - 1))
def test_true_pose_is_never_lost(seed: int, corrupt: bool, model: str, engine: str) -> None:
    m, pose, scan, domain, opts, _ = _problem(seed, corrupt, model, engine=engine)
    checker = Checker(m.facets)
    # The simulated readings are not inconsistent at the true pose (checks the test data).
    assert checker.feasible(np.array(pose), scan, opts.outliers, "loose", model)
    paving = sivia(m.facets, scan, domain, opts)
    assert paving.complete
    assert paving.contains(np.array([pose]))[0], f"true pose {pose} lost (seed {seed})"


@ENGINES
@MODELS
@SETTINGS
@given(seed=st.integers(0, 2**31 - 1))
def test_every_feasible_sample_is_covered(seed: int, model: str, engine: str) -> None:
    m, pose, scan, domain, opts, rng = _problem(seed, bool(seed % 2), model, engine=engine)
    checker = Checker(m.facets)
    paving = sivia(m.facets, scan, domain, opts)
    lo, hi = domain[0::2], domain[1::2]
    samples = lo + rng.uniform(size=(150, 3)) * (hi - lo)
    # Bias half of the samples towards the truth, where feasible poses are.
    samples[:75] = np.array(pose) + rng.normal(scale=[0.05, 0.05, 0.05], size=(75, 3))
    samples[:75, 2] = [_theta_in_domain(t, domain) for t in samples[:75, 2]]
    inside_domain = np.all((samples >= lo) & (samples <= hi), axis=1)
    covered = paving.contains(samples)
    for q, dom_ok, cov in zip(samples, inside_domain, covered, strict=True):
        if dom_ok and not cov:
            assert not checker.feasible(q, scan, opts.outliers, "strict", model), f"feasible {q} not covered"


@ENGINES
@MODELS
@SETTINGS
@given(seed=st.integers(0, 2**31 - 1))
def test_inside_boxes_are_feasible(seed: int, model: str, engine: str) -> None:
    generous = seed % 2 == 0
    m, _, scan, domain, opts, rng = _problem(seed, bool(seed % 3 == 1), model, generous, engine)
    checker = Checker(m.facets)
    paving = sivia(m.facets, scan, domain, opts)
    inside = paving.boxes[paving.inside]
    if len(inside) == 0:
        return
    picks = inside[rng.integers(0, len(inside), size=min(40, len(inside)))]
    for box in picks:
        lo, hi = box[0::2], box[1::2]
        for q in (lo + rng.uniform(size=3) * (hi - lo), lo, hi):
            assert checker.feasible(q, scan, opts.outliers, "loose", model), (
                f"{q} in an inside box is infeasible"
            )


@ENGINES
@MODELS
def test_inside_boxes_exist_on_an_easy_problem(model: str, engine: str) -> None:
    """Guards the soundness test above against passing vacuously."""
    count = 0
    for seed in range(10):
        m, _, scan, domain, opts, _ = _problem(seed, False, model, generous=True, engine=engine)
        count += int(sivia(m.facets, scan, domain, opts).inside.sum())
    assert count > 0


def test_checker_modes_bracket_each_other() -> None:
    """The loose checker accepts whatever the strict one accepts (sanity of the oracle)."""
    rng = np.random.default_rng(7)
    m, free = random_room(rng)
    checker = Checker(m.facets)
    for _ in range(20):
        pose = random_pose(rng, free)
        assert pose is not None
        layout = sonar_ring(8, 0.1)
        scan, _ = simulate_scan(m.facets, layout, pose, RangeErrorModel(0.0, 0.02), rng)
        wrong = np.array(pose) + rng.normal(scale=0.3, size=3)
        for q in (np.array(pose), wrong):
            for model in ("sector", "cone"):
                strict = checker.feasible(q, scan, 0, "strict", model)
                loose = checker.feasible(q, scan, 0, "loose", model)
                assert loose or not strict


@ENGINES
@MODELS
@pytest.mark.parametrize(
    "bounds",
    [
        {"distance_field": True, "lazy": False},
        {"distance_field": True, "lazy": True, "enum_radius": 0.6},
        {"cells": False},
    ],
    ids=["distance-field", "lazy-candidates", "plain-bisection"],
)
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1))
def test_large_map_machinery_keeps_the_guarantee(seed: int, model: str, bounds: dict, engine: str) -> None:
    """The distance field, disc bounds and lazily listed candidates (used on big maps) lose nothing; nor
    does plain bisection without the cell grid (the default on small maps)."""
    m, pose, scan, domain, opts, rng = _problem(seed, bool(seed % 2), model, engine=engine)
    opts = dataclasses.replace(opts, **bounds)
    checker = Checker(m.facets)
    paving = sivia(m.facets, scan, domain, opts)
    assert paving.contains(np.array([pose]))[0], f"true pose {pose} lost"
    lo, hi = domain[0::2], domain[1::2]
    samples = np.array(pose) + rng.normal(scale=[0.05, 0.05, 0.05], size=(60, 3))
    samples[:, 2] = [_theta_in_domain(t, domain) for t in samples[:, 2]]
    ok = np.all((samples >= lo) & (samples <= hi), axis=1) & ~paving.contains(samples)
    for q in samples[ok]:
        assert not checker.feasible(q, scan, opts.outliers, "strict", model), f"feasible {q} not covered"
    inside = paving.boxes[paving.inside]
    for box in inside[rng.integers(0, len(inside), size=min(20, len(inside)))] if len(inside) else []:
        q = box[0::2] + rng.uniform(size=3) * (box[1::2] - box[0::2])
        assert checker.feasible(q, scan, opts.outliers, "loose", model), f"{q} in an inside box is infeasible"
