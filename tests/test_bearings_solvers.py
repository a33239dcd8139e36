"""The bearing solvers: exact recovery, the closed form, degeneracy, statistics, outliers."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from localizer.bearings.robust import solve_robust, solve_robust_batch
from localizer.bearings.solve import (
    CHI2_ALPHA,
    METHODS,
    _chi2_sf_scalar,
    chi2_sf,
    crb,
    solve_batch,
    solve_bearings,
    wrap_angle,
)
from localizer.bearings.total import total_pose


def bearings_from(landmarks: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Exact bearings (robot frame) of ``landmarks`` ``(..., N, 2)`` seen from ``pose`` ``(..., 3)``."""
    d = landmarks - pose[..., None, :2]
    return wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - pose[..., None, 2])


def position_std_per_rad(landmarks: np.ndarray, pose: np.ndarray) -> float:
    """√trace of the position part of (JᵀJ)⁻¹: metres of error per radian of noise (written out here)."""
    d = landmarks - pose[:2]
    r2 = (d**2).sum(axis=1)
    j = np.column_stack([d[:, 1] / r2, -d[:, 0] / r2, -np.ones(len(d))])
    return math.sqrt(np.trace(np.linalg.inv(j.T @ j)[:2, :2]))


def random_layout(rng: np.random.Generator, n: int, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Landmarks in a 20 m square and a robot inside it, shifted by ``offset``; well conditioned."""
    while True:
        lm = rng.uniform(-10, 10, (n, 2))
        pose = np.array([*rng.uniform(-6, 6, 2), rng.uniform(0, 2 * np.pi)])
        dist = np.hypot(*(lm - pose[:2]).T)
        # Exclude near-degenerate draws: a landmark on the robot, or a pose barely fixed.
        if dist.min() > 0.5 and position_std_per_rad(lm, pose) < 200.0:
            lm = lm + offset
            pose = pose + np.array([offset, offset, 0.0])
            return lm, pose


def heading_error(a: float, b: float) -> float:
    return abs(float(wrap_angle(a - b)))


# --------------------------------------------------------------------------- exact recovery


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_exact_recovery_without_noise(method: str, offset: float) -> None:
    rng = np.random.default_rng(11 if offset else 5)
    for n in range(3, 21):
        for _ in range(6):
            lm, pose = random_layout(rng, n, offset)
            sol = solve_bearings(lm, bearings_from(lm, pose), method=method)
            assert sol.status == "ok", (n, sol.status)
            assert math.hypot(*(sol.pose[:2] - pose[:2])) < 1e-6, (n, sol.pose, pose)
            assert heading_error(sol.pose[2], pose[2]) < 1e-9
            assert 0.0 <= sol.pose[2] < 2 * np.pi
            assert np.all(np.abs(sol.residuals) < 1e-7)
            assert sol.method == ("total" if n == 3 else method)


@pytest.mark.parametrize("method", METHODS)
def test_batch_with_mixed_counts_matches_single_scans(method: str) -> None:
    rng = np.random.default_rng(3)
    counts = [3, 4, 7, 12, 5, 9]
    width = max(counts)
    lm = np.zeros((len(counts), width, 2))
    beta = np.zeros((len(counts), width))
    mask = np.zeros((len(counts), width), dtype=bool)
    singles = []
    for i, n in enumerate(counts):
        lmi, pose = random_layout(rng, n, 250.0)
        b = bearings_from(lmi, pose) + rng.normal(0, 0.01, n)
        lm[i, :n], beta[i, :n], mask[i, :n] = lmi, b, True
        singles.append(solve_bearings(lmi, b, sigmas=0.01, method=method))
    # Padding holds garbage that the mask must hide.
    lm[~mask] = 1e9
    beta[~mask] = np.nan
    batch = solve_batch(lm, beta, mask, np.full(beta.shape, 0.01), method)
    for i, single in enumerate(singles):
        got = batch.scan(i)
        assert got.status == single.status
        # The two paths sum in different orders: equal to rounding, amplified by the conditioning.
        np.testing.assert_allclose(got.pose, single.pose, rtol=0, atol=1e-7)
        np.testing.assert_allclose(got.covariance, single.covariance, rtol=1e-6, atol=1e-15)
        np.testing.assert_allclose(got.residuals, single.residuals, atol=1e-8)
        assert got.chi2 == pytest.approx(single.chi2, rel=1e-6, nan_ok=True)


def test_large_batch_is_solved_in_blocks_like_one() -> None:
    rng = np.random.default_rng(8)
    nb, n = 9000, 6
    lm = rng.uniform(-10, 10, (nb, n, 2))
    pose = np.column_stack([rng.uniform(-3, 3, (nb, 2)), rng.uniform(0, 6, nb)])
    beta = bearings_from(lm, pose) + rng.normal(0, 0.005, (nb, n))
    big = solve_batch(lm, beta)
    for i in (0, 4321, nb - 1):
        np.testing.assert_allclose(big.poses[i], solve_bearings(lm[i], beta[i]).pose, atol=1e-9)


# --------------------------------------------------------------------------- three landmarks


def test_total_fits_three_noisy_bearings_exactly_and_matches_the_general_solver() -> None:
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(300):
        lm, pose = random_layout(rng, 3, 40.0)
        beta = bearings_from(lm, pose) + rng.normal(0, 0.02, 3)
        closed, _, ok = total_pose(lm, beta)
        general = solve_bearings(lm, beta, method="linear", closed_form=False)
        # Only physical fits: with a landmark behind its bearing, ml rightly moves away.
        if not ok or general.status != "ok":
            continue
        checked += 1
        # Three bearings, three unknowns: both fit them exactly (up to a landmark behind).
        assert np.all(np.abs(np.sin(bearings_from(lm, closed) - beta)) < 1e-8)
        assert math.hypot(*(closed[:2] - general.pose[:2])) < 1e-7 * (1 + np.abs(lm).max())
        assert heading_error(closed[2], general.pose[2]) < 1e-7
        for method in ("shimshoni", "ml"):
            other = solve_bearings(lm, beta, method=method, closed_form=False)
            assert math.hypot(*(closed[:2] - other.pose[:2])) < 1e-6 * (1 + np.abs(lm).max())
    assert checked > 250


def test_total_handles_a_pair_aligned_with_the_robot() -> None:
    lm = np.array([[1.0, 0.0], [3.0, 0.0], [0.0, 2.0]])  # robot at the origin, in line with L1 and L2
    pose = np.array([0.0, 0.0, 0.7])
    for order in ([0, 1, 2], [1, 2, 0], [2, 0, 1], [0, 2, 1]):
        got, _, ok = total_pose(lm[order], bearings_from(lm[order], pose))
        assert ok
        np.testing.assert_allclose(got, pose, atol=1e-12)


# --------------------------------------------------------------------------- degeneracy


def test_robot_on_the_danger_circle_is_not_answered() -> None:
    lm = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])  # circumcircle: centre (2, 1.5), radius 2.5
    pose = np.array([2 + 2.5 * math.cos(0.9), 1.5 + 2.5 * math.sin(0.9), 0.3])
    sol = solve_bearings(lm, bearings_from(lm, pose), sigmas=0.01)
    assert sol.status == "degenerate"
    assert not np.isfinite(sol.covariance).any()


def test_robot_near_the_danger_circle_is_flagged_with_a_wide_covariance() -> None:
    lm = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])
    near = np.array([2 + 2.47 * math.cos(0.9), 1.5 + 2.47 * math.sin(0.9), 0.3])
    inside = np.array([1.2, 1.0, 0.3])
    sol_near = solve_bearings(lm, bearings_from(lm, near), sigmas=0.01)
    sol_in = solve_bearings(lm, bearings_from(lm, inside), sigmas=0.01)
    assert "near_danger_circle" in sol_near.conditioning.flags
    assert "near_danger_circle" not in sol_in.conditioning.flags
    assert sol_near.conditioning.rcond < 0.01 * sol_in.conditioning.rcond
    std_near = math.sqrt(np.trace(sol_near.covariance[:2, :2]))
    std_in = math.sqrt(np.trace(sol_in.covariance[:2, :2]))
    assert std_near > 10 * std_in


def test_many_concyclic_landmarks_with_the_robot_on_their_circle_are_degenerate() -> None:
    ang = np.array([0.1, 1.0, 2.2, 3.0, 4.4])
    lm = 5.0 * np.column_stack([np.cos(ang), np.sin(ang)])
    pose = np.array([5 * math.cos(5.5), 5 * math.sin(5.5), 1.0])
    for method in METHODS:
        sol = solve_bearings(lm, bearings_from(lm, pose), method=method)
        assert sol.status == "degenerate", method


def test_collinear_landmarks_with_the_robot_in_line_are_degenerate() -> None:
    lm = np.column_stack([np.arange(1.0, 6.0), np.zeros(5)])
    sol = solve_bearings(lm, bearings_from(lm, np.array([-3.0, 0.0, 0.4])))
    assert sol.status == "degenerate"


def test_collinear_landmarks_seen_from_aside_are_flagged_but_solved() -> None:
    lm = np.column_stack([np.arange(0.0, 10.0, 2.0), np.zeros(5)])
    pose = np.array([4.0, 3.0, 1.0])
    sol = solve_bearings(lm, bearings_from(lm, pose))
    assert sol.status == "ok"
    assert "collinear_landmarks" in sol.conditioning.flags
    np.testing.assert_allclose(sol.pose, pose, atol=1e-8)


def test_landmarks_in_a_narrow_cone_are_flagged() -> None:
    lm = np.array([[50.0, -3.0], [52.0, 0.0], [49.0, 2.5], [55.0, 1.0]])
    wide = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [0.0, -5.0]])
    pose = np.array([0.0, 0.0, 0.0])
    narrow_sol = solve_bearings(lm, bearings_from(lm, pose), sigmas=0.01)
    wide_sol = solve_bearings(wide, bearings_from(wide, pose), sigmas=0.01)
    assert "narrow_cone" in narrow_sol.conditioning.flags
    assert "narrow_cone" not in wide_sol.conditioning.flags
    assert wide_sol.conditioning.flags == ()
    assert narrow_sol.conditioning.position_error_per_deg > 50 * wide_sol.conditioning.position_error_per_deg


def test_a_landmark_behind_its_bearing_fails_the_cheirality_check() -> None:
    lm = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [0.0, -5.0], [3.0, 3.0]])
    pose = np.array([0.5, -0.5, 0.2])
    beta = bearings_from(lm, pose)
    beta[1] += np.pi  # the line through the landmark still fits: only the ray is wrong
    sol = solve_bearings(lm, beta, sigmas=0.001)
    assert not sol.cheirality_ok
    assert sol.status == "inconsistent"
    assert "landmark_behind" in sol.conditioning.flags
    assert sol.in_front.tolist() == [True, False, True, True, True]


def test_fewer_than_three_bearings() -> None:
    lm = np.array([[5.0, 0.0], [0.0, 5.0]])
    sol = solve_bearings(lm, bearings_from(lm, np.zeros(3)))
    assert sol.status == "too_few"
    assert not np.isfinite(sol.pose).any()


# --------------------------------------------------------------------------- statistics


def circle_trials(rng: np.random.Generator, trials: int, n: int, sigma: float) -> tuple[np.ndarray, ...]:
    """Landmarks spread round a circle of 10 m, robot near its centre, noisy bearings."""
    ang = np.arange(n) * 2 * np.pi / n + rng.uniform(0, 2 * np.pi, (trials, 1))
    ang = ang + rng.uniform(-0.4, 0.4, (trials, n)) * np.pi / n
    lm = 10.0 * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    pose = np.column_stack([rng.uniform(-2.5, 2.5, (trials, 2)), rng.uniform(0, 2 * np.pi, trials)])
    beta = bearings_from(lm, pose) + rng.normal(0, sigma, (trials, n))
    return lm, pose, beta


def test_shimshoni_and_ml_reach_the_cramer_rao_bound() -> None:
    rng = np.random.default_rng(2024)
    sigma = math.radians(1.0)
    lm, pose, beta = circle_trials(rng, 3000, 6, sigma)
    bound = crb(lm, pose, sigma)
    crb_rms = math.sqrt(np.mean(bound[:, 0, 0] + bound[:, 1, 1]))
    rms = {}
    for method in METHODS:
        est = solve_batch(lm, beta, method=method).poses
        rms[method] = math.sqrt(np.mean(np.sum((est[:, :2] - pose[:, :2]) ** 2, axis=1)))
    assert rms["shimshoni"] / crb_rms < 1.06
    assert rms["ml"] / crb_rms < 1.06
    assert abs(rms["shimshoni"] / rms["ml"] - 1) < 0.01


def test_reweighting_beats_the_plain_linear_system_when_ranges_differ() -> None:
    rng = np.random.default_rng(5)
    trials, n, sigma = 3000, 6, math.radians(1.0)
    # Landmarks at very different ranges: the plain rows over-weight the far ones.
    lm = np.concatenate([rng.uniform(-3, 3, (trials, 3, 2)), rng.uniform(-30, 30, (trials, 3, 2))], axis=1)
    pose = np.column_stack([rng.uniform(-1, 1, (trials, 2)), rng.uniform(0, 6, trials)])
    beta = bearings_from(lm, pose) + rng.normal(0, sigma, (trials, n))
    err = {}
    for method in ("linear", "shimshoni"):
        sol = solve_batch(lm, beta, method=method)
        ok = sol.status == "ok"
        err[method] = np.median(np.hypot(*(sol.poses[ok, :2] - pose[ok, :2]).T))
    assert err["shimshoni"] < 0.9 * err["linear"]


def test_ml_never_ends_above_its_starting_cost() -> None:
    rng = np.random.default_rng(9)
    lm, _, beta = circle_trials(rng, 500, 5, math.radians(3.0))
    cost = {}
    for method in ("shimshoni", "ml"):
        e = solve_batch(lm, beta, method=method).residuals
        cost[method] = np.sum(e * e, axis=1)
    assert np.all(cost["ml"] <= cost["shimshoni"] * (1 + 1e-12))
    assert np.mean(cost["ml"] < cost["shimshoni"]) > 0.5


def nees(est: np.ndarray, pose: np.ndarray, cov: np.ndarray) -> np.ndarray:
    err = est - pose
    err[:, 2] = wrap_angle(err[:, 2])
    return np.einsum("bi,bij,bj->b", err, np.linalg.inv(cov), err)


def test_reported_covariance_is_calibrated_with_known_sigma() -> None:
    rng = np.random.default_rng(77)
    sigma = math.radians(0.5)
    lm, pose, beta = circle_trials(rng, 4000, 6, sigma)
    sol = solve_batch(lm, beta, sigmas=np.full(beta.shape, sigma))
    assert 2.8 < np.mean(nees(sol.poses, pose, sol.covariances)) < 3.2
    # And the χ² test keeps its false-alarm rate.
    assert np.mean(sol.p_value < CHI2_ALPHA) < 3 * CHI2_ALPHA + 0.002


def test_covariance_with_estimated_sigma_follows_the_f_distribution() -> None:
    rng = np.random.default_rng(78)
    n = 10
    lm, pose, beta = circle_trials(rng, 4000, n, math.radians(1.0))
    sol = solve_batch(lm, beta)
    assert sol.sigma_estimated.all()
    assert np.median(sol.sigma) == pytest.approx(math.radians(1.0), rel=0.08)
    # With σ estimated on ν = n − 3 dof, NEES/3 is F(3, ν): mean 3ν/(ν − 2).
    nu = n - 3
    assert np.mean(nees(sol.poses, pose, sol.covariances)) == pytest.approx(3 * nu / (nu - 2), rel=0.1)
    assert np.isnan(sol.chi2).all()


def test_per_bearing_sigma_weighs_the_bearings() -> None:
    lm = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [0.0, -5.0], [4.0, 4.0]])
    pose = np.array([0.3, 0.2, 0.1])
    beta = bearings_from(lm, pose)
    beta[4] += 0.05  # a bad bearing, declared as such
    sig = np.array([0.001, 0.001, 0.001, 0.001, 1.0])
    trusted = solve_bearings(lm, beta, sigmas=sig)
    equal = solve_bearings(lm, beta, sigmas=0.001)
    err_trusted = math.hypot(*(trusted.pose[:2] - pose[:2]))
    err_equal = math.hypot(*(equal.pose[:2] - pose[:2]))
    assert err_trusted < 0.05 * err_equal
    assert trusted.status == "ok" and equal.status == "inconsistent"


def test_chi2_survival_function() -> None:
    x = np.array([0.0, 0.5, 3.841459, 6.634897, 11.3449, 20.0, 100.0, 1e4])
    for dof in (1, 2, 3, 5, 8, 15):
        vec = chi2_sf(x, np.full(len(x), dof))
        scalar = [_chi2_sf_scalar(float(v), dof) for v in x]
        np.testing.assert_allclose(vec, scalar, rtol=2e-6, atol=1e-12)
        assert vec[0] == 1.0 and np.all(np.diff(vec) <= 0)
    # Reference values: the 5 % and 1 % points.
    assert chi2_sf(np.array([3.841459]), np.array([1]))[0] == pytest.approx(0.05, rel=1e-5)
    assert chi2_sf(np.array([11.3449]), np.array([3]))[0] == pytest.approx(0.01, rel=1e-4)
    assert chi2_sf(np.array([37.5662]), np.array([20]))[0] == pytest.approx(0.01, rel=1e-4)


# --------------------------------------------------------------------------- outliers


def test_outlier_rejection_finds_misidentified_landmarks() -> None:
    rng = np.random.default_rng(31)
    sigma = math.radians(1.0)
    trials, n = 300, 10
    lm, pose, clean = circle_trials(rng, trials, n, sigma)
    corrupted = clean.copy()
    bad = np.zeros((trials, n), dtype=bool)
    for i in range(trials):
        k = rng.choice(n, 2, replace=False)
        corrupted[i, k] = clean[i, k] + rng.choice([-1, 1], 2) * rng.uniform(0.2, np.pi, 2)
        bad[i, k] = True
    ref = solve_batch(lm, clean).poses
    rms_clean = math.sqrt(np.mean(np.sum((ref[:, :2] - pose[:, :2]) ** 2, axis=1)))
    for kwargs in ({"sigmas": np.full((trials, n), sigma)}, {}, {"max_outliers": 2}):
        sol = solve_robust_batch(lm, corrupted, **kwargs)
        rms = math.sqrt(np.mean(np.sum((sol.poses[:, :2] - pose[:, :2]) ** 2, axis=1)))
        assert rms < 1.4 * rms_clean, kwargs
        assert np.mean((sol.inliers & bad).any(axis=1)) < 0.02
        assert np.mean(sol.status == "ok") > 0.95
    plain = solve_batch(lm, corrupted, sigmas=np.full((trials, n), sigma))
    assert np.mean(plain.status == "inconsistent") > 0.95


def test_max_outliers_is_a_bound() -> None:
    rng = np.random.default_rng(4)
    lm, pose, beta = circle_trials(rng, 1, 9, math.radians(0.5))
    beta = beta[0].copy()
    beta[[1, 4, 6]] += np.array([0.5, -0.9, 1.7])
    one = solve_robust(lm[0], beta, sigmas=math.radians(0.5), max_outliers=1)
    assert (~one.inliers).sum() <= 1
    assert one.status == "inconsistent"  # three wrong bearings cannot hide behind one
    auto = solve_robust(lm[0], beta, sigmas=math.radians(0.5))
    assert np.flatnonzero(~auto.inliers).tolist() == [1, 4, 6]
    assert auto.status == "ok"
    # The same pose as a solve told which bearings are good.
    oracle = solve_bearings(lm[0], beta, sigmas=math.radians(0.5), use=auto.inliers)
    np.testing.assert_allclose(auto.pose, oracle.pose, atol=1e-12)
    assert math.hypot(*(auto.pose[:2] - pose[0, :2])) < 0.25


def test_four_bearings_cannot_name_an_outlier() -> None:
    lm = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [0.0, -5.0]])
    beta = bearings_from(lm, np.array([0.5, 0.5, 0.0]))
    beta[2] += 0.3
    sol = solve_robust(lm, beta, sigmas=0.001)
    assert sol.inliers.all()
    assert sol.status == "inconsistent"


def test_noise_free_data_keep_every_bearing() -> None:
    rng = np.random.default_rng(6)
    lm, pose = random_layout(rng, 12, 1e5)
    sol = solve_robust(lm, bearings_from(lm, pose))
    assert sol.inliers.all()
    assert math.hypot(*(sol.pose[:2] - pose[:2])) < 1e-6


# --------------------------------------------------------------------------- real data

MRCLAM = Path(__file__).resolve().parents[2] / "shared" / "data" / "mrclam" / "dataset6_bearing_snapshots.csv"


def test_mrclam_snapshots_against_vicon() -> None:
    if not MRCLAM.exists():
        pytest.skip(f"MRCLAM snapshots not found at {MRCLAM}")
    groups: dict[str, list[dict[str, str]]] = {}
    with MRCLAM.open(newline="") as fh:
        for row in csv.DictReader(fh):
            groups.setdefault(row["snapshot_id"], []).append(row)
    width = max(len(g) for g in groups.values())
    lm = np.zeros((len(groups), width, 2))
    beta = np.full((len(groups), width), np.nan)
    truth = np.zeros((len(groups), 3))
    for i, rows in enumerate(groups.values()):
        for j, r in enumerate(rows):
            lm[i, j] = float(r["landmark_x"]), float(r["landmark_y"])
            beta[i, j] = float(r["bearing_rad"])
        truth[i] = float(rows[0]["gt_x"]), float(rows[0]["gt_y"]), float(rows[0]["gt_theta"])
    counts = np.isfinite(beta).sum(axis=1)
    sol = solve_batch(lm, beta, sigmas=np.full(beta.shape, math.radians(0.5)))
    err = np.hypot(*(sol.poses[:, :2] - truth[:, :2]).T)
    many = counts >= 6
    assert np.median(err[many]) < 0.1  # 7 cm measured
    assert np.mean(sol.status[counts >= 4] == "ok") > 0.95
    # Three clustered landmarks in a narrow field of view: mostly flagged, rightly.
    flagged = np.array([bool(f) for f in sol.flags[counts == 3]])
    assert flagged.mean() > 0.9
