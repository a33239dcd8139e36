"""``localize track`` end to end on a simulated CARMEN log (ODOM + FLASER records)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from localize_cli.app import app
from typer.testing import CliRunner

from localizer.core.bounds import RangeErrorModel
from localizer.io.mapfile import map_from_dict
from localizer.simulate.ranges import SensorLayout, simulate_scan
from localizer.tracking.odometry import OdometryStep, compose

ROOM = {
    "free_space": [
        {
            "exterior": [[0, 0], [7, 0], [7, 2.5], [5.5, 2.5], [5.5, 5], [0, 5]],
            "holes": [[[2, 3], [2.6, 3], [2.6, 3.4], [2, 3.4]]],
        }
    ]
}
BASE = ["--range-error", "0.02+1%", "--beam-width", "4deg", "--eps", "0.05", "--eps-theta", "2deg"]


def run(args: list[str]):
    return CliRunner().invoke(app, args, catch_exceptions=False)


def _log(path: Path, n: int = 6, seed: int = 3, still: bool = False) -> Path:
    """A log with 24 beams over the front half-turn, 0.3 m steps, odometry within 0.02 m and 0.5°."""
    rng = np.random.default_rng(seed)
    m = map_from_dict(ROOM)
    k = 24
    layout = SensorLayout(
        np.zeros((k, 2)),
        -math.pi / 2 + math.pi / k * np.arange(k),
        np.full(k, math.radians(2)),
        tuple(f"b{i}" for i in range(k)),
    )
    lines = ["PARAM robot_front_laser_max 6.0 nohost 0"]
    pose = (1.0, 1.0, 0.2)
    for s in range(n):
        scan, _ = simulate_scan(m.facets, layout, pose, RangeErrorModel(0.02, 0.01), rng, max_range=6.0)
        r = np.where(np.isfinite(scan.ranges), np.round(scan.ranges, 6), 6.0)
        p = " ".join(f"{v:.9f}" for v in pose)
        lines.append(f"FLASER {k} {' '.join(f'{v:.6f}' for v in r)} {p} {p} {s}.0 host {s}.0")
        true = OdometryStep(0.3, 0.0, 0.05)
        noisy = OdometryStep(true.dx + rng.uniform(-0.01, 0.01), true.dy, true.dtheta + math.radians(0.3))
        if still:  # the wheels report no motion
            noisy = OdometryStep(0.0, 0.0, 0.0)
        # Odometry re-anchored at the laser pose, as in the corrected logs.
        lines.append(
            "ODOM " + " ".join(f"{v:.9f}" for v in compose(pose, noisy)) + f" 0 0 0 {s}.5 host {s}.5"
        )
        pose = compose(pose, true)
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, str]:
    d = tmp_path_factory.mktemp("track")
    (d / "room.yaml").write_text(yaml.safe_dump(ROOM))
    return str(d / "room.yaml"), str(_log(d / "run.log"))


def test_track_outputs_one_line_per_scan_with_the_truth_covered(files, tmp_path: Path) -> None:
    room, log = files
    summary, plot = tmp_path / "s.json", tmp_path / "t.svg"
    res = run(
        [
            "-q",
            "track",
            room,
            log,
            *BASE,
            "--odometry-error",
            "0.03+5%",
            "--odometry-error-theta",
            "1deg+10%",
            "--truth-from-log",
            "--smooth",
            "--summary",
            str(summary),
            "--plot",
            str(plot),
        ]
    )
    assert res.exit_code == 0, res.output
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert [d["scan"] for d in lines] == list(range(6))
    for d in lines:
        assert d["status"] in ("tracking", "ambiguous", "relocalized")
        assert d["truth"]["covered"] and d["truth"]["distance"] == 0.0
        assert d["volume"] > 0 and d["boxes"]["boundary"] + d["boxes"]["inside"] > 0
        assert {"scan", "t", "status", "hypotheses", "volume", "boxes", "time_s"} <= set(d)
    doc = json.loads(summary.read_text())
    assert doc["scans"] == 6 and doc["truth"]["covered"] == 6 and not doc["lost_at_end"]
    assert doc["smoothing"]["truth_covered"] == 6
    assert plot.read_text().lstrip().startswith("<?xml")


def test_track_scan_subset_composes_odometry(files) -> None:
    room, log = files
    res = run(
        [
            "-q",
            "track",
            room,
            log,
            *BASE,
            "--odometry-error",
            "0.03+5%",
            "--odometry-error-theta",
            "1deg+10%",
            "--truth-from-log",
            "--scans",
            "0:6:2",
            "--init",
            "1,1,0.2",
        ]
    )
    assert res.exit_code == 0, res.output
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert [d["scan"] for d in lines] == [0, 2, 4]
    assert all(d["truth"]["covered"] for d in lines)


@pytest.mark.parametrize("readings", ["8", "all"])
def test_track_with_fewer_readings_still_covers_the_truth(files, readings: str) -> None:
    room, log = files
    odometry = ["--odometry-error", "0.03+5%", "--odometry-error-theta", "1deg+10%"]
    res = run(["-q", "track", room, log, *BASE, *odometry, "--truth-from-log", "--max-readings", readings])
    assert res.exit_code == 0, res.output
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert len(lines) == 6 and all(d["truth"]["covered"] for d in lines)


def test_track_odometry_beyond_its_bounds_ends_lost(files, tmp_path: Path) -> None:
    room, _ = files
    log = str(_log(tmp_path / "still.log", still=True))
    res = run(
        [
            "-q",
            "track",
            room,
            log,
            *BASE,
            "--odometry-error",
            "0.03",
            "--odometry-error-theta",
            "0deg",
            "--init",
            "1,1,0.2",
            "--init-radius",
            "0.05",
            "--init-theta-radius",
            "1deg",
            "--bad-scans",
            "0",
            "--no-relocalize",
        ]
    )
    # The robot moves 0.3 m a step, the odometry says 0 within 0.03 m: the prediction stays behind.
    statuses = [json.loads(x)["status"] for x in res.stdout.splitlines()]
    assert res.exit_code == 1 and statuses[-1] == "lost", statuses


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--odometry-error", "-1"], "--odometry-error"),
        (["--odometry-error-theta", "2+10%"], "--odometry-error-theta"),
        (["--scans", "5:2"], "--scans"),
        (["--outliers", "120%"], "--outliers"),
        (["--max-readings", "0"], "--max-readings"),
        (["--max-readings", "some"], "--max-readings"),
    ],
)
def test_track_bad_options_exit_2(files, args: list[str], needle: str) -> None:
    room, log = files
    res = run(["track", room, log, *args])
    assert res.exit_code == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_track_bad_odom_record_names_its_line(files, tmp_path: Path) -> None:
    room, log = files
    bad = tmp_path / "bad.log"
    lines = Path(log).read_text().splitlines()
    lines[2] = "ODOM 1.0 oops 0.2 0 0 0 1 host 1"
    bad.write_text("\n".join(lines) + "\n")
    res = run(["track", room, str(bad)])
    assert res.exit_code == 2 and "line 3" in res.stderr and res.stdout == ""
