"""Bearings files as tracking logs: the per-scan odometry poses, their checks, and the steps built."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localizer.core.bounds import RangeErrorModel
from localizer.core.selection import ScanSelection
from localizer.errors import InputError
from localizer.io.bearinglog import looks_like_bearings, parse_bearing_log
from localizer.io.load import read_track_log
from localizer.io.mapfile import map_from_dict
from localizer.tracking.bearingsource import bearing_steps
from localizer.tracking.odometry import compose

MAP = map_from_dict({"landmarks": [{"id": "A", "x": 5, "y": 0}, {"id": "B", "x": 0, "y": 5}]})
HEAD = "scan,landmark,bearing_deg,odom_x,odom_y,odom_theta"


def test_poses_per_scan_and_increments_between_scans() -> None:
    head = f"{HEAD},truth_x,truth_y,truth_theta,t"
    text = f"{head}\n0,A,10,1,2,0.5,1.1,2,0.5,7\n0,B,80,,,,,,,\n1,A,5,2,3,1.0,2,3,1,8\n"
    log = parse_bearing_log(text, "b.csv", MAP.landmark_ids)
    assert log.odometry.tolist() == [[1, 2, 0.5], [2, 3, 1.0]]
    assert log.truth.tolist() == [[1.1, 2, 0.5], [2, 3, 1]] and log.t.tolist() == [7, 8]
    steps = bearing_steps(log, MAP, math.radians(2))
    assert [s.name for s in steps] == ["0", "1"] and [len(s.observation) for s in steps] == [2, 1]
    (inc,) = steps[1].odometry
    # The increment, composed on the first odometry pose, gives the second.
    assert np.allclose(compose((1.0, 2.0, 0.5), inc), (2.0, 3.0, 1.0))
    c = steps[0].observation.constraints
    assert c.candidates.tolist() == [[True, False], [False, True]]
    assert np.allclose(c.bearing_error, math.radians(2))


def test_a_selection_chains_the_increments_it_leaves_out() -> None:
    rows = "".join(f"{k},A,10,{k * 0.5},0,{k * 0.1}\n" for k in range(5))
    log = parse_bearing_log(f"{HEAD}\n{rows}", "b.csv", MAP.landmark_ids)
    steps = bearing_steps(log, MAP, 0.05, selection=ScanSelection(0, 5, 2))
    assert [s.index for s in steps] == [0, 2, 4] and [len(s.odometry) for s in steps] == [0, 2, 2]
    assert steps[0].t == 0.0 and steps[1].t == 2.0  # no t column: the scan's position


def test_anonymous_sightings_and_ranges() -> None:
    text = f"{HEAD},range\n0,x,10,0,0,0,4.0\n0,y,80,0,0,0,\n"
    log = parse_bearing_log(text, "b.csv", MAP.landmark_ids, anonymous=True)
    (step,) = bearing_steps(log, MAP, 0.05, anonymous=True, range_error=RangeErrorModel(0.1, 0.0))
    c = step.observation.constraints
    assert c.candidates.all() and step.observation.labels == ("x", "y")
    assert c.ranges[0] == 4.0 and c.range_error[0] == pytest.approx(0.1) and np.isnan(c.ranges[1])


def test_json_bearings_with_poses() -> None:
    text = (
        '{"bearings": [{"scan": 1, "landmark": "A", "bearing_rad": 0.1,'
        ' "odom_x": 0, "odom_y": 0, "odom_theta": 0},'
        ' {"scan": 2, "landmark": "B", "bearing_rad": 0.2, "odom_x": 1, "odom_y": 0, "odom_theta": 0}]}'
    )
    log = parse_bearing_log(text, "b.json", MAP.landmark_ids)
    assert log.scans.scan_ids == ("1", "2") and log.odometry[:, 0].tolist() == [0, 1]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "scan,landmark,bearing_deg\n0,A,10\n",
            "b.csv: line 1: a bearings file to track needs the odometry pose",
        ),
        (f"# c\n{HEAD}\n0,A,10,0,0\n", "b.csv: line 3: 5 fields, header has 6"),
        (f"{HEAD}\n0,A,10,0,0,0\n0,B,20,1,0,0\n", "b.csv: line 3: odom_x 1.0 differs from 0.0 at line 2"),
        (f"{HEAD}\n0,A,10,0,0,0\n1,B,20,,,\n", "b.csv: line 3: odom_x is not given for scan '1'"),
        (f"{HEAD}\n0,A,10,0,zero,0\n", "b.csv: line 2: odom_y 'zero' is not a number"),
        (f"{HEAD},truth_x\n0,A,10,0,0,0,1\n", "b.csv: line 2: truth_y is not given for scan '0'"),
        (f"{HEAD}\n0,Q,10,0,0,0\n", "b.csv: line 2: unknown landmark 'Q'"),
    ],
)
def test_bad_logs_name_the_line(text: str, message: str) -> None:
    with pytest.raises(InputError) as err:
        parse_bearing_log(text, "b.csv", MAP.landmark_ids)
    assert str(err.value).startswith(message), str(err.value)
    assert "\n" not in str(err.value)


def test_bearings_files_are_recognised_in_one_place(tmp_path) -> None:
    assert looks_like_bearings(f"{HEAD}\n") and looks_like_bearings('{"bearings": []}')
    assert not looks_like_bearings("FLASER 1 2.0 0 0 0 0 0 0 1 h 1\n")
    p = tmp_path / "b.csv"
    p.write_text(f"{HEAD}\n0,A,10,0,0,0\n")
    assert read_track_log(str(p)).kind == "bearings"
    q = tmp_path / "x.txt"
    q.write_text("hello\n")
    with pytest.raises(InputError, match=r"not a CARMEN log .* nor a bearings file"):
        read_track_log(str(q))


def test_a_map_without_landmarks_is_refused() -> None:
    walls = map_from_dict({"facets": [[0, 0, 1, 0]]})
    log = parse_bearing_log(f"{HEAD}\n0,A,10,0,0,0\n", "b.csv", MAP.landmark_ids)
    with pytest.raises(InputError, match="map has no landmarks"):
        bearing_steps(log, walls, 0.05)
