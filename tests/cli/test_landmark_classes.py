"""Landmark classes through the command line: map show/import, bearings (set and point), track."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import yaml

from tests.support.cli import run, stderr_lines
from tests.support.paths import DATASETS, MAPS

HALL = str(MAPS / "reflectors.yaml")
HALL_BEARINGS = str(DATASETS / "reflectors_bearings.csv")
TRUTH = (5.0, 3.5, math.radians(20))  # the pose benchmarks/make_reflector_bearings.py simulates
SET = ["--guaranteed", "--bearing-error", "1deg", "--outliers", "1", "--no-timings"]


def test_map_show_reports_the_classes_and_their_counts() -> None:
    res = run(["map", "show", HALL])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["landmark_classes"] == {"reflector": 6, "beacon": 4}
    assert doc["landmarks_without_class"] == 2


def test_map_import_keeps_the_classes(tmp_path: Path) -> None:
    out = tmp_path / "m.yaml"
    res = run(["-q", "map", "import", HALL, "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    lms = yaml.safe_load(out.read_text())["landmarks"]
    assert [lm.get("class") for lm in lms] == ["reflector"] * 6 + ["beacon"] * 4 + [None, None]


def test_a_bad_class_in_the_map_is_one_line_exit_2(tmp_path: Path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text("landmarks:\n  - {id: a, x: 0, y: 0}\n  - {id: b, x: 1, y: 0, class: a}\n")
    res = run(["map", "show", str(p)])
    assert res.exit_code == 2
    assert stderr_lines(res) == [
        f"localize: error: {p}: landmarks[1]: class 'a' is also a landmark id (ambiguous in bearings)"
    ]


def test_guaranteed_set_over_class_rows_covers_the_truth_and_matches_each_bearing() -> None:
    res = run(["bearings", HALL, HALL_BEARINGS, *SET, "--truth", "5,3.5,20deg"])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["truth"]["in_outer_approximation"]
    assert doc["association"] == "by class"  # some rows name a class, two name an id
    reflectors = {f"R{k}" for k in range(1, 7)}
    beacons = {f"C{k}" for k in range(1, 5)}
    best = doc["hypotheses"][0]
    for m in best["matching"]:
        if m["landmark"] is None:
            continue
        allowed = {"reflector": reflectors, "beacon": beacons}.get(m["reported"], {m["reported"]})
        assert m["landmark"] in allowed
    # The spurious return (last row) is the outlier there; every landmark bearing is matched.
    assert best["outliers"] == [len(best["matching"]) - 1]


def _batch(tmp_path: Path) -> Path:
    rows = list(csv.reader(io.StringIO(Path(HALL_BEARINGS).read_text())))
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["scan", *rows[0]])
    for scan in ("a", "b"):
        for r in rows[1:]:
            w.writerow([scan, *r])
    p = tmp_path / "batch.csv"
    p.write_text(out.getvalue())
    return p


def test_anonymous_mode_reports_unknown_association() -> None:
    res = run(["bearings", HALL, HALL_BEARINGS, *SET, "--anonymous"])
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["association"] == "unknown"


def test_guaranteed_sets_of_a_multi_scan_file_with_class_rows(tmp_path: Path) -> None:
    res = run(["bearings", HALL, str(_batch(tmp_path)), *SET, "--truth", "5,3.5,20deg"])
    assert res.exit_code == 0, res.stderr
    lines = [json.loads(ln) for ln in res.stdout.splitlines()]
    assert [ln["scan"] for ln in lines] == ["a", "b"]
    assert all(ln["truth"]["in_outer_approximation"] for ln in lines)


def test_point_estimators_refuse_a_class_of_several_landmarks() -> None:
    res = run(["bearings", HALL, HALL_BEARINGS])
    assert res.exit_code == 2
    assert stderr_lines(res) == [
        f"localize: error: {HALL_BEARINGS}: line 2: landmark 'reflector' is a class of 6 landmarks: "
        "the point estimators need known landmarks (use --guaranteed for a set over the class)"
    ]
    assert res.stdout == ""


def test_point_estimators_take_a_class_of_one_landmark_as_that_landmark(tmp_path: Path) -> None:
    m = tmp_path / "m.yaml"
    m.write_text(
        "landmarks:\n  - {id: a, x: 0, y: 0}\n  - {id: b, x: 10, y: 0, class: door}\n"
        "  - {id: c, x: 10, y: 10}\n  - {id: d, x: 0, y: 10}\n"
    )
    pose = (3.0, 4.0, 0.3)
    lines = ["landmark,bearing_rad"]
    for name, (lx, ly) in zip(("a", "door", "c", "d"), ((0, 0), (10, 0), (10, 10), (0, 10)), strict=True):
        lines.append(f"{name},{math.atan2(ly - pose[1], lx - pose[0]) - pose[2]!r}")
    b = tmp_path / "b.csv"
    b.write_text("\n".join(lines) + "\n")
    res = run(["bearings", str(m), str(b), "--sigma", "0.5deg"])
    assert res.exit_code == 0, res.stderr
    got = json.loads(res.stdout)["pose"]
    assert math.hypot(got["x"] - pose[0], got["y"] - pose[1]) < 1e-6


def test_track_over_a_bearings_log_with_class_rows(tmp_path: Path) -> None:
    """The shipped landmark track with most landmarks made alike: the truth stays in every set."""
    room = yaml.safe_load((MAPS / "landmarks.yaml").read_text())
    for lm in room["landmarks"]:
        if lm["id"] not in ("L1", "L4"):
            lm["class"] = "reflector"
    m = tmp_path / "room.yaml"
    m.write_text(yaml.safe_dump(room))
    rows = list(csv.DictReader(io.StringIO((DATASETS / "landmarks_track.csv").read_text())))
    header = list(rows[0])
    out = io.StringIO()
    w = csv.DictWriter(out, header, lineterminator="\n")
    w.writeheader()
    for r in (r for r in rows if int(r["scan"]) < 12):  # before the shipped misread
        if r["landmark"] not in ("L1", "L4"):
            r["landmark"] = "reflector"
        w.writerow(r)
    log = tmp_path / "track.csv"
    log.write_text(out.getvalue())
    args = ["-q", "track", str(m), str(log), "--bearing-error", "2deg", "--outliers", "1"]
    res = run([*args, "--eps", "0.1", "--eps-theta", "2deg", "--truth-from-log"])
    assert res.exit_code == 0, res.stderr
    lines = [json.loads(ln) for ln in res.stdout.splitlines()]
    assert len(lines) == 12
    assert all(ln["truth"]["covered"] for ln in lines)


def test_simulate_names_classes_and_the_set_covers_the_pose(tmp_path: Path) -> None:
    out = tmp_path / "seen.csv"
    pose = "9,6,-40deg"
    res = run(
        [
            "simulate",
            HALL,
            "--pose",
            pose,
            "--bearings",
            "--as-classes",
            "--sigma",
            "0.3deg",
            "--seed",
            "3",
            "-o",
            str(out),
        ]
    )
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    names = {r["landmark"] for r in rows}
    assert names & {"reflector", "beacon"} and not names & {f"R{k}" for k in range(1, 7)}
    assert names <= {"reflector", "beacon", "B1", "B2"}  # the barcodes keep their ids
    res = run(["bearings", HALL, str(out), "--guaranteed", "--bearing-error", "2deg", "--truth", pose])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["association"] == "by class" and doc["truth"]["in_outer_approximation"]


def test_simulate_as_classes_without_bearings_is_said_unused(tmp_path: Path) -> None:
    res = run(
        [
            "simulate",
            HALL.replace("reflectors", "hall"),
            "--pose",
            "1,1,0",
            "--as-classes",
            "-o",
            str(tmp_path / "s.csv"),
        ]
    )
    assert res.exit_code == 0 and any("--as-classes is not used" in ln for ln in stderr_lines(res))
