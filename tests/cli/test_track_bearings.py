"""``localize track MAP BEARINGS.csv``: the shipped landmark track end to end, and the error lines."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.support.cli import run, stderr_lines
from tests.support.paths import DATASETS, MAPS

MAP = str(MAPS / "landmarks.yaml")
TRACK = str(DATASETS / "landmarks_track.csv")
FAST = ["--eps", "0.1", "--eps-theta", "2deg"]


def test_the_shipped_landmark_track_is_followed_with_the_truth_in_every_set(tmp_path: Path) -> None:
    summary, plot = tmp_path / "s.json", tmp_path / "t.svg"
    args = ["-q", "track", MAP, TRACK, "--bearing-error", "2deg", "--outliers", "1", *FAST]
    res = run([*args, "--truth-from-log", "--summary", str(summary), "--plot", str(plot)])
    assert res.exit_code == 0, res.stderr
    lines = [json.loads(ln) for ln in res.stdout.splitlines()]
    assert len(lines) == 30
    assert [ln["scan_id"] for ln in lines] == [str(k) for k in range(30)]
    assert all(ln["truth"]["covered"] for ln in lines)
    assert {ln["status"] for ln in lines} <= {"tracking", "ambiguous"}
    assert lines[0]["status"] == "ambiguous"  # one bearing and one outlier allowed: nothing known yet
    doc = json.loads(summary.read_text())
    assert doc["truth"]["covered"] == 30 and doc["first_single_hypothesis"] is not None
    # The misread at scan 12 is an outlier of the hypothesis there.
    assert any(h["outliers"] for h in lines[12]["hypotheses"])
    assert plot.read_text().lstrip().startswith("<?xml")


def test_without_the_outlier_allowance_the_misread_shows(tmp_path: Path) -> None:
    res = run(["-q", "track", MAP, TRACK, "--bearing-error", "2deg", *FAST, "--scans", "10:16"])
    lines = [json.loads(ln) for ln in res.stdout.splitlines()]
    by_id = {ln["scan_id"]: ln for ln in lines}
    assert by_id["12"]["status"] in ("skipped", "lost", "relocalized")


def _bad(tmp_path: Path, text: str) -> str:
    p = tmp_path / "b.csv"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    ("extra", "text", "expected"),
    [
        (
            ["--bearing-error", "2deg"],
            "scan,landmark,bearing_deg\n0,L1,10\n",
            "b.csv: line 1: a bearings file to track needs the odometry pose of each scan: "
            "column odom_x, odom_y, odom_theta is missing",
        ),
        (
            [],
            "scan,landmark,bearing_deg,odom_x,odom_y,odom_theta\n0,L1,10,0,0,0\n",
            "--bearing-error: a bearings file needs the bound on each bearing's error",
        ),
        (
            ["--bearing-error", "2deg"],
            "scan,landmark,bearing_deg,odom_x,odom_y,odom_theta\n0,L1,10,0,0,0\n0,L2,20,0,0,1\n",
            "b.csv: line 3: odom_theta 1.0 differs from 0.0 at line 2",
        ),
    ],
)
def test_bad_bearing_logs_give_one_line_and_exit_2(tmp_path: Path, extra, text: str, expected: str) -> None:
    res = run(["track", MAP, _bad(tmp_path, text), *extra])
    assert res.exit_code == 2
    (line,) = stderr_lines(res)
    assert expected in line, line
    assert res.stdout == ""


def test_a_map_without_landmarks_is_refused(tmp_path: Path) -> None:
    res = run(["track", str(MAPS / "office.yaml"), TRACK, "--bearing-error", "2deg"])
    assert res.exit_code == 2
    (line,) = stderr_lines(res)
    assert "office.yaml" in line and "no landmarks" in line


def test_bearing_options_need_a_bearings_file(tmp_path: Path) -> None:
    log = tmp_path / "run.log"
    log.write_text("FLASER 3 1 1 1 0 0 0 0 0 0 0 h 0\n")
    res = run(["track", MAP, str(log), "--anonymous"])
    assert res.exit_code == 2
    (line,) = stderr_lines(res)
    assert "--anonymous needs a bearings file" in line
