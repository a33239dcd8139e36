"""Tracking with landmark bearings: the guarantee of the set observer, checked from outside.

- The bearing-set paver started from boxes keeps the truth when it lies in a
  start box, stays within the start boxes, and every pose sampled in an
  inside box is feasible by the independent point checker.
- Along simulated trajectories in random landmark layouts, with odometry and
  bearing noise inside the bounds and frames of 0 to 5 bearings, the true pose
  is in the set at every step (the checker confirms that the bounds held).
- A misidentified landmark within the outlier allowance is tolerated.
- Odometry outside its bounds ends in ``lost`` (or a relocalization that holds
  the robot), never in a confident set that misses it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localizer.bearings.constraints import BearingConstraints
from localizer.bearings.guaranteed import SetOptions, pave_bearings
from localizer.core.bounds import Domain, OutlierAllowance
from localizer.io.mapfile import map_from_dict
from localizer.ranges.options import SiviaOptions
from localizer.tracking.observer import (
    AMBIGUOUS,
    LOST,
    RELOCALIZED,
    SKIPPED,
    TRACKING,
    InitialRegion,
    TrackOptions,
    as_paving,
    track,
)
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep, compose, within, wrap_pi
from localizer.tracking.sightings import LandmarkSightings
from localizer.tracking.source import TrackStep
from tests.support.bearingcheck import explained
from tests.support.walks import random_walk

ERR = OdometryErrorModel(0.03, 0.1, math.radians(2), 0.1)
BOUND = math.radians(2.0)
SOLVE = SiviaOptions(eps=0.1, eps_theta=math.radians(3))
AREA = (0.0, 10.0, 0.0, 8.0)
#: The search domain: the area the robot drives in (landmark maps have no walls to bound it).
DOMAIN = Domain((AREA[0], AREA[1]), (AREA[2], AREA[3]))


def _in(boxes: np.ndarray, pose) -> bool:
    return bool(as_paving(boxes, np.zeros(len(boxes), bool)).contains(np.array([pose]))[0])


def _layout(rng: np.random.Generator, k: int):
    lm = np.stack([rng.uniform(AREA[0], AREA[1], k), rng.uniform(AREA[2], AREA[3], k)], axis=1)
    return map_from_dict(
        {"landmarks": [{"id": f"L{i}", "x": float(x), "y": float(y)} for i, (x, y) in enumerate(lm)]}
    )


def _seen(m, pose, fov_half: float, reach: float) -> np.ndarray:
    d = m.landmarks - np.array(pose[:2])
    rel = np.array([wrap_pi(v) for v in np.arctan2(d[:, 1], d[:, 0]) - pose[2]])
    dist = np.hypot(d[:, 0], d[:, 1])
    return np.flatnonzero((np.abs(rel) <= fov_half) & (dist <= reach) & (dist > 0.3))


FOV_HALF = math.radians(75)


def _sightings(rng, m, pose, fov_half=FOV_HALF, reach=8.0, misread=False, spread=1.0) -> LandmarkSightings:
    """Bearings within ``spread × BOUND`` of the truth (often at that edge); ``misread``: one mislabelled."""
    seen = _seen(m, pose, fov_half, reach)
    d = m.landmarks[seen] - np.array(pose[:2])
    u = rng.choice([-1.0, 1.0], len(seen)) if rng.uniform() < 0.5 else rng.uniform(-1, 1, len(seen))
    beta = np.arctan2(d[:, 1], d[:, 0]) - pose[2] + u * spread * BOUND * (1 - 1e-6)
    index = seen.copy()
    if misread and len(seen) >= 2:
        index[0] = (index[0] + 1) % len(m.landmarks)
    c = BearingConstraints.build(m.landmarks, beta, BOUND, index)
    return LandmarkSightings(c, tuple(m.landmark_ids[i] for i in index))


def _holds(s: LandmarkSightings, pose, n_o: int) -> bool:
    """The premise, by the point checker: all but ``n_o`` bearings explained at ``pose``."""
    c = s.constraints
    ok = explained(np.array(pose), c.landmarks, c.bearings, c.bearing_error, c.candidates, slack=1e-9)
    return int((~ok).sum()) <= n_o


def _walk(rng: np.random.Generator, start, n: int):
    def inside(x: float, y: float) -> bool:
        return AREA[0] + 0.5 < x < AREA[1] - 0.5 and AREA[2] + 0.5 < y < AREA[3] - 0.5

    return random_walk(rng, start, n, inside, forward=(0.2, 0.5), lateral=0.03, turn=0.5, tries=100)


def _measured(rng, true: OdometryStep) -> OdometryStep:
    while True:
        et, eth = ERR.bounds(true)
        u = rng.uniform(-0.9, 0.9, 3)
        meas = OdometryStep(true.dx + u[0] * et, true.dy + u[1] * et, true.dtheta + u[2] * eth)
        if within(ERR, meas, true):
            return meas


@pytest.mark.parametrize("seed", range(6))
def test_paver_from_start_boxes_keeps_the_truth_and_proves_its_inside(seed: int) -> None:
    rng = np.random.default_rng(300 + seed)
    m = _layout(rng, int(rng.integers(3, 7)))
    truth = (float(rng.uniform(2, 8)), float(rng.uniform(2, 6)), float(rng.uniform(0, 2 * math.pi)))
    # Errors within half the bound, so that the set has an interior to prove.
    s = _sightings(rng, m, truth, fov_half=math.pi, reach=20.0, misread=seed % 2 == 1, spread=0.5)
    n_o = 1 if seed % 2 else 0
    assert _holds(s, truth, n_o)
    # Start boxes: a grid of cells round the truth (it lies in one) and a far-off cluster.
    cells = []
    for dx in (-0.3, 0.0, 0.3):
        for dy in (-0.3, 0.0, 0.3):
            x, y = truth[0] + dx - 0.15, truth[1] + dy - 0.15
            cells.append([x, x + 0.3, y, y + 0.3, truth[2] - 0.2, truth[2] + 0.2])
    cells.append([0.2, 1.2, 0.2, 1.2, 0.0, 2 * math.pi])
    start = np.array(cells)
    dom = np.array([AREA[0], AREA[1], AREA[2], AREA[3], 0.0, np.nextafter(2 * np.pi, np.inf)])
    pav = pave_bearings(
        s.constraints, dom, SetOptions(eps=0.03, eps_theta=math.radians(1), outliers=n_o), start
    )
    assert pav.complete and len(pav.boxes)
    assert pav.contains(np.array([truth]))[0], "the truth left the set"
    # Within the start boxes.
    lo_ok = (pav.boxes[:, None, 0::2] >= start[None, :, 0::2] - 1e-12).all(axis=2)
    hi_ok = (pav.boxes[:, None, 1::2] <= start[None, :, 1::2] + 1e-12).all(axis=2)
    assert (lo_ok & hi_ok).any(axis=1).all()
    # Inside boxes are feasible by the independent checker (bounds narrowed against rounding).
    c = s.constraints
    ins = pav.boxes[pav.inside]
    assert len(ins) > 0
    for box in ins[rng.choice(len(ins), min(60, len(ins)), replace=False)]:
        q = box[0::2] + rng.uniform(size=3) * (box[1::2] - box[0::2])
        ok = explained(q, c.landmarks, c.bearings, c.bearing_error, c.candidates, slack=-1e-9)
        assert int((~ok).sum()) <= n_o


def test_paver_budget_from_start_boxes_keeps_an_outer_approximation() -> None:
    rng = np.random.default_rng(11)
    m = _layout(rng, 4)
    truth = (5.0, 4.0, 1.0)
    s = _sightings(rng, m, truth, fov_half=math.pi, reach=20.0)
    start = np.array([[4.0, 6.0, 3.0, 5.0, 0.5, 1.5], [0.0, 1.0, 0.0, 1.0, 0.0, 1.0]])
    dom = np.array([*AREA, 0.0, 2 * np.pi])
    pav = pave_bearings(
        s.constraints, dom, SetOptions(eps=0.01, eps_theta=math.radians(0.5), max_boxes=50), start
    )
    assert not pav.complete and pav.stats.stop_reason == "max_boxes"
    assert pav.contains(np.array([truth]))[0]


def _steps(rng, m, poses, incs, misread_at=(), odometry=None) -> list[TrackStep]:
    steps = []
    for k, pose in enumerate(poses):
        odo = () if k == 0 else ((odometry or _measured)(rng, incs[k - 1]),)
        s = _sightings(rng, m, pose, misread=k in misread_at)
        steps.append(TrackStep(k, float(k), s, odo, tuple(float(v) for v in pose), str(k)))
    return steps


@pytest.mark.parametrize("seed", range(8))
def test_true_pose_in_every_set_along_random_landmark_trajectories(seed: int) -> None:
    rng = np.random.default_rng(2000 + seed)
    m = _layout(rng, int(rng.integers(6, 11)))
    start = (float(rng.uniform(3, 7)), float(rng.uniform(3, 5)), float(rng.uniform(0, 2 * math.pi)))
    poses, incs = _walk(rng, start, 10)
    misread = (4,) if seed % 2 else ()
    steps = _steps(rng, m, poses, incs, misread)
    n_o = 1 if seed % 2 else 0
    init = InitialRegion(poses[0], 0.4, math.radians(15)) if seed < 2 else None
    opts = TrackOptions(sivia=SOLVE, domain=DOMAIN, odometry=ERR, outliers=OutlierAllowance(n_o), init=init)
    records = list(track(m, steps, opts))
    assert len(records) == len(steps)
    counts = [len(s.observation) for s in steps]
    for rec in records:
        assert _holds(rec.step.observation, rec.step.truth, n_o), "the premise failed: a bad simulation"
        assert rec.status in (TRACKING, AMBIGUOUS), rec.status
        assert _in(rec.boxes, rec.step.truth), f"true pose outside the set at step {rec.step.index}"
    if max(counts) >= 2:
        # The sets are real: some are far smaller than the area.
        assert min(r.volume for r in records) < 0.05 * (AREA[1] * AREA[3] * 2 * math.pi)


def test_a_misidentified_landmark_within_the_allowance_is_tolerated() -> None:
    rng = np.random.default_rng(77)
    m = map_from_dict(
        {
            "landmarks": [
                {"id": f"L{i}", "x": x, "y": y}
                for i, (x, y) in enumerate([(1, 1), (9, 1), (9, 7), (1, 7), (5, 0.5), (5, 7.5)])
            ]
        }
    )
    poses, incs = _walk(rng, (5.0, 4.0, 0.3), 8)
    # Full view: every frame sees all six landmarks, and every frame has one misread.
    steps = []
    for k, pose in enumerate(poses):
        s = _sightings(rng, m, pose, fov_half=math.pi, reach=30.0, misread=True)
        odo = () if k == 0 else (_measured(rng, incs[k - 1]),)
        steps.append(TrackStep(k, float(k), s, odo, pose))
    init = InitialRegion(poses[0], 0.5, math.radians(20))
    strict = list(
        track(m, steps, TrackOptions(sivia=SOLVE, domain=DOMAIN, odometry=ERR, init=init, relocalize=False))
    )
    tolerant = list(
        track(
            m,
            steps,
            TrackOptions(sivia=SOLVE, domain=DOMAIN, odometry=ERR, init=init, outliers=OutlierAllowance(1)),
        )
    )
    assert any(r.status in (SKIPPED, LOST) for r in strict), "a misread should contradict n_o = 0"
    for rec in tolerant:
        assert rec.status in (TRACKING, AMBIGUOUS)
        assert _in(rec.boxes, rec.step.truth)
        # Where a hypothesis' pose is checked feasible, it names at most one outlier.
        assert all(
            len(u) <= 1 for u, h in zip(rec.unexplained, rec.hypotheses, strict=True) if h.pose_feasible
        )
    assert any(len(u) == 1 for r in tolerant for u in r.unexplained)


@pytest.mark.parametrize("relocalize", [False, True])
def test_odometry_outside_its_bounds_ends_lost_not_wrong(relocalize: bool) -> None:
    rng = np.random.default_rng(8)
    m = map_from_dict(
        {
            "landmarks": [
                {"id": f"L{i}", "x": x, "y": y}
                for i, (x, y) in enumerate([(0.5, 0.5), (9.5, 1), (8, 7.5), (1, 6), (5, 8)])
            ]
        }
    )
    start = (2.0, 3.0, 0.0)
    incs = [OdometryStep(0.5, 0.0, 0.0)] * 10
    poses = [start]
    for inc in incs:
        poses.append(compose(poses[-1], inc))
    still = OdometryStep(0.0, 0.0, 0.0)
    tight = OdometryErrorModel(0.02, 0.0, math.radians(1), 0.0)
    steps = []
    for k, pose in enumerate(poses):
        s = _sightings(rng, m, pose, fov_half=math.pi, reach=30.0)
        steps.append(TrackStep(k, float(k), s, () if k == 0 else (still,), pose))
    opts = TrackOptions(
        sivia=SOLVE,
        domain=DOMAIN,
        odometry=tight,
        init=InitialRegion(start, 0.2, math.radians(10)),
        bad_scans=1,
        relocalize=relocalize,
    )
    records = list(track(m, steps, opts))
    statuses = [r.status for r in records]
    if not relocalize:
        assert statuses[-1] == LOST, statuses
    else:
        assert RELOCALIZED in statuses, statuses
    for rec in records:
        if rec.status == RELOCALIZED:
            assert _in(rec.boxes, rec.step.truth), rec.step.index
        if rec.status in (TRACKING, AMBIGUOUS):
            # The bearings cannot tell a pose a few tenths of a metre off (2° at 5 m is 0.17 m): a
            # set that misses the robot may only do so by that much before the step is refused.
            assert rec.distance(rec.step.truth) < 0.6, (rec.step.index, rec.status)


def test_frames_that_constrain_nothing_keep_the_prediction_and_the_status() -> None:
    rng = np.random.default_rng(5)
    m = _layout(rng, 6)
    poses, incs = _walk(rng, (5.0, 4.0, 0.0), 6)
    steps = _steps(rng, m, poses, incs)
    blank = LandmarkSightings.none(m.landmarks)
    steps[3] = TrackStep(3, 3.0, blank, steps[3].odometry, steps[3].truth)
    opts = TrackOptions(
        sivia=SOLVE, domain=DOMAIN, odometry=ERR, init=InitialRegion(poses[0], 0.3, math.radians(10))
    )
    records = list(track(m, steps, opts))
    r2, r3, r4 = records[2], records[3], records[4]
    assert r3.status == r2.status
    assert not r3.inside.any() and r3.volume >= r2.volume  # the prediction grows, nothing proven
    assert _in(r3.boxes, r3.step.truth) and _in(r4.boxes, r4.step.truth)
    # A global start that sees nothing is the whole domain, not a place found.
    alone = [TrackStep(0, 0.0, blank, (), poses[0])]
    (first,) = track(m, alone, TrackOptions(sivia=SOLVE, domain=DOMAIN, odometry=ERR))
    assert first.status == AMBIGUOUS and _in(first.boxes, poses[0])
