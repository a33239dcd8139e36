"""One rule for every scan format: REP 117 readings, radians that say so, layouts without ranges."""

from __future__ import annotations

import json
import math

import pytest

from localizer.core.scan import BeamDefaults
from localizer.errors import InputError
from localizer.io.load import load_sensor_layout, parse_scan
from localizer.io.scanfile import parse_scan_json


def test_nan_is_an_erroneous_reading_in_every_format():
    # It used to mean "no return" in a CSV and "dropped" in a LaserScan.
    csv_scan = parse_scan("range,angle_deg\n1.0,0\nnan,90\ninf,180\n", "s.csv", BeamDefaults())
    beams = json.dumps(
        {
            "beams": [
                {"range": 1.0, "angle_deg": 0},
                {"range": "nan", "angle_deg": 90},
                {"range": "inf", "angle_deg": 180},
            ]
        }
    )
    json_scan = parse_scan_json(beams, "s.json", BeamDefaults())
    laser = json.dumps({"angle_min": 0, "angle_increment": math.pi / 2, "ranges": [1.0, "nan", "inf"]})
    laser_scan = parse_scan_json(laser, "l.json", BeamDefaults())
    for s in (csv_scan, json_scan, laser_scan):
        assert s.ranges.tolist() == [1.0, math.inf]
        assert s.angles.tolist() == pytest.approx([0.0, math.pi])
        assert len(s.warnings) == 1 and "NaN reading dropped" in s.warnings[0]


def test_a_scan_of_nan_only_is_refused():
    with pytest.raises(InputError, match="no valid readings"):
        parse_scan("range,angle_deg\nnan,0\nnan,90\n", "s.csv", BeamDefaults())


def test_angle_deg_values_within_pi_over_a_wide_field_are_flagged_as_radians():
    radians = "range,angle_deg\n" + "".join(f"1.0,{a:.4f}\n" for a in (-1.5708, -0.7854, 0, 0.7854, 1.5708))
    s = parse_scan(radians, "s.csv", BeamDefaults())
    assert len(s.notes) == 1 and "angle_rad" in s.notes[0] and s.warnings == ()
    degrees = "range,angle_deg\n" + "".join(f"1.0,{a}\n" for a in (-90, -45, 0, 45, 90))
    assert parse_scan(degrees, "s.csv", BeamDefaults()).notes == ()
    narrow = "range,angle_deg\n1.0,-0.5\n1.0,0\n1.0,0.5\n"
    assert parse_scan(narrow, "s.csv", BeamDefaults()).notes == ()


def test_laserscan_in_degrees_is_refused():
    doc = {"angle_min": -90.0, "angle_max": 90.0, "angle_increment": 1.0, "ranges": [1.0] * 181}
    with pytest.raises(InputError, match="in degrees"):
        parse_scan_json(json.dumps(doc), "l.json", BeamDefaults())
    doc = {"angle_min": -math.pi, "angle_increment": 2 * math.pi / 360, "ranges": [1.0] * 360}
    assert len(parse_scan_json(json.dumps(doc), "l.json", BeamDefaults())) == 360


def test_sensor_layout_csv_needs_no_range(tmp_path):
    # The README's layout, which `simulate --sensors` used to refuse for lacking `range`.
    path = tmp_path / "layout.csv"
    path.write_text("x,y,angle_deg,beam_width_deg,sensor\n0.1,0,0,10,front\n-0.1,0,180,10,back\n")
    layout = load_sensor_layout(str(path), BeamDefaults())
    assert layout.sensors == ("front", "back")
    assert layout.mounts.tolist() == [[0.1, 0.0], [-0.1, 0.0]]
    with pytest.raises(InputError, match="range"):
        parse_scan(path.read_text(), str(path), BeamDefaults())
