"""Ray casting and first-echo cones against brute force; simulated scans stay inside their bounds."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from localizer.core.bounds import RangeErrorModel
from localizer.errors import InputError
from localizer.geometry.raycast import cast_rays, nearest_in_cone
from localizer.io.load import load_map
from localizer.simulate.ranges import (
    layout_from_scan,
    simulate_scan,
    sonar_ring,
    true_ranges,
    world_beams,
)
from tests.support import paths

MAPS = paths.MAPS
# A closed 4 m × 3 m room with a two-sided corner inside.
ROOM = np.array(
    [[0, 0, 4, 0], [4, 0, 4, 3], [4, 3, 0, 3], [0, 3, 0, 0], [1, 1, 1, 1.5], [1, 1.5, 1.5, 1.5]], dtype=float
)


def random_segments(rng: np.random.Generator, m: int, span: float = 5.0) -> np.ndarray:
    a = rng.uniform(-span, span, (m, 2))
    b = a + rng.normal(0, span / 2, (m, 2))
    return np.concatenate([a, b], axis=1)


# --- cast_rays --------------------------------------------------------------------------------------


def shapely_first_hit(facets: np.ndarray, origin: np.ndarray, direction: float) -> tuple[float, set[int]]:
    """Exact first intersection of a long ray with the segments, by shapely; ties returned as a set."""
    far = origin + 1e4 * np.array([math.cos(direction), math.sin(direction)])
    ray = LineString([origin, far])
    best, which = math.inf, set()
    o = Point(origin)
    for k, f in enumerate(facets):
        hit = ray.intersection(LineString([f[:2], f[2:]]))
        if hit.is_empty:
            continue
        d = o.distance(hit)  # nearest point of the intersection
        if d < best - 1e-12:
            best, which = d, {k}
        elif abs(d - best) <= 1e-12:
            which.add(k)
    return best, which


@pytest.mark.parametrize("seed", range(5))
def test_cast_rays_matches_exact_intersection(seed: int) -> None:
    rng = np.random.default_rng(seed)
    facets = random_segments(rng, 12)
    n = 150
    origins = rng.uniform(-4, 4, (n, 2))
    directions = rng.uniform(-2 * math.pi, 2 * math.pi, n)
    dist, idx = cast_rays(facets, origins, directions)
    hits = 0
    for i in range(n):
        d, which = shapely_first_hit(facets, origins[i], directions[i])
        if math.isinf(d):
            assert math.isinf(dist[i]) and idx[i] == -1
            continue
        hits += 1
        assert dist[i] == pytest.approx(d, rel=1e-9, abs=1e-9)
        assert idx[i] in which
        # The hit point lies on the facet returned.
        p = origins[i] + dist[i] * np.array([math.cos(directions[i]), math.sin(directions[i])])
        f = facets[idx[i]]
        assert LineString([f[:2], f[2:]]).distance(Point(p)) < 1e-8
    assert hits > n // 4  # the draw exercises hits, not just misses


def test_cast_rays_from_either_side_and_edge_cases() -> None:
    wall = np.array([[1.0, -1.0, 1.0, 1.0]])
    d, f = cast_rays(
        wall,
        np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0], [0.0, 5.0]]),
        np.array([0.0, math.pi, math.pi, 0.0]),
    )
    assert d[:2] == pytest.approx([1.0, 1.0])  # both sides of the wall answer
    assert f[:2].tolist() == [0, 0]
    assert math.isinf(d[2]) and math.isinf(d[3]) and f[2:].tolist() == [-1, -1]
    d, f = cast_rays(np.zeros((0, 4)), np.zeros((3, 2)), np.zeros(3))
    assert np.isinf(d).all() and (f == -1).all()


def test_cast_rays_takes_the_nearest_of_stacked_walls() -> None:
    walls = np.array([[3.0, -1, 3, 1], [1.0, -1, 1, 1], [2.0, -1, 2, 1]])
    d, f = cast_rays(walls, np.zeros((1, 2)), np.array([0.0]))
    assert d[0] == pytest.approx(1.0) and f[0] == 1


# --- nearest_in_cone --------------------------------------------------------------------------------
# The cone-edge cases guard the crossing parameter of an edge ray with a facet: with its sign
# wrong, first echoes on a cone edge were missed (too far, or inf).


def sampled_cone_min(facets: np.ndarray, origin: np.ndarray, phi: float, gam: float, samples: int) -> float:
    """Smallest distance to a sampled facet point whose direction is within ``gam`` of ``phi``."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    best = math.inf
    for f in facets:
        pts = f[:2] + s * (f[2:] - f[:2]) - origin
        r = np.hypot(pts[:, 0], pts[:, 1])
        ang = np.arctan2(pts[:, 1], pts[:, 0]) - phi
        off = np.abs(np.mod(ang + math.pi, 2 * math.pi) - math.pi)
        ok = (off <= gam) & (r > 0)
        if ok.any():
            best = min(best, float(r[ok].min()))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_nearest_in_cone_matches_dense_sampling(seed: int) -> None:
    rng = np.random.default_rng(10 + seed)
    facets = random_segments(rng, 8, span=4.0)
    n = 60
    origins = rng.uniform(-3, 3, (n, 2))
    phi = rng.uniform(-math.pi, math.pi, n)
    gam = rng.choice([0.005, 0.05, 0.3, 0.8, 1.4], n)
    dist, idx = nearest_in_cone(facets, origins, phi, gam)
    samples = 20_000
    checked = 0
    for i in range(n):
        # Distance from the apex to the nearest facet: bounds the angular error of a sample.
        r_min = min(LineString([f[:2], f[2:]]).distance(Point(origins[i])) for f in facets)
        if r_min < 1e-3:
            continue
        spacing = max(float(np.hypot(*(f[2:] - f[:2]))) for f in facets) / (samples - 1)
        inner = sampled_cone_min(facets, origins[i], phi[i], gam[i], samples)
        widened = sampled_cone_min(facets, origins[i], phi[i], gam[i] + 1.01 * spacing / r_min, samples)
        # Sampled points in the cone are facet points in the cone: the true minimum is no larger.
        assert dist[i] <= inner + 1e-9
        # Every point in the cone has a sample within `spacing`, inside the widened cone.
        assert dist[i] >= widened - spacing - 1e-9
        if math.isfinite(dist[i]):
            checked += 1
            alone, _ = nearest_in_cone(
                facets[idx[i] : idx[i] + 1], origins[i : i + 1], phi[i : i + 1], gam[i : i + 1]
            )
            assert alone[0] == pytest.approx(dist[i], rel=1e-12)
        else:
            assert idx[i] == -1
    assert checked > n // 4


def test_nearest_in_cone_known_geometry() -> None:
    wall = np.array([[1.0, -5, 1, 5]])
    origin = np.zeros((1, 2))
    # Perpendicular foot inside the cone.
    d, _ = nearest_in_cone(wall, origin, np.array([0.3]), np.array([0.4]))
    assert d[0] == pytest.approx(1.0)
    # A segment end inside the cone.
    d, _ = nearest_in_cone(np.array([[2.0, 0.1, 5.0, 3.0]]), origin, np.array([0.0]), np.array([0.2]))
    assert d[0] == pytest.approx(math.hypot(2.0, 0.1))
    # Pointing away: nothing.
    d, f = nearest_in_cone(wall, origin, np.array([math.pi]), np.array([0.5]))
    assert math.isinf(d[0]) and f[0] == -1


def test_nearest_in_cone_on_a_cone_edge() -> None:
    # Foot outside the cone [0.6, 1.0] rad: the nearest point is where the 0.6 rad edge meets the wall.
    d, _ = nearest_in_cone(np.array([[1.0, -5, 1, 5]]), np.zeros((1, 2)), np.array([0.8]), np.array([0.2]))
    assert d[0] == pytest.approx(1.0 / math.cos(0.6))  # got inf


def test_cone_echo_is_never_farther_than_the_central_ray() -> None:
    rng = np.random.default_rng(0)
    facets = random_segments(rng, 6)
    origins = rng.uniform(-3, 3, (500, 2))
    phi = rng.uniform(0, 2 * math.pi, 500)
    ray, _ = cast_rays(facets, origins, phi)
    hit = np.isfinite(ray)
    for gam in (0.01, 0.3, 1.0):
        cone, _ = nearest_in_cone(facets, origins, phi, np.full(500, gam))
        assert np.all(cone[hit] <= ray[hit] * (1 + 1e-12) + 1e-12)


def test_cone_echo_of_a_hair_thin_cone_is_the_central_ray() -> None:
    """A laser-thin cone answers what the central ray answers (up to the cone's width)."""
    rng = np.random.default_rng(1)
    facets = random_segments(rng, 6)
    origins = rng.uniform(-3, 3, (300, 2))
    phi = rng.uniform(0, 2 * math.pi, 300)
    ray, _ = cast_rays(facets, origins, phi)
    cone, _ = nearest_in_cone(facets, origins, phi, np.full(300, 1e-9))
    hit = np.isfinite(ray)
    assert np.allclose(cone[hit], ray[hit], rtol=1e-6, atol=1e-8)


def test_cone_readings_in_a_closed_room_all_return() -> None:
    layout = sonar_ring(36, beam_width=math.radians(15))
    true = true_ranges(ROOM, layout, (2.0, 1.0, 0.3), "cone")
    central = true_ranges(ROOM, layout, (2.0, 1.0, 0.3), "sector")
    assert np.isfinite(true).all()
    assert np.all(true <= central)


# --- simulate_scan ----------------------------------------------------------------------------------

MODELS = {
    "relative": RangeErrorModel(0.0, 0.05),
    "absolute": RangeErrorModel(0.08, 0.0),
    "mixed": RangeErrorModel(0.03, 0.02),
    "large relative": RangeErrorModel(0.0, 0.6),
}


@pytest.mark.parametrize("model", list(MODELS.values()), ids=list(MODELS))
@pytest.mark.parametrize("sensor_model", ["sector", "cone"])
def test_noise_never_exceeds_the_written_bound(model: RangeErrorModel, sensor_model: str) -> None:
    rng = np.random.default_rng(1)
    layout = sonar_ring(36, radius=0.1, beam_width=math.radians(15))
    for _ in range(40):
        pose = (rng.uniform(0.3, 3.7), rng.uniform(0.3, 2.7), rng.uniform(-7, 7))
        true = true_ranges(ROOM, layout, pose, sensor_model)
        scan, corrupted = simulate_scan(ROOM, layout, pose, model, rng, max_range=20.0, model=sensor_model)
        assert not corrupted.any()
        ret = np.isfinite(true)
        assert np.array_equal(np.isfinite(scan.ranges), ret)
        if sensor_model == "sector":
            assert ret.all()  # a closed room answers every central ray
        assert (scan.ranges[ret] >= 0).all()
        # The written bound is the model evaluated at the reading, and the truth lies within it.
        assert scan.range_errors[ret] == pytest.approx(model.absolute + model.relative * scan.ranges[ret])
        assert np.all(np.abs(scan.ranges[ret] - true[ret]) <= scan.range_errors[ret])


def test_noise_uses_the_bound_and_zero_noise_is_exact() -> None:
    rng = np.random.default_rng(2)
    layout = sonar_ring(360)
    pose = (2.0, 1.0, 0.3)
    true = true_ranges(ROOM, layout, pose)
    scan, _ = simulate_scan(ROOM, layout, pose, RangeErrorModel(0.0, 0.05), rng)
    used = np.abs(scan.ranges - true) / scan.range_errors
    assert used.max() > 0.9  # the noise spreads over the whole bound, not a sliver of it
    exact, _ = simulate_scan(ROOM, layout, pose, RangeErrorModel(0.0, 0.05), rng, noise=0.0)
    assert np.array_equal(exact.ranges, true)
    with pytest.raises(InputError, match=r"^noise: "):
        simulate_scan(ROOM, layout, pose, RangeErrorModel(0, 0.02), rng, noise=1.5)


def test_simulated_scan_matches_ray_casting() -> None:
    layout = sonar_ring(24, radius=0.2)
    pose = (1.0, 1.2, math.radians(20))
    scan, _ = simulate_scan(ROOM, layout, pose, RangeErrorModel(0, 0.02), np.random.default_rng(0), noise=0.0)
    origins, directions = world_beams(layout, pose)
    # Sensor positions are the mount rotated by the heading and moved to the pose.
    c, s = math.cos(pose[2]), math.sin(pose[2])
    expected = np.array(pose[:2]) + layout.mounts @ np.array([[c, s], [-s, c]])
    assert np.allclose(origins, expected)
    # The solver's visibility rule: a beam sees only the facets whose left side faces its sensor.
    dist = np.empty(len(origins))
    for k, (o, d) in enumerate(zip(origins, directions, strict=True)):
        a, b = ROOM[:, :2] - o, ROOM[:, 2:] - o
        seen = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] >= 0
        dist[k] = cast_rays(ROOM[seen], o[None], np.array([d]))[0][0]
    assert np.array_equal(scan.ranges, dist)
    assert np.array_equal(scan.angles, layout.angles) and scan.sensors == layout.names


@pytest.mark.parametrize("kind", ["max", "short", "mixed"])
def test_outliers_count_and_kind(kind: str) -> None:
    rng = np.random.default_rng(4)
    layout = sonar_ring(24)
    pose = (2.0, 1.5, 0.0)
    true = true_ranges(ROOM, layout, pose)
    max_range = 8.0
    seen = set()
    for _ in range(10):
        scan, corrupted = simulate_scan(
            ROOM,
            layout,
            pose,
            RangeErrorModel(0, 0.02),
            rng,
            max_range=max_range,
            outliers=5,
            outlier_kind=kind,
        )
        assert corrupted.sum() == 5
        clean = ~corrupted
        assert np.all(np.abs(scan.ranges[clean] - true[clean]) <= scan.range_errors[clean])
        bad = scan.ranges[corrupted]
        is_max = np.isclose(bad, 0.999 * max_range)
        is_short = (bad >= 0.1 * 0.95 * true[corrupted]) & (bad <= 0.7 * 1.05 * true[corrupted])
        assert np.all(is_max | is_short)
        seen |= {"max"} if is_max.any() else set()
        seen |= {"short"} if is_short.any() else set()
        if kind == "max":
            assert is_max.all()
        if kind == "short":
            assert is_short.all()
    assert seen == ({"max", "short"} if kind == "mixed" else {kind})


def test_too_many_outliers() -> None:
    layout = sonar_ring(8)
    with pytest.raises(InputError, match=r"^outliers: only"):
        simulate_scan(
            ROOM, layout, (2, 1.5, 0), RangeErrorModel(0, 0.02), np.random.default_rng(0), outliers=9
        )


def test_max_range_gives_no_return() -> None:
    m = load_map(MAPS / "hall.yaml")  # open to the north: some beams never return
    layout = sonar_ring(72)
    pose = (1.2, 2.0, 0.0)
    true = true_ranges(m.facets, layout, pose)
    for max_range in (2.0, 4.0, 100.0):
        scan, _ = simulate_scan(
            m.facets, layout, pose, RangeErrorModel(0, 0.01), np.random.default_rng(0), max_range=max_range
        )
        far = ~(true < max_range)
        assert np.isinf(scan.ranges[far]).all()
        assert np.isfinite(scan.ranges[~far]).all()
        assert np.isnan(scan.range_errors[far]).all()
        assert scan.range_max == max_range
    assert np.isinf(true).any()  # the opening


def test_seeded_determinism() -> None:
    layout = sonar_ring(24)
    args = (ROOM, layout, (2.0, 1.0, 0.4), RangeErrorModel(0.01, 0.02))
    a, ca = simulate_scan(*args, np.random.default_rng(42), outliers=3)
    b, cb = simulate_scan(*args, np.random.default_rng(42), outliers=3)
    c, _ = simulate_scan(*args, np.random.default_rng(43), outliers=3)
    assert np.array_equal(a.ranges, b.ranges) and np.array_equal(ca, cb)
    assert not np.array_equal(a.ranges, c.ranges)


def test_sonar_ring_and_layout_from_scan() -> None:
    ring = sonar_ring(8, radius=0.25, beam_width=math.radians(30))
    assert np.allclose(np.hypot(ring.mounts[:, 0], ring.mounts[:, 1]), 0.25)
    assert np.allclose(np.arctan2(ring.mounts[:, 1], ring.mounts[:, 0]) % (2 * math.pi), ring.angles)
    assert np.allclose(ring.half_widths, math.radians(15))
    assert len(set(ring.names)) == 8
    with pytest.raises(InputError):
        sonar_ring(0)
    scan, _ = simulate_scan(ROOM, ring, (2, 1, 0), RangeErrorModel(0, 0.02), np.random.default_rng(0))
    back = layout_from_scan(scan)
    assert np.array_equal(back.mounts, ring.mounts) and np.array_equal(back.angles, ring.angles)


def test_absolute_bound_with_no_return_is_silent() -> None:
    m = load_map(MAPS / "hall.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scan, _ = simulate_scan(
            m.facets,
            sonar_ring(24),
            (1.0, 1.0, 0.0),
            RangeErrorModel(0.05, 0.0),
            np.random.default_rng(0),
            max_range=3.0,
        )
    assert np.isinf(scan.ranges).any()
