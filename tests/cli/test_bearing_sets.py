"""``localize bearings --guaranteed`` from the command line."""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from tests.support.cli import run, stderr_lines
from tests.support.paths import DATASETS, MAPS

MAP = str(MAPS / "landmarks.yaml")
ONE = str(DATASETS / "landmarks_bearings.csv")
BATCH = str(DATASETS / "landmarks_batch.csv")
TRUTH = (3.5, 2.5, math.radians(30))
GUARANTEED = ["--guaranteed", "--bearing-error", "2deg", "--eps", "0.05"]


def _bearings_csv(pose, ids, noise=None, ranges=False, header_landmark=True) -> str:
    """Exact bearings (and ranges) from ``pose`` to the map's landmarks ``ids``."""
    from localizer.io.load import load_map

    m = load_map(MAP)
    where = m.landmark_index()
    cols = (["landmark"] if header_landmark else []) + ["bearing_rad"] + (["range"] if ranges else [])
    lines = [",".join(cols)]
    for k, lid in enumerate(ids):
        lx, ly = m.landmarks[where[lid]]
        b = math.atan2(ly - pose[1], lx - pose[0]) - pose[2] + (noise[k] if noise else 0.0)
        row = ([lid] if header_landmark else []) + [repr(b)]
        if ranges:
            row.append(repr(math.hypot(lx - pose[0], ly - pose[1])))
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def test_set_contains_truth_and_point_estimate(tmp_path) -> None:
    boxes = tmp_path / "set.csv"
    plot = tmp_path / "set.svg"
    res = run(
        [
            "bearings",
            MAP,
            ONE,
            *GUARANTEED,
            "--truth",
            "3.5,2.5,30deg",
            "--boxes",
            str(boxes),
            "--plot",
            str(plot),
        ]
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["mode"] == "guaranteed" and doc["association"] == "known"
    assert doc["truth"]["in_outer_approximation"] is True
    assert len(doc["hypotheses"]) == 1
    h = doc["hypotheses"][0]
    assert [m["landmark"] for m in h["matching"]] == [m["reported"] for m in h["matching"]]
    assert h["outliers"] == []
    assert doc["estimates"][0]["in_set"] is True
    rows = list(csv.reader(io.StringIO(boxes.read_text())))
    assert rows[0] == ["x_lo", "x_hi", "y_lo", "y_hi", "theta_lo", "theta_hi", "status", "component"]
    assert {r[6] for r in rows[1:]} <= {"inside", "boundary"}
    assert len(rows) - 1 == doc["stats"]["inside_boxes"] + doc["stats"]["boundary_boxes"]
    assert plot.read_text().startswith("<?xml")


def test_misidentified_landmark_needs_an_outlier() -> None:
    text = _bearings_csv(TRUTH, ["L1", "L2", "L3", "L4", "L5"]).replace("L5,", "L6,")
    res = run(["bearings", MAP, "-", *GUARANTEED], input=text)
    assert res.exit_code == 1
    assert "outliers" in stderr_lines(res)[-1]
    res = run(["bearings", MAP, "-", *GUARANTEED, "--outliers", "1", "--truth", "3.5,2.5,30deg"], input=text)
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["truth"]["in_outer_approximation"]
    best = doc["hypotheses"][0]
    assert best["outliers"] == [4]


def test_anonymous_symmetric_room_gives_both_hypotheses() -> None:
    res = run(["bearings", MAP, ONE, *GUARANTEED, "--anonymous", "--format", "text"])
    assert res.exit_code == 0, res.stderr
    res = run(["bearings", MAP, ONE, *GUARANTEED, "--anonymous"])
    doc = json.loads(res.stdout)
    feasible = [h for h in doc["hypotheses"] if h["pose_feasible"] and not h["outliers"]]
    # The room and its landmarks are symmetric under a half turn about the centre (6, 4).
    poses = sorted((round(h["pose"]["x"], 1), round(h["pose"]["y"], 1)) for h in feasible)
    assert poses == [(3.5, 2.5), (8.5, 5.5)]


def test_anonymous_without_landmark_column_and_with_ranges() -> None:
    text = _bearings_csv(TRUTH, ["L1", "L2", "L3", "L4"], ranges=True, header_landmark=False)
    res = run(["bearings", MAP, "-", *GUARANTEED, "--anonymous", "--range-error", "0.05"], input=text)
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    # Bearings and ranges alike are symmetric under the half turn about (6, 4): two matchings.
    feasible = [h for h in doc["hypotheses"] if h["pose_feasible"]]
    matchings = sorted([m["landmark"] for m in h["matching"]] for h in feasible)
    assert matchings == [["L1", "L2", "L3", "L4"], ["L5", "L6", "L7", "L8"]]
    assert all(m["reported"] == "?" for m in feasible[0]["matching"])
    assert doc["inputs"]["with_range"] == 4


def test_batch_gives_one_line_per_scan(tmp_path) -> None:
    boxes = tmp_path / "b.json"
    res = run(["bearings", MAP, BATCH, *GUARANTEED, "--outliers", "1", "--no-timings", "--boxes", str(boxes)])
    assert res.exit_code == 0, res.stderr
    lines = [json.loads(ln) for ln in res.stdout.splitlines()]
    assert [d["scan"] for d in lines] == ["s1", "s2", "s3", "s4", "s5", "s6"]
    assert all(d["status"] == "feasible" for d in lines)
    doc = json.loads(boxes.read_text())
    assert doc["columns"][-1] == "scan"
    assert {r[-1] for r in doc["boxes"]} == {"s1", "s2", "s3", "s4", "s5", "s6"}
    again = run(["bearings", MAP, BATCH, *GUARANTEED, "--outliers", "1", "--no-timings"])
    assert again.stdout == res.stdout


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--guaranteed"], "--bearing-error"),
        (["--bearing-error", "2deg"], "--bearing-error"),
        (["--anonymous"], "--anonymous"),
        (["--guaranteed", "--bearing-error", "2deg", "--outliers", "auto"], "--outliers"),
        (["--guaranteed", "--bearing-error", "-2deg"], "--bearing-error"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(args, flag) -> None:
    res = run(["bearings", MAP, ONE, *args])
    assert res.exit_code == 2
    lines = stderr_lines(res)
    assert len(lines) == 1 and flag in lines[0], res.stderr


def test_bad_range_names_the_line(tmp_path) -> None:
    f = tmp_path / "b.csv"
    f.write_text("landmark,bearing_deg,range\nL1,10,2\nL2,20,-1\n")
    res = run(["bearings", MAP, str(f), *GUARANTEED])
    assert res.exit_code == 2
    (line,) = stderr_lines(res)
    assert "line 3" in line and "range" in line
