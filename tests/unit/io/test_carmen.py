"""CARMEN logs: FLASER / ROBOTLASER1 records, selection, max-range readings, bad lines."""

from __future__ import annotations

import csv
import gzip
import math
from pathlib import Path

import numpy as np
import pytest

from localizer.core.bounds import RangeErrorModel
from localizer.core.scan import BeamDefaults
from localizer.errors import InputError
from localizer.io.carmen import flaser_angles, parse_carmen, read_carmen_log
from localizer.io.kinds import looks_like_carmen
from localizer.io.load import load_scan, parse_scan
from tests.support import paths

RADISH = paths.RADISH
DEFAULTS = BeamDefaults()


def flaser(ranges: list[float], pose=(1.0, 2.0, 0.5), t: float = 10.0) -> str:
    readings = " ".join(f"{r:g}" for r in ranges)
    x, y, th = pose
    return f"FLASER {len(ranges)} {readings} {x} {y} {th} {x} {y} {th} {t} host {t}"


def log_of(*lines: str) -> str:
    return "\n".join(lines) + "\n"


# --- beam directions ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("n", "step_deg", "last_deg"), [(180, 1.0, 89.0), (181, 1.0, 90.0), (360, 0.5, 89.5), (361, 0.5, 90.0)]
)
def test_flaser_beam_directions(n, step_deg, last_deg):
    deg = np.degrees(flaser_angles(n))
    assert len(deg) == n
    assert deg[0] == pytest.approx(-90.0)
    np.testing.assert_allclose(np.diff(deg), step_deg)
    assert deg[-1] == pytest.approx(last_deg)


def test_flaser_beam_directions_other_counts():
    np.testing.assert_allclose(np.degrees(flaser_angles(4)), [-90, -45, 0, 45])
    np.testing.assert_allclose(np.degrees(flaser_angles(5)), [-90, -45, 0, 45, 90])
    assert flaser_angles(1).tolist() == [-math.pi / 2]


# --- records and selection ----------------------------------------------------------------


def test_one_flaser_record_with_its_pose():
    header = ["# a comment", "PARAM robot_use_laser on nohost 0", "ODOM 0 0 0 0 0 0 1 h 1"]
    scan, pose = parse_carmen(log_of(*header, flaser([1.5, 2.25, 3.0, 4.0])), "t.log", DEFAULTS)
    assert pose == (1.0, 2.0, 0.5)
    assert scan.ranges.tolist() == [1.5, 2.25, 3.0, 4.0]
    np.testing.assert_allclose(np.degrees(scan.angles), [-90, -45, 0, 45])
    assert scan.mounts.tolist() == [[0, 0]] * 4
    assert scan.sensors == ("beam0", "beam1", "beam2", "beam3")
    assert scan.warnings == ()


def test_defaults_fill_in_errors_and_widths():
    defaults = BeamDefaults(
        range_error=RangeErrorModel(0.01, 0.02), beam_width=math.radians(1), angle_error=0.01
    )
    scan, _ = parse_carmen(log_of(flaser([1.0, 2.0])), "t.log", defaults)
    np.testing.assert_allclose(scan.range_errors, [0.03, 0.05])
    np.testing.assert_allclose(scan.half_widths, math.radians(0.5) + 0.01)


def test_select_by_index_and_by_nearest_time():
    text = log_of(
        flaser([1.0], pose=(0, 0, 0), t=100.0),
        "ODOM 0 0 0 0 0 0 100.5 h 100.5",
        flaser([2.0], pose=(1, 0, 0), t=101.0),
        flaser([3.0], pose=(2, 0, 0), t=102.0),
    )
    assert parse_carmen(text, "t.log", DEFAULTS)[1][0] == 0  # the first by default
    assert parse_carmen(text, "t.log", DEFAULTS, index=2)[0].ranges.tolist() == [3.0]
    assert parse_carmen(text, "t.log", DEFAULTS, time=100.9)[1][0] == 1
    assert parse_carmen(text, "t.log", DEFAULTS, time=1e6)[1][0] == 2
    with pytest.raises(InputError, match="record index 3 is out of range: the log has 3 FLASER records"):
        parse_carmen(text, "t.log", DEFAULTS, index=3)
    with pytest.raises(InputError, match="out of range"):
        parse_carmen(text, "t.log", DEFAULTS, index=-1)
    with pytest.raises(InputError, match="not both"):
        parse_carmen(text, "t.log", DEFAULTS, index=0, time=100.0)
    with pytest.raises(InputError, match="not a finite number"):
        parse_carmen(text, "t.log", DEFAULTS, time=math.nan)


def test_record_line_numbers_count_every_line():
    log = read_carmen_log(log_of("# c", "", "ODOM 0 0 0 0 0 0 1 h 1", flaser([1.0]), flaser([2.0])), "t.log")
    assert [r.line for r in log.records] == [4, 5]


# --- maximum-range readings ---------------------------------------------------------------


def test_round_maximum_of_the_log_is_no_return():
    text = log_of(flaser([1.0, 50.0, 2.0]), flaser([50.0, 3.0, 4.0]))
    scan, _ = parse_carmen(text, "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [1.0, math.inf, 2.0]
    assert scan.range_max == 50.0
    assert math.isnan(scan.range_errors[1])
    # The second record decides for the first too: the log's maximum counts.
    scan, _ = parse_carmen(log_of(flaser([1.0, 2.0]), flaser([50.0, 3.0])), "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [1.0, 2.0] and scan.range_max == 50.0


def test_sick_code_maximum_and_no_recognised_maximum():
    scan, _ = parse_carmen(log_of(flaser([81.91, 12.5, 81.83])), "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [math.inf, 12.5, 81.83]
    scan, _ = parse_carmen(log_of(flaser([13.7, 2.0])), "t.log", DEFAULTS)
    assert scan.range_max is None and scan.ranges.tolist() == [13.7, 2.0]


def test_inf_readings_are_no_return_and_do_not_set_the_maximum():
    scan, _ = parse_carmen(log_of(flaser([math.inf, 20.0, 3.0])), "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [math.inf, math.inf, 3.0] and scan.range_max == 20.0
    scan, _ = parse_carmen(log_of(flaser([math.inf, 3.0])), "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [math.inf, 3.0] and scan.range_max is None


def test_front_laser_max_parameter_and_explicit_range_max():
    text = log_of("PARAM robot_front_laser_max 80.99 nohost 0", flaser([81.91, 81.83, 12.0]))
    scan, _ = parse_carmen(text, "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [math.inf, math.inf, 12.0] and scan.range_max == 80.99
    scan, _ = parse_carmen(text, "t.log", DEFAULTS, range_max=10.0)
    assert scan.ranges.tolist() == [math.inf, math.inf, math.inf]
    with pytest.raises(InputError, match="range_max"):
        parse_carmen(text, "t.log", DEFAULTS, range_max=-1.0)
    with pytest.raises(InputError, match="line 1: robot_front_laser_max 'far'"):
        parse_carmen(log_of("PARAM robot_front_laser_max far nohost 0", flaser([1.0])), "t.log", DEFAULTS)


def test_invalid_readings_are_dropped_with_a_warning():
    scan, _ = parse_carmen(log_of(flaser([1.0, 0.0, -2.0, math.nan, 3.0])), "t.log", DEFAULTS)
    assert scan.ranges.tolist() == [1.0, 3.0]
    assert scan.sensors == ("beam0", "beam4")  # the logged beam numbers are kept
    np.testing.assert_allclose(np.degrees(scan.angles), [-90, 90])  # 5 beams: -90 to +90
    assert len(scan.warnings) == 3 and all("t.log: line 1: reading" in w for w in scan.warnings)
    with pytest.raises(InputError, match="no valid reading"):
        parse_carmen(log_of(flaser([0.0, 0.0])), "t.log", DEFAULTS)


# --- ROBOTLASER1 ----------------------------------------------------------------------------


def robotlaser(ranges: list[float], remissions: int = 0, max_range: float = 30.0) -> str:
    rs = " ".join(f"{r:g}" for r in ranges)
    rem = " ".join(["0.5"] * remissions)
    return (
        f"ROBOTLASER1 0 -1.5 3.0 0.5 {max_range} 0.01 0 {len(ranges)} {rs} {remissions} {rem} "
        "4.0 5.0 0.25 3.9 5.0 0.25 0.1 0.0 0.5 0.3 0.0 7.0 host 7.5"
    ).replace("  ", " ")


def test_robotlaser1_states_its_geometry_and_maximum():
    for remissions in (0, 3):
        scan, pose = parse_carmen(log_of(robotlaser([1.0, 30.0, 2.0], remissions)), "t.log", DEFAULTS)
        assert pose == (4.0, 5.0, 0.25)  # the laser pose, not the robot pose
        np.testing.assert_allclose(scan.angles, [-1.5, -1.0, -0.5])
        assert scan.ranges.tolist() == [1.0, math.inf, 2.0] and scan.range_max == 30.0
    assert read_carmen_log(log_of(robotlaser([1.0])), "t.log").records[0].timestamp == 7.5


def test_flaser_records_are_preferred_over_robotlaser1():
    text = log_of(robotlaser([9.0]), flaser([1.0, 2.0]))
    log = read_carmen_log(text, "t.log")
    assert [r.kind for r in log.records] == ["FLASER"]


# --- malformed logs -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("FLASER", "FLASER without a number of readings"),
        ("FLASER x 1 2", "number of readings 'x' is not a whole number"),
        ("FLASER 0 1 2 3 4 5 6 7 8 host 9", "number of readings 0 is out of range"),
        ("FLASER 3 1.0 2.0 0 0 0 0 0 0 1 host 1", "FLASER with 3 readings needs 14 fields"),
        ("FLASER 2 1.0 far 0 0 0 0 0 0 1 host 1", "reading 'far' is not a number"),
        ("FLASER 1 1.0 nan 0 0 0 0 0 1 host 1", "the pose must be finite numbers"),
        ("FLASER 1 1.0 0 0 0 0 0 0 1 host later", "logger time 'later' is not a number"),
        ("ROBOTLASER1 0 -1.5", "ROBOTLASER1 record is too short"),
        ("ROBOTLASER1 0 -1.5 3 0.5 30 0.01 0 2 1.0 2.0 0 1 2 3", "needs 26 fields, found 15"),
    ],
)
def test_malformed_laser_line_names_file_and_line(line, message):
    text = log_of("# header", line)
    with pytest.raises(InputError, match=message) as info:
        parse_carmen(text, "run.log", DEFAULTS)
    assert str(info.value).startswith("run.log: line 2: ")


def test_a_log_without_laser_records():
    with pytest.raises(InputError, match=r"run\.log: no FLASER or ROBOTLASER1 record"):
        parse_carmen(log_of("PARAM a b nohost 0", "ODOM 0 0 0 0 0 0 1 h 1"), "run.log", DEFAULTS)


# --- through parse_scan / load_scan ---------------------------------------------------------


def test_detection_of_carmen_text():
    assert looks_like_carmen(log_of("# c", "FLASER 1 1 0 0 0 0 0 0 1 h 1"))
    assert looks_like_carmen("ROBOTLASER1 0 1\n") and looks_like_carmen("PARAM x y\n")
    assert not looks_like_carmen("range,angle_deg\n1,0\n")
    assert not looks_like_carmen("RANGE,ANGLE_DEG\n")
    assert not looks_like_carmen('{"ranges": [1]}')


def test_parse_scan_reads_carmen_and_keeps_csv_and_json():
    text = log_of("PARAM robot_use_laser on nohost 0", flaser([1.0, 2.0]), flaser([3.0, 4.0]))
    assert parse_scan(text, "t.log", DEFAULTS).ranges.tolist() == [1.0, 2.0]
    assert parse_scan(text, "t.log", DEFAULTS, index=1).ranges.tolist() == [3.0, 4.0]
    assert parse_scan(text, "t.log", DEFAULTS, time=10.0).ranges.tolist() == [1.0, 2.0]
    assert parse_scan("range,angle_deg\n1,0\n", "s.csv", DEFAULTS).ranges.tolist() == [1.0]
    with pytest.raises(InputError, match="only selects a scan in a CARMEN log"):
        parse_scan("range,angle_deg\n1,0\n", "s.csv", DEFAULTS, time=3.0)


def test_load_scan_gzip_plain_log_and_stdin(tmp_path):
    text = log_of("# no record type on the first line", flaser([1.0, 2.0]), flaser([5.0, 6.0]))
    with gzip.open(tmp_path / "run.log.gz", "wt") as fh:
        fh.write(text)
    (tmp_path / "run.log").write_text(text)
    assert load_scan(str(tmp_path / "run.log.gz"), DEFAULTS, index=1).ranges.tolist() == [5.0, 6.0]
    assert load_scan(str(tmp_path / "run.log"), DEFAULTS).ranges.tolist() == [1.0, 2.0]
    assert load_scan("-", DEFAULTS, stdin_text=text, index=1).ranges.tolist() == [5.0, 6.0]
    with gzip.open(tmp_path / "scan.csv.gz", "wt") as fh:
        fh.write("range,angle_deg\n1.5,0\n")
    assert load_scan(str(tmp_path / "scan.csv.gz"), DEFAULTS).ranges.tolist() == [1.5]


def test_load_scan_bad_gzip_and_empty_log(tmp_path):
    (tmp_path / "bad.log.gz").write_bytes(b"not gzip at all")
    with pytest.raises(InputError, match=r"bad\.log\.gz: not a valid gzip file"):
        load_scan(str(tmp_path / "bad.log.gz"), DEFAULTS)
    whole = gzip.compress(log_of(flaser([1.0] * 50)).encode())
    (tmp_path / "cut.log.gz").write_bytes(whole[: len(whole) // 2])
    with pytest.raises(InputError, match=r"cut\.log\.gz: not a valid gzip file"):
        load_scan(str(tmp_path / "cut.log.gz"), DEFAULTS)
    with pytest.raises(InputError, match="no such file"):
        load_scan(str(tmp_path / "absent.log.gz"), DEFAULTS)
    (tmp_path / "empty.log").write_text("\n")
    with pytest.raises(InputError, match="file is empty"):
        load_scan(str(tmp_path / "empty.log"), DEFAULTS)


# --- the real logs --------------------------------------------------------------------------


def _radish(name: str) -> Path:
    path = RADISH / name
    if not path.exists():
        pytest.skip(f"{path} not available (shared data folder absent)")
    return path


def _first_flaser_tokens(path: Path) -> list[str]:
    with gzip.open(path, "rt") as fh:
        return next(line.split() for line in fh if line.startswith("FLASER"))


def test_aces_first_flaser_record():
    path = _radish("aces-corrected.log.gz")
    tokens = _first_flaser_tokens(path)
    scan, pose = parse_carmen(gzip.decompress(path.read_bytes()).decode(), str(path), DEFAULTS)
    assert int(tokens[1]) == 180 and len(scan) == 180
    assert pose == (float(tokens[182]), float(tokens[183]), float(tokens[184]))
    logged = np.array(tokens[2:182], dtype=float)
    np.testing.assert_array_equal(scan.ranges, np.where(logged >= 50.0, np.inf, logged))
    assert scan.range_max == 50.0
    # Through load_scan, by name.
    np.testing.assert_array_equal(load_scan(str(path), DEFAULTS).ranges, scan.ranges)


@pytest.mark.parametrize(("env", "beams", "range_max"), [("aces", 180, 50.0), ("freiburg-101", 360, 80.99)])
def test_real_logs_match_the_extracted_scans(env, beams, range_max):
    """Every one of the 50 extracted scans, found by its time, has the same beams and pose."""
    text = gzip.decompress(_radish(f"{env}-corrected.log.gz").read_bytes()).decode()
    log = read_carmen_log(text, env)
    with open(_radish(f"{env}_50scans_index.csv")) as fh:
        index = list(csv.DictReader(fh))
    with open(_radish(f"{env}_50scans.csv")) as fh:
        rows = list(csv.DictReader(fh))
    for entry in index:
        scan, pose = parse_carmen(text, env, DEFAULTS, time=float(entry["t"]))
        line = next(r.line for r in log.records if r.timestamp == float(entry["t"]))
        assert line == int(entry["log_line"])
        beams_of = [r for r in rows if r["scan_id"] == entry["scan_id"]]
        assert len(scan) == len(beams_of) == beams
        np.testing.assert_allclose(scan.angles, [float(r["angle_rad"]) for r in beams_of], atol=1e-6)
        expected = np.array([float(r["range_m"]) for r in beams_of])
        np.testing.assert_array_equal(scan.ranges, np.where(expected >= range_max, np.inf, expected))
        assert pose == pytest.approx(
            (float(entry["pose_x"]), float(entry["pose_y"]), float(entry["pose_theta"])), abs=1e-4
        )
