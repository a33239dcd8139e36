"""Scan files (CSV, JSON beams, ROS LaserScan) and the unit-bearing option values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from localize_cli.values import (
    parse_angle,
    parse_count,
    parse_domain,
    parse_number,
    parse_pose,
    parse_positive,
    parse_range_error,
)

from localizer.core.bounds import RangeErrorModel
from localizer.core.scan import BeamDefaults, Scan
from localizer.errors import InputError
from localizer.io.load import load_scan, parse_scan
from localizer.io.scanfile import parse_scan_csv, scan_to_csv

DEFAULTS = BeamDefaults(range_error=RangeErrorModel(0.01, 0.02), beam_width=math.radians(10), angle_error=0.0)


def parse(text: str, source: str = "scan.csv", defaults: BeamDefaults = DEFAULTS) -> Scan:
    return parse_scan(text, source, defaults)


def same(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


# --- CSV --------------------------------------------------------------------------------------------


def test_csv_defaults_and_no_return() -> None:
    # REP 117 in a CSV too: inf (or an empty cell) is no return, NaN an erroneous reading, dropped.
    s = parse("range,angle_deg\n1.5,90\n,0\ninf,45\nnan,30\n2.0,-90\n")
    assert len(s) == 4
    assert s.ranges.tolist() == [1.5, math.inf, math.inf, 2.0]
    assert s.has_return.tolist() == [True, False, False, True]
    assert np.allclose(s.angles, np.radians([90, 0, 45, -90]))
    assert np.array_equal(s.mounts, np.zeros((4, 2)))
    assert np.allclose(s.half_widths, math.radians(5))
    # δ = absolute + relative · d where the file gives none; undefined without a return.
    assert s.range_errors[0] == pytest.approx(0.01 + 0.02 * 1.5)
    assert s.range_errors[3] == pytest.approx(0.01 + 0.02 * 2.0)
    assert np.isnan(s.range_errors[1:3]).all()
    assert s.sensors == ("beam0", "beam1", "beam2", "beam4")
    assert s.range_max is None
    assert len(s.warnings) == 1 and "line 5" in s.warnings[0] and "NaN" in s.warnings[0]


def test_csv_per_beam_columns_override_defaults() -> None:
    text = (
        "sensor,x,y,angle_rad,beam_width_deg,range,range_error\n"
        "front,0.2,0.1,0.5,30,2.0,0.07\n"
        "back,,,-0.5,,3.0,\n"
    )
    s = parse(text)
    assert s.sensors == ("front", "back")
    assert s.mounts.tolist() == [[0.2, 0.1], [0.0, 0.0]]
    assert s.angles.tolist() == [0.5, -0.5]
    assert s.half_widths == pytest.approx([math.radians(15), math.radians(5)])
    assert s.range_errors == pytest.approx([0.07, 0.01 + 0.02 * 3.0])


def test_csv_beam_width_in_radians_and_angle_error() -> None:
    d = BeamDefaults(RangeErrorModel(0, 0.02), math.radians(20), angle_error=0.01)
    s = parse("range,angle_deg,beam_width_rad\n1,0,0.2\n1,0,\n", defaults=d)
    assert s.half_widths == pytest.approx([0.1 + 0.01, math.radians(10) + 0.01])


def test_angle_deg_and_angle_rad_agree() -> None:
    deg = parse("range,angle_deg\n1,0\n2,90\n3,-180\n4,450\n")
    rad = parse(f"range,angle_rad\n1,0\n2,{math.pi / 2!r}\n3,{-math.pi!r}\n4,{2.5 * math.pi!r}\n")
    assert np.allclose(deg.angles, rad.angles, rtol=0, atol=1e-15)
    assert deg.ranges.tolist() == rad.ranges.tolist()


def test_csv_comments_blank_lines_spaces_crlf() -> None:
    text = "# a scan\n\n range , angle_deg \r\n# beam 0\n 1 , 2 \r\n\n\n3,4\r\n"
    s = parse(text)
    assert s.ranges.tolist() == [1.0, 3.0]
    assert np.allclose(s.angles, np.radians([2, 4]))


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("# c\nrange,angle_deg\n\n# note\n1,0\n\n1,abc\n", 7),
        ("range,angle_deg\n1,0\n# comment\n-1,0\n", 4),
        ("\n\n\nrange,angle_deg,foo\n1,0,2\n", 4),  # header errors name the header's line
        ('sensor,range,angle_deg\n"two\nlines",1,0\nc,1,zz\n', 4),  # a quoted field spans lines 2-3
        ('sensor,range,angle_deg\n"two\nlines",-1,0\n', 2),  # a record is named by its first line
    ],
)
def test_csv_messages_name_the_physical_line(text: str, line: int) -> None:
    with pytest.raises(InputError) as info:
        parse(text)
    assert f"scan.csv: line {line}: " in str(info.value)


BAD_CSV = {
    "unknown column": ("range,angle_deg,foo\n1,0,2\n", ["line 1", "foo"]),
    "repeated column": ("range,angle_deg,range\n1,0,2\n", ["line 1", "repeated"]),
    "missing range column": ("angle_deg\n0\n", ["line 1", "range"]),
    "missing angle column": ("range\n1\n", ["line 1", "angle_deg", "angle_rad"]),
    "both angle columns": ("range,angle_deg,angle_rad\n1,2,3\n", ["line 2", "angle_deg", "angle_rad"]),
    "wrong field count": ("range,angle_deg\n1,0\n1,0,3\n", ["line 3", "3 fields"]),
    "too few fields": ("range,angle_deg,x\n1,0\n", ["line 2", "2 fields"]),
    "non-number range": ("range,angle_deg\nfar,0\n", ["line 2", "far"]),
    "non-number angle": ("range,angle_deg\n1,north\n", ["line 2", "north"]),
    "missing angle value": ("range,angle_deg\n1,\n", ["line 2", "angle_deg"]),
    "infinite angle": ("range,angle_deg\n1,inf\n", ["line 2", "angle_deg"]),
    "negative range": ("range,angle_deg\n-0.5,0\n", ["line 2", "negative"]),
    "negative range_error": (
        "range,angle_deg,range_error\n1,0,-0.01\n",
        ["line 2", "range_error", "negative"],
    ),
    "beam width of 180 degrees": ("range,angle_deg,beam_width_deg\n1,0,180\n", ["line 2", "beam width"]),
    "beam width above 180 degrees": ("range,angle_deg,beam_width_deg\n1,0,200\n", ["line 2", "beam width"]),
    "negative beam width": ("range,angle_deg,beam_width_deg\n1,0,-1\n", ["line 2", "beam width"]),
    "non-finite mount": ("range,angle_deg,x\n1,0,nan\n", ["line 2", "x"]),
    "huge range": ("range,angle_deg\n1e9,0\n", ["line 2", "range"]),
    "header only": ("range,angle_deg\n", ["no beams"]),
    "header and comments only": ("range,angle_deg\n# nothing yet\n\n", ["no beams"]),
}


@pytest.mark.parametrize(("text", "expected"), list(BAD_CSV.values()), ids=list(BAD_CSV))
def test_malformed_csv(text: str, expected: list[str]) -> None:
    with pytest.raises(InputError) as info:
        parse(text)
    message = str(info.value)
    assert message.startswith("scan.csv: ")
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"


def test_beam_width_just_below_180_is_accepted() -> None:
    s = parse("range,angle_deg,beam_width_deg\n1,0,179.9\n")
    assert s.half_widths[0] == pytest.approx(math.radians(179.9) / 2)


@pytest.mark.parametrize("text", ["", "   \n\n", "\n"])
def test_empty_scan(text: str) -> None:
    with pytest.raises(InputError, match=r"scan\.csv: .*empty"):
        parse(text)


def test_load_scan_from_file_and_stdin(tmp_path: Path) -> None:
    p = tmp_path / "s.csv"
    p.write_text("range,angle_deg\n1,0\n")
    assert load_scan(str(p), DEFAULTS).ranges.tolist() == [1.0]
    assert load_scan("-", DEFAULTS, stdin_text="range,angle_deg\n2,0\n").ranges.tolist() == [2.0]
    with pytest.raises(InputError, match="<stdin>: line 2"):
        load_scan("-", DEFAULTS, stdin_text="range,angle_deg\nx,0\n")
    with pytest.raises(InputError, match="no such file"):
        load_scan(str(tmp_path / "missing.csv"), DEFAULTS)


def test_csv_with_byte_order_mark(tmp_path: Path) -> None:
    p = tmp_path / "s.csv"
    p.write_bytes("range,angle_deg\n1,0\n".encode("utf-8-sig"))
    assert load_scan(str(p), DEFAULTS).ranges.tolist() == [1.0]


# --- JSON beams -------------------------------------------------------------------------------------


def test_json_beams() -> None:
    doc = {
        "beams": [
            {"range": 1.5, "angle_deg": 90, "sensor": "left", "range_error": 0.1},
            {"range": None, "angle_rad": 0.25},
            {"range": 2, "angle_deg": 0, "x": 0.1, "y": -0.1, "beam_width_deg": 4},
        ]
    }
    s = parse(json.dumps(doc), "scan.json")
    assert s.ranges.tolist() == [1.5, math.inf, 2.0]
    assert s.angles == pytest.approx([math.pi / 2, 0.25, 0.0])
    assert s.sensors == ("left", "beam1", "beam2")
    assert s.mounts.tolist() == [[0, 0], [0, 0], [0.1, -0.1]]
    assert s.half_widths == pytest.approx([math.radians(5), math.radians(5), math.radians(2)])
    assert s.range_errors[0] == 0.1 and np.isnan(s.range_errors[1])
    assert s.range_errors[2] == pytest.approx(0.01 + 0.02 * 2)


BAD_JSON = {
    "not an object": ('{"beams": [', ["line 1", "JSON"]),
    "no beams or ranges": ('{"readings": []}', ["beams"]),
    "beams not a list": ('{"beams": {"range": 1}}', ["beams", "list"]),
    "beams empty": ('{"beams": []}', ["beams"]),
    "beam not an object": ('{"beams": [[1, 0]]}', ["beams[0]", "object"]),
    "unknown beam field": ('{"beams": [{"range": 1, "angle_deg": 0, "dist": 2}]}', ["beams[0]", "dist"]),
    "beam without angle": ('{"beams": [{"range": 1}]}', ["beams[0]", "angle_deg"]),
    "beam without range": ('{"beams": [{"angle_deg": 1}]}', ["beams[0]", "range"]),
    "boolean range": ('{"beams": [{"range": true, "angle_deg": 0}]}', ["beams[0]", "range"]),
    "second beam bad": (
        '{"beams": [{"range": 1, "angle_deg": 0}, {"range": -1, "angle_deg": 0}]}',
        ["beams[1]", "negative"],
    ),
    "sensor not a name": ('{"beams": [{"range": 1, "angle_deg": 0, "sensor": [1]}]}', ["beams[0]", "sensor"]),
}


@pytest.mark.parametrize(("text", "expected"), list(BAD_JSON.values()), ids=list(BAD_JSON))
def test_malformed_json(text: str, expected: list[str]) -> None:
    with pytest.raises(InputError) as info:
        parse(text, "scan.json")
    message = str(info.value)
    assert message.startswith("scan.json")
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"


def test_json_list_is_reported_as_json() -> None:
    with pytest.raises(InputError) as info:
        parse('[{"range": 1, "angle_deg": 0}]', "scan.json")
    assert "object" in str(info.value) or "JSON" in str(info.value)


# --- ROS LaserScan ----------------------------------------------------------------------------------


def laserscan(ranges: list, **extra: object) -> str:
    doc = {"angle_min": -0.5, "angle_increment": 0.25, "ranges": ranges, "range_min": 0.1, "range_max": 5.0}
    doc.update(extra)
    return json.dumps(doc)  # json writes inf/nan as Infinity/NaN, as ROS bridges do


def test_laserscan_rep117() -> None:
    ranges = [1.0, math.inf, 5.0, 7.5, math.nan, 0.05, -math.inf, "inf", None, 2.0]
    s = parse(laserscan(ranges), "scan.json")
    # +inf, ≥ range_max and "inf" are no return; NaN, null and < range_min are dropped with a warning.
    kept = [0, 1, 2, 3, 7, 9]
    assert len(s) == len(kept)
    assert s.ranges.tolist() == [1.0, math.inf, math.inf, math.inf, math.inf, 2.0]
    assert s.angles == pytest.approx([-0.5 + 0.25 * k for k in kept])  # angles keep their index
    assert s.range_max == 5.0
    assert np.isnan(s.range_errors[1:5]).all()
    assert s.range_errors[0] == pytest.approx(0.01 + 0.02)
    assert len(s.warnings) == 4
    for k in (4, 5, 6, 8):
        assert any(f"ranges[{k}]" in w for w in s.warnings), s.warnings
    assert all(w.startswith("scan.json: ") for w in s.warnings)


def test_laserscan_count_may_match_angle_max() -> None:
    s = parse(laserscan([1.0, 1.0, 1.0], angle_max=0.0), "scan.json")
    assert len(s) == 3


BAD_LASERSCAN = {
    "counts disagree with angle_max": (laserscan([1.0, 1.0, 1.0], angle_max=2.0), ["ranges", "give"]),
    "zero increment": (laserscan([1.0], angle_increment=0), ["angle_increment", "zero"]),
    "range_max below range_min": (laserscan([1.0], range_max=0.05), ["range_max"]),
    "missing increment": (json.dumps({"angle_min": 0, "ranges": [1]}), ["angle_increment"]),
    "ranges not a list": (laserscan([]), ["ranges"]),
    "non-number reading": (laserscan([1.0, "far"]), ["ranges[1]", "far"]),
    "only invalid readings": (laserscan([math.nan, 0.01]), ["ranges", "no valid"]),
    "non-finite angle_min": (laserscan([1.0], angle_min=math.nan), ["angle_min"]),
}


@pytest.mark.parametrize(("text", "expected"), list(BAD_LASERSCAN.values()), ids=list(BAD_LASERSCAN))
def test_malformed_laserscan(text: str, expected: list[str]) -> None:
    with pytest.raises(InputError) as info:
        parse(text, "scan.json")
    message = str(info.value)
    assert message.startswith("scan.json: ")
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"


# --- round trip -------------------------------------------------------------------------------------

names = st.text(
    alphabet=st.characters(whitelist_categories=("Lu", "Ll", "Nd"), whitelist_characters="_-. ,\"'/"),
    min_size=1,
    max_size=12,
).filter(lambda s: s == s.strip())


@st.composite
def scans(draw: st.DrawFn) -> Scan:
    n = draw(st.integers(1, 12))
    fin = st.floats(0.0, 1e5, allow_subnormal=False)
    ranges = np.array([draw(st.one_of(fin, st.just(math.inf))) for _ in range(n)])
    errors = np.array([draw(st.floats(0.0, 10.0)) for _ in range(n)])
    return Scan(
        ranges=ranges,
        angles=np.array([draw(st.floats(-4 * math.pi, 4 * math.pi)) for _ in range(n)]),
        mounts=np.array([[draw(st.floats(-5, 5)), draw(st.floats(-5, 5))] for _ in range(n)]),
        half_widths=np.array([draw(st.floats(0, 1.5)) for _ in range(n)]),
        range_errors=np.where(np.isfinite(ranges), errors, np.nan),
        sensors=tuple(draw(names) for _ in range(n)),
    )


@settings(deadline=None, max_examples=150)
@given(scans())
def test_scan_to_csv_round_trip(scan: Scan) -> None:
    back = parse_scan_csv(scan_to_csv(scan), "rt.csv", BeamDefaults())
    assert len(back) == len(scan)
    assert back.sensors == scan.sensors
    assert same(back.ranges, scan.ranges)
    assert same(back.range_errors, scan.range_errors)
    assert np.array_equal(back.mounts, scan.mounts)
    # Angles go through degrees with 10 decimals.
    assert np.allclose(back.angles, scan.angles, rtol=0, atol=1e-11)
    assert np.allclose(back.half_widths, scan.half_widths, rtol=0, atol=1e-11)


def test_scan_to_csv_round_trip_sensor_starting_with_hash() -> None:
    scan = Scan(
        np.array([1.0, 2.0]),
        np.zeros(2),
        np.zeros((2, 2)),
        np.full(2, 0.1),
        np.full(2, 0.02),
        sensors=("#front", "back"),
    )
    back = parse_scan_csv(scan_to_csv(scan), "rt.csv", BeamDefaults())
    assert len(back) == 2


# --- units ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "radians"),
    [
        ("10deg", math.radians(10)),
        ("10 deg", math.radians(10)),
        ("10°", math.radians(10)),
        (" -90deg ", -math.pi / 2),
        ("0.2rad", 0.2),
        ("+.5rad", 0.5),
        ("1e-3rad", 1e-3),
        ("360deg", 2 * math.pi),
    ],
)
def test_parse_angle(text: str, radians: float) -> None:
    assert parse_angle(text, "--x") == pytest.approx(radians, rel=1e-15)


def test_parse_angle_default_unit() -> None:
    assert parse_angle("10", "--x", default_unit="deg") == pytest.approx(math.radians(10))
    assert parse_angle("0.5", "--x", default_unit="rad") == 0.5
    assert parse_angle("1rad", "--x", default_unit="deg") == 1.0  # a written unit wins


@pytest.mark.parametrize("text", ["20", "deg", "", "10 degrees", "ten deg", "1e400deg", "2e6deg", "nan deg"])
def test_parse_angle_rejects(text: str) -> None:
    with pytest.raises(InputError) as info:
        parse_angle(text, "--beam-width")
    assert str(info.value).startswith("--beam-width: ")


def test_parse_angle_without_unit_says_how_to_write_it() -> None:
    with pytest.raises(InputError, match="20deg or 20rad"):
        parse_angle("20", "--beam-width")


@pytest.mark.parametrize(
    ("text", "absolute", "relative"),
    [
        ("2%", 0.0, 0.02),
        ("0.05", 0.05, 0.0),
        ("0.05m", 0.05, 0.0),
        ("0.03+1%", 0.03, 0.01),
        ("1%+0.03", 0.03, 0.01),
        ("0.03 + 1 %", 0.03, 0.01),
        ("1e-2+1%", 0.01, 0.01),
        ("0", 0.0, 0.0),
        ("99%", 0.0, 0.99),
    ],
)
def test_parse_range_error(text: str, absolute: float, relative: float) -> None:
    model = parse_range_error(text)
    assert model.absolute == pytest.approx(absolute)
    assert model.relative == pytest.approx(relative)
    assert model.bound(2.0) == pytest.approx(absolute + 2.0 * relative)


@pytest.mark.parametrize(
    "text", ["", "x", "-2%", "-0.01", "-0.01+2%", "100%", "150%", "nan%", "inf", "+", "2%%"]
)
def test_parse_range_error_rejects(text: str) -> None:
    with pytest.raises(InputError) as info:
        parse_range_error(text)
    assert str(info.value).startswith("--range-error: ")


def test_parse_range_error_metres_suffix_with_relative_term() -> None:
    assert parse_range_error("0.03m+1%") == RangeErrorModel(0.03, 0.01)


def test_parse_domain() -> None:
    d = parse_domain("-0.5:4.5,-0.5:3")
    assert (d.x, d.y, d.theta) == ((-0.5, 4.5), (-0.5, 3.0), None)
    d = parse_domain("0:1,0m:2m,0:360deg")
    assert d.y == (0.0, 2.0)
    assert d.theta == pytest.approx((0.0, 2 * math.pi))
    d = parse_domain("0:1,0:1,-180:180deg")  # a unit on the upper bound applies to both
    assert d.theta == pytest.approx((-math.pi, math.pi))
    d = parse_domain("0:1,0:1,0.1rad:0.5rad")
    assert d.theta == (0.1, 0.5)


@pytest.mark.parametrize(
    "text",
    [
        "1:0,0:1",  # lo > hi
        "0:1,1:1",  # lo = hi
        "0:1,0:1,10deg:5deg",
        "0:1,0:1,0:361deg",  # more than a full turn
        "0:1,0:1,0:6.3rad",
        "0:1,0:1,0:90",  # heading needs a unit
        "0:1",
        "0:1,0:1,0:1deg,0:1",
        "0:1:2,0:1",
        "a:1,0:1",
        "0:nan,0:1",
        "0:1e8,0:1",
        "",
    ],
)
def test_parse_domain_rejects(text: str) -> None:
    with pytest.raises(InputError) as info:
        parse_domain(text)
    assert str(info.value).startswith("--domain: ")


def test_parse_pose() -> None:
    assert parse_pose("1,2,90deg") == pytest.approx((1.0, 2.0, math.pi / 2))
    assert parse_pose("1,2,0.5") == (1.0, 2.0, 0.5)  # bare heading is radians
    assert parse_pose("1m, 2m, 30 deg") == pytest.approx((1.0, 2.0, math.pi / 6))
    assert parse_pose("-1.5,0,-0.25rad") == (-1.5, 0.0, -0.25)


@pytest.mark.parametrize("text", ["1,2", "1,2,3,4", "1,2,x", "nan,2,0", "1,inf,0", "", "1;2;3"])
def test_parse_pose_rejects(text: str) -> None:
    with pytest.raises(InputError) as info:
        parse_pose(text, "--truth")
    assert str(info.value).startswith("--truth: ")


def test_parse_count_positive_number() -> None:
    assert parse_count("16", "--outliers") == 16
    assert parse_count(" 3 ", "--outliers") == 3
    assert parse_count("0", "--outliers") == 0
    for bad, minimum in (("-1", 0), ("1.5", 0), ("x", 0), ("", 0), ("0", 1), ("1e3", 0)):
        with pytest.raises(InputError, match=r"^--outliers: "):
            parse_count(bad, "--outliers", minimum=minimum)
    assert parse_positive("0.5m", "--eps") == 0.5
    assert parse_positive("2", "--time-limit") == 2.0
    for bad in ("0", "-1", "inf", "nan", "x"):
        with pytest.raises(InputError, match=r"^--eps: "):
            parse_positive(bad, "--eps")
    assert parse_number("1e3", "--x") == 1000.0
    for bad in ("abc", "inf", "-inf", "nan", ""):
        with pytest.raises(InputError, match=r"^--x: "):
            parse_number(bad, "--x")
