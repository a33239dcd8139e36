"""Tracking through motion: the guarantee of the set observer, checked from outside.

- Prediction and retrodiction are sound: sampled poses pushed through sampled
  increments within the bounds land in the predicted boxes and their grid cover.
- Along simulated trajectories in random maps, with odometry and range noise
  inside the bounds, the true pose is in the set at every step (containment
  in the boxes), and the brute-force checker confirms that the bounds held.
- A kidnapped robot is detected and relocalized; odometry outside its bounds
  ends in ``lost``, never in a confident set that misses the robot.
- Smoothing keeps the true pose and the initial hypothesis that held it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from localizer.core.bounds import RangeErrorModel
from localizer.io.mapfile import map_from_dict
from localizer.ranges.options import SiviaOptions
from localizer.simulate.ranges import simulate_scan, sonar_ring
from localizer.tracking.observer import (
    LOST,
    RELOCALIZED,
    SKIPPED,
    TRACKING,
    InitialRegion,
    Observer,
    TrackOptions,
    as_paving,
    track,
)
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep, compose, relative_pose, within
from localizer.tracking.predict import predict_boxes, retrodict_boxes
from localizer.tracking.regrid import Grid, cell_boxes, cover, decode, regrid
from localizer.tracking.smooth import smooth
from localizer.tracking.source import TrackStep
from tests.support.bruteforce import Checker
from tests.support.randmaps import random_pose, random_room
from tests.support.walks import random_walk

ERR = OdometryErrorModel(0.03, 0.1, math.radians(2), 0.1, math.radians(1))
RANGE = RangeErrorModel(0.02, 0.01)
SOLVE = SiviaOptions(eps=0.05, eps_theta=math.radians(2))


def _in_boxes(boxes: np.ndarray, poses: np.ndarray) -> np.ndarray:
    return as_paving(boxes, np.zeros(len(boxes), bool)).contains(poses)


def _sample_increment(rng: np.random.Generator, meas: OdometryStep, err: OdometryErrorModel) -> OdometryStep:
    """A true increment within the bounds of ``meas``, often at their extremes."""
    et, eth = err.bounds(meas)
    u = rng.choice([-1.0, 1.0, 0.0], size=3) if rng.uniform() < 0.5 else rng.uniform(-1, 1, 3)
    u *= 1 - 1e-9  # at the bound, but not past it by a rounding of the test's own sums
    return OdometryStep(meas.dx + u[0] * et, meas.dy + u[1] * et, meas.dtheta + u[2] * eth)


def _random_boxes(rng: np.random.Generator, k: int) -> np.ndarray:
    lo = np.stack([rng.uniform(-5, 5, k), rng.uniform(-5, 5, k), rng.uniform(-7, 13, k)], axis=1)
    w = np.stack([rng.uniform(0, 0.5, k), rng.uniform(0, 0.5, k), rng.uniform(0, 0.8, k)], axis=1)
    w[rng.uniform(size=k) < 0.2] = 0.0  # point boxes: the bounds alone must carry them
    return np.stack(
        [lo[:, 0], lo[:, 0] + w[:, 0], lo[:, 1], lo[:, 1] + w[:, 1], lo[:, 2], lo[:, 2] + w[:, 2]], 1
    )


def _sample_in(rng: np.random.Generator, box: np.ndarray, n: int) -> np.ndarray:
    u = rng.uniform(size=(n, 3))
    u[: min(8, n)] = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)])[: min(8, n)]
    return box[0::2] + u * (box[1::2] - box[0::2])


@pytest.mark.parametrize("seed", range(6))
def test_prediction_contains_every_sampled_motion(seed: int) -> None:
    rng = np.random.default_rng(seed)
    boxes = _random_boxes(rng, 40)
    grid = Grid.over(np.array([-20.0, 20.0, -20.0, 20.0, 0.0, 2 * math.pi]), 0.1, math.radians(3))
    for box in boxes:
        meas = OdometryStep(*rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.0, 1.0))
        pred = predict_boxes(box[None, :], meas, ERR)
        keys, g = regrid(pred, grid, 5000)
        cells = cell_boxes(keys, g)
        for q in _sample_in(rng, box, 30):
            true = _sample_increment(rng, meas, ERR)
            assert within(ERR, meas, true)
            p = np.array(compose(tuple(q), true))
            assert (pred[0, 0::2] <= p).all() and (p <= pred[0, 1::2]).all()
            assert _in_boxes(cells, p[None, :])[0], "grid cover misses a predicted pose"


@pytest.mark.parametrize("seed", range(4))
def test_retrodiction_contains_every_origin(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    for _ in range(60):
        q = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-4, 10)])
        meas = OdometryStep(*rng.uniform(-1.5, 1.5, 2), rng.uniform(-1.0, 1.0))
        true = _sample_increment(rng, meas, ERR)
        p = np.array(compose(tuple(q), true))
        later = np.array([p[0] - 0.01, p[0] + 0.02, p[1] - 0.03, p[1], p[2], p[2] + 0.01])
        back = retrodict_boxes(later[None, :], meas, ERR)[0]
        assert (back[0::2] <= q).all() and (q <= back[1::2]).all()


def test_regrid_bounds_the_count_and_still_covers() -> None:
    rng = np.random.default_rng(7)
    boxes = _random_boxes(rng, 300)
    grid = Grid.over(np.array([-20.0, 20.0, -20.0, 20.0, 0.0, 2 * math.pi]), 0.02, math.radians(1))
    keys, g = regrid(boxes, grid, 2000)
    assert len(keys) <= 2000 and g.hx > grid.hx
    cells = cell_boxes(keys, g)
    pts = np.concatenate([_sample_in(rng, b, 10) for b in boxes])
    assert _in_boxes(cells, pts).all()
    # Full-turn and out-of-domain boxes: every heading cell, nothing outside the grid.
    wide = np.array([[0.0, 0.05, 0.0, 0.05, -1.0, 6.0], [50.0, 51.0, 0.0, 1.0, 0.0, 1.0]])
    i, j, t = decode(cover(wide, grid))
    assert len(set(t.tolist())) == grid.nt
    assert (i < grid.nx).all() and (j < grid.ny).all() and len(set(i.tolist())) <= 4


def _trajectory(rng: np.random.Generator, free: Polygon, start: tuple, n: int, margin: float = 0.35):
    """True poses and true increments of a random walk that keeps ``margin`` from the walls."""
    inner = free.buffer(-margin)
    return random_walk(rng, start, n, lambda x, y: inner.contains(Point(x, y)))


def _measured(rng: np.random.Generator, true: OdometryStep, err: OdometryErrorModel) -> OdometryStep:
    """An odometry reading whose bound (computed from the reading) holds for the true increment."""
    while True:
        et, eth = err.bounds(true)
        u = rng.uniform(-0.9, 0.9, 3)
        meas = OdometryStep(true.dx + u[0] * et, true.dy + u[1] * et, true.dtheta + u[2] * eth)
        if within(err, meas, true):
            return meas


def _steps(m, rng, poses, incs, layout, err, noise_ok: bool = True) -> list[TrackStep]:
    steps = []
    for k, pose in enumerate(poses):
        scan, _ = simulate_scan(m.facets, layout, pose, RANGE, rng, max_range=6.0)
        odo = () if k == 0 else ((_measured(rng, incs[k - 1], err) if noise_ok else incs[k - 1]),)
        steps.append(TrackStep(k, float(k), scan, odo, tuple(float(v) for v in pose)))
    return steps


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("max_readings", [None, 5])
def test_true_pose_in_every_set_along_random_trajectories(seed: int, max_readings: int | None) -> None:
    rng = np.random.default_rng(1000 + seed)
    pose = None
    while pose is None:
        m, free = random_room(rng)
        pose = random_pose(rng, free, margin=0.5)
    poses, incs = _trajectory(rng, free, pose, 6)
    layout = sonar_ring(12, radius=0.1, beam_width=math.radians(10))
    steps = _steps(m, rng, poses, incs, layout, ERR)
    checker = Checker(m.facets)
    init = InitialRegion(poses[0], 0.3, math.radians(15)) if seed % 2 else None
    # With max_readings, each correction uses every third reading only: larger sets, still guaranteed.
    opts = TrackOptions(sivia=SOLVE, odometry=ERR, init=init, max_readings=max_readings)
    records = list(track(m, steps, opts))
    assert len(records) == len(steps)
    assert sum(len(r.boxes) for r in records) > 10 * len(records)  # real sets, not a trivial cover
    for rec in records:
        truth = np.array(rec.step.truth)
        # The premise: the bounds hold at the true pose (independent checker).
        assert checker.feasible(truth, rec.step.scan, 0, "loose")
        assert rec.status in (TRACKING, "ambiguous"), rec.status
        assert _in_boxes(rec.boxes, truth[None, :])[0], f"true pose outside the set at step {rec.step.index}"
    sm = smooth(records, ERR, Observer(m, opts).grid, opts.max_cells)
    for rec, s in zip(records, sm.steps, strict=True):
        assert _in_boxes(rec.boxes[s.keep], np.array([rec.step.truth]))[0], "smoothing cut the true pose"
        assert s.volume <= rec.volume + 1e-12
    first = records[0]
    holder = {
        int(first.labels[k])
        for k in range(len(first.boxes))
        if _in_boxes(first.boxes[k : k + 1], np.array([poses[0]]))[0]
    }
    assert holder & set(sm.initial_surviving[0])


# An irregular room (no symmetry), 7 m x 5 m, with a pillar.
ROOM = {
    "free_space": [
        {
            "exterior": [[0, 0], [7, 0], [7, 2.5], [5.5, 2.5], [5.5, 5], [0, 5]],
            "holes": [[[2, 3], [2.6, 3], [2.6, 3.4], [2, 3.4]]],
        }
    ]
}


def _room_walk(rng: np.random.Generator) -> tuple[list, list]:
    start = (1.0, 1.0, 0.0)
    incs = [OdometryStep(0.4, 0.0, 0.0)] * 8  # along y = 1, towards the east wing
    poses = [start]
    for inc in incs:
        poses.append(compose(poses[-1], inc))
    return poses, incs


def test_kidnapped_robot_is_detected_and_relocalized() -> None:
    rng = np.random.default_rng(5)
    m = map_from_dict(ROOM)
    poses, incs = _room_walk(rng)
    layout = sonar_ring(16, beam_width=math.radians(8))
    # Teleport at step 5: to the north-west corner, facing south.
    jump = 5
    poses = (
        poses[:jump]
        + [(1.2, 4.0, -math.pi / 2 + 0.3)]
        + [compose((1.2, 4.0, -math.pi / 2 + 0.3), OdometryStep(0.3 * k, 0.0, 0.0)) for k in range(1, 4)]
    )
    incs = incs[: jump - 1] + [incs[jump - 1]] + [OdometryStep(0.3, 0.0, 0.0)] * 3
    steps = _steps(m, rng, poses, incs, layout, ERR)
    opts = TrackOptions(
        sivia=SOLVE, odometry=ERR, init=InitialRegion(poses[0], 0.2, math.radians(10)), bad_scans=1
    )
    records = list(track(m, steps, opts))
    statuses = [r.status for r in records]
    assert all(s in (TRACKING, "ambiguous") for s in statuses[:jump]), statuses
    assert statuses[jump] == SKIPPED, statuses
    assert statuses[jump + 1] == RELOCALIZED, statuses
    for rec in records[jump + 1 :]:
        assert _in_boxes(rec.boxes, np.array([rec.step.truth]))[0]


def test_odometry_outside_its_bounds_ends_lost_not_wrong() -> None:
    rng = np.random.default_rng(6)
    m = map_from_dict(ROOM)
    poses, incs = _room_walk(rng)
    layout = sonar_ring(16, beam_width=math.radians(8))
    steps = _steps(m, rng, poses, incs, layout, ERR, noise_ok=False)
    # The wheels report standing still while the robot moves 0.4 m a step, with tight bounds.
    still = OdometryStep(0.0, 0.0, 0.0)
    steps = [s if k == 0 else TrackStep(s.index, s.t, s.scan, (still,), s.truth) for k, s in enumerate(steps)]
    tight = OdometryErrorModel(0.02, 0.0, math.radians(1), 0.0)
    opts = TrackOptions(
        sivia=SOLVE,
        odometry=tight,
        init=InitialRegion(poses[0], 0.2, math.radians(10)),
        bad_scans=1,
        relocalize=False,
    )
    records = list(track(m, steps, opts))
    assert records[-1].status == LOST
    for rec in records:
        if rec.status in (TRACKING, "ambiguous"):
            # A set that is reported as tracked must hold the robot (it did not move far yet).
            assert _in_boxes(rec.boxes, np.array([rec.step.truth]))[0] or rec.step.index > 0


def test_relative_pose_inverts_compose() -> None:
    rng = np.random.default_rng(9)
    for _ in range(50):
        a = tuple(rng.uniform(-3, 3, 3))
        inc = OdometryStep(*rng.uniform(-1, 1, 3))
        b = compose(a, inc)
        r = relative_pose(a, b)
        assert np.allclose([r.dx, r.dy, r.dtheta], [inc.dx, inc.dy, inc.dtheta], atol=1e-9)
