"""Tracking steps from a ROS bag: odometry increments between scans, and the truth kept in the sets."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rosbags")

from localizer.core.bounds import RangeErrorModel
from localizer.core.scan import BeamDefaults
from localizer.core.selection import ScanSelection
from localizer.io.mapfile import map_from_dict
from localizer.ranges.options import SiviaOptions
from localizer.simulate.ranges import SensorLayout, simulate_scan
from localizer.tracking.observer import Observer, TrackOptions
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep, compose
from localizer.tracking.source import bag_steps
from tests.support.bagwriter import laserscan, odometry, write_bag

ROOM = {
    "free_space": [
        {
            "exterior": [[0, 0], [7, 0], [7, 2.5], [5.5, 2.5], [5.5, 5], [0, 5]],
            "holes": [[[2, 3], [2.6, 3], [2.6, 3.4], [2, 3.4]]],
        }
    ]
}
K = 24  # beams over the front half-turn
STEP_NS = 1_000_000_000


def trajectory(rng: np.random.Generator, n: int):
    """True poses, and odometry poses (in a frame of their own) that drift within 0.01 m and 0.3° a step."""
    true = [(1.0, 1.0, 0.2)]
    odom = [(-3.0, 2.0, 1.0)]  # the odometry frame is anywhere: only increments matter
    for _ in range(n - 1):
        step = OdometryStep(0.3, 0.0, 0.05)
        noisy = OdometryStep(
            step.dx + rng.uniform(-0.01, 0.01), rng.uniform(-0.005, 0.005), step.dtheta + 0.005
        )
        true.append(compose(true[-1], step))
        odom.append(compose(odom[-1], noisy))
    return true, odom


@pytest.fixture(scope="module", params=["mcap", "ros1"])
def run_bag(request, tmp_path_factory: pytest.TempPathFactory):
    rng = np.random.default_rng(5)
    m = map_from_dict(ROOM)
    n = 6
    true, odom = trajectory(rng, n)
    layout = SensorLayout(
        np.zeros((K, 2)),
        -math.pi / 2 + math.pi / K * np.arange(K),
        np.full(K, math.radians(2)),
        tuple(f"b{i}" for i in range(K)),
    )
    scans, odoms = [], []
    for k in range(n):
        scan, _ = simulate_scan(m.facets, layout, true[k], RangeErrorModel(0.02, 0.01), rng, max_range=6.0)
        t = k * STEP_NS + STEP_NS // 2  # scans fall between odometry messages
        scans.append(
            (
                t,
                laserscan(
                    t,
                    np.where(np.isfinite(scan.ranges), scan.ranges, 6.0),
                    -math.pi / 2,
                    math.pi / K,
                    range_max=6.0,
                ),
            )
        )
    for k in range(n):
        odoms.append((k * STEP_NS, odometry(k * STEP_NS, *odom[k])))
    folder = tmp_path_factory.mktemp("bag")
    path = write_bag(
        folder,
        "run",
        request.param,
        {"/scan": ("sensor_msgs/msg/LaserScan", scans), "/odom": ("nav_msgs/msg/Odometry", odoms)},
    )
    return m, str(path), true, odom


def interpolated(odom, k: int):
    """The odometry pose half-way between messages k and k + 1 (what a scan stamped there sees)."""
    a, b = odom[k], odom[k + 1]
    turn = math.remainder(b[2] - a[2], 2 * math.pi)
    return (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), a[2] + 0.5 * turn)


def test_bag_increments_are_the_odometry_between_scans(run_bag) -> None:
    _, path, _, odom = run_bag
    steps, notes = bag_steps(path, BeamDefaults(beam_width=math.radians(4)))
    assert [s.index for s in steps] == list(range(6))
    assert steps[0].odometry == () and all(s.truth is None for s in steps)
    assert any("tf_static" in n or "identity" in n for n in notes)  # no mount in the bag: said so
    # The last scan lies after the last odometry message: it gets that message's pose.
    at = [interpolated(odom, k) for k in range(5)] + [odom[5]]
    for k in range(1, 6):
        (inc,) = steps[k].odometry
        # The increment, composed onto the previous scan's odometry pose, gives this scan's.
        x, y, t = compose(at[k - 1], inc)
        assert math.isclose(x, at[k][0], abs_tol=1e-9) and math.isclose(y, at[k][1], abs_tol=1e-9)
        assert abs(math.remainder(t - at[k][2], 2 * math.pi)) < 1e-9


def test_bag_subset_chains_the_increments(run_bag) -> None:
    _, path, _, _ = run_bag
    every, _ = bag_steps(path, BeamDefaults())
    some, _ = bag_steps(path, BeamDefaults(), ScanSelection(1, None, 2))
    assert [s.index for s in some] == [1, 3, 5]
    assert some[1].odometry == every[2].odometry + every[3].odometry


def test_tracking_from_a_bag_keeps_the_truth(run_bag) -> None:
    m, path, true, _ = run_bag
    steps, _ = bag_steps(path, BeamDefaults(RangeErrorModel(0.02, 0.01), math.radians(4)))
    options = TrackOptions(
        sivia=SiviaOptions(eps=0.05, eps_theta=math.radians(2)),
        # Bounds covering the drift plus the half-step interpolation of the last scan.
        odometry=OdometryErrorModel(0.05, 0.5, math.radians(2), 0.2, 0.0),
    )
    obs = Observer(m, options)
    for step, pose in zip(steps, true, strict=True):
        rec = obs.update(step)
        assert rec.covers(pose), f"scan {step.index}: the true pose is outside the set ({rec.status})"
