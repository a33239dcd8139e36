"""``localize simulate`` through the CLI: the scan it writes, its options, and its errors."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
from localize_cli.app import app
from typer.testing import CliRunner

from localizer.core.scan import BeamDefaults
from localizer.io.load import load_map, parse_scan
from localizer.simulate.ranges import sonar_ring, true_ranges

MAPS = Path(__file__).resolve().parents[1] / "maps"
CORRIDORS = str(MAPS / "two-corridors.yaml")
HALL = str(MAPS / "hall.yaml")


def run(args: list[str], input: str | None = None):
    return CliRunner().invoke(app, args, input=input)


def scan_of(text: str):
    return parse_scan(text, "<stdout>", BeamDefaults())


def test_simulate_writes_a_scan_that_parses() -> None:
    res = run(["simulate", CORRIDORS, "--pose", "1,1.2,20deg"])
    assert res.exit_code == 0, res.stderr
    assert res.stderr == ""
    s = scan_of(res.stdout)
    assert len(s) == 24
    assert np.allclose(np.degrees(s.angles), np.arange(24) * 15)
    assert np.allclose(np.degrees(2 * s.half_widths), 20)
    assert np.isfinite(s.ranges).all()  # a closed map answers every beam
    assert s.range_errors == pytest.approx(0.02 * s.ranges)  # --range-error 2% by default
    # The readings are those of the pose asked for, within their bounds.
    m = load_map(CORRIDORS)
    true = true_ranges(m.facets, sonar_ring(24), (1.0, 1.2, math.radians(20)))
    assert np.all(np.abs(s.ranges - true) <= s.range_errors)


def test_simulate_is_deterministic_per_seed() -> None:
    a = run(["simulate", CORRIDORS, "--pose", "1,1.2,20deg", "--seed", "5"]).stdout
    b = run(["simulate", CORRIDORS, "--pose", "1,1.2,20deg", "--seed", "5"]).stdout
    c = run(["simulate", CORRIDORS, "--pose", "1,1.2,20deg", "--seed", "6"]).stdout
    assert a == b
    assert a != c


def test_simulate_output_file(tmp_path: Path) -> None:
    out = tmp_path / "scan.csv"
    res = run(["simulate", CORRIDORS, "--pose", "1,1.2,0.35", "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    assert res.stdout == ""
    assert out.read_text() == run(["simulate", CORRIDORS, "--pose", "1,1.2,0.35"]).stdout
    assert [p.name for p in tmp_path.iterdir()] == ["scan.csv"]  # no temporary left behind


def test_simulate_ring_options() -> None:
    res = run(
        [
            "simulate",
            CORRIDORS,
            "--pose",
            "2,1.2,0",
            "--sensors",
            "8",
            "--ring-radius",
            "0.2",
            "--beam-width",
            "30deg",
            "--range-error",
            "0.05",
        ]
    )
    assert res.exit_code == 0, res.stderr
    s = scan_of(res.stdout)
    assert len(s) == 8
    assert np.allclose(np.hypot(s.mounts[:, 0], s.mounts[:, 1]), 0.2)
    assert np.allclose(s.half_widths, math.radians(15))
    assert np.allclose(s.range_errors, 0.05)


def test_simulate_layout_from_a_scan_file(tmp_path: Path) -> None:
    layout = tmp_path / "layout.csv"
    layout.write_text("sensor,x,y,angle_deg,range\nfront,0.1,0,0,1\nleft,0,0.1,90,1\nback,-0.1,0,180,1\n")
    res = run(["simulate", CORRIDORS, "--pose", "2,1.2,0", "--sensors", str(layout)])
    assert res.exit_code == 0, res.stderr
    s = scan_of(res.stdout)
    assert s.sensors == ("front", "left", "back")
    assert np.allclose(np.degrees(s.angles), [0, 90, 180])
    assert s.mounts.tolist() == [[0.1, 0.0], [0.0, 0.1], [-0.1, 0.0]]


def test_simulate_max_range_and_outliers() -> None:
    res = run(["simulate", HALL, "--pose", "1,1,0", "--max-range", "3"])
    assert res.exit_code == 0, res.stderr
    s = scan_of(res.stdout)
    assert np.isinf(s.ranges).any() and np.isfinite(s.ranges).any()
    assert (s.ranges[np.isfinite(s.ranges)] < 3 * 1.03).all()
    res = run(
        [
            "simulate",
            CORRIDORS,
            "--pose",
            "1,1.2,0",
            "--outliers",
            "4",
            "--outlier-kind",
            "max",
            "--max-range",
            "9",
        ]
    )
    assert res.exit_code == 0, res.stderr
    s = scan_of(res.stdout)
    assert np.isclose(s.ranges, 0.999 * 9).sum() == 4


def test_simulate_map_from_stdin() -> None:
    room = "free_space:\n  - [[0, 0], [3, 0], [3, 2], [0, 2]]\n"
    res = run(["simulate", "-", "--pose", "1,1,0", "--sensors", "4", "--noise", "0"], input=room)
    assert res.exit_code == 0, res.stderr
    assert scan_of(res.stdout).ranges == pytest.approx([2.0, 1.0, 1.0, 1.0])


def test_simulate_cone_model_runs() -> None:
    res = run(["simulate", CORRIDORS, "--pose", "1,1.2,0", "--model", "cone"])
    assert res.exit_code == 0, res.stderr
    assert len(scan_of(res.stdout)) == 24


BAD = {
    "pose with two numbers": (["--pose", "1,2"], "--pose"),
    "pose not a number": (["--pose", "x,1,0"], "--pose"),
    "model": (["--pose", "1,1.2,0", "--model", "laser"], "--model"),
    "outlier kind": (["--pose", "1,1.2,0", "--outlier-kind", "some"], "--outlier-kind"),
    "more outliers than beams": (["--pose", "1,1.2,0", "--outliers", "30"], "--outliers"),
    "negative outliers": (["--pose", "1,1.2,0", "--outliers", "-1"], "--outliers"),
    "range error of 200%": (["--pose", "1,1.2,0", "--range-error", "200%"], "--range-error"),
    "beam width without unit": (["--pose", "1,1.2,0", "--beam-width", "20"], "--beam-width"),
    "noise above one": (["--pose", "1,1.2,0", "--noise", "2"], "--noise"),
    "zero max range": (["--pose", "1,1.2,0", "--max-range", "0"], "--max-range"),
    "no sensors": (["--pose", "1,1.2,0", "--sensors", "0"], "--sensors"),
    "negative ring radius": (["--pose", "1,1.2,0", "--ring-radius", "-1"], "--ring-radius"),
    "missing layout file": (["--pose", "1,1.2,0", "--sensors", "nope.csv"], "nope.csv"),
}


@pytest.mark.parametrize(("args", "names"), list(BAD.values()), ids=list(BAD))
def test_simulate_bad_options_exit_2(tmp_path: Path, args: list[str], names: str) -> None:
    out = tmp_path / "scan.csv"
    res = run(["simulate", CORRIDORS, *args, "-o", str(out)])
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert names in lines[0]
    assert "Traceback" not in res.stderr
    assert res.stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("map_text", "names"),
    [
        (None, "missing.yaml"),
        ("facets:\n  - [0, 0, 1]\n", "facets[0]"),
        ("landmarks:\n  - {id: A, x: 0, y: 0}\n", "no facets"),
    ],
    ids=["missing map", "malformed map", "map without facets"],
)
def test_simulate_bad_map_exit_2(tmp_path: Path, map_text: str | None, names: str) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    path = inputs / "missing.yaml"
    if map_text is not None:
        path = inputs / "map.yaml"
        path.write_text(map_text)
    out = tmp_path / "scan.csv"
    res = run(["simulate", str(path), "--pose", "0.5,0.5,0", "-o", str(out)])
    assert res.exit_code == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and names in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()


def test_simulate_bearings() -> None:
    lm = "landmarks:\n  - {id: A, x: 0, y: 0}\n  - {id: B, x: 3, y: 0}\n  - {id: C, x: 0, y: 3}\n"
    res = run(["simulate", "-", "--pose", "1,1,10deg", "--bearings", "--sigma", "0.5deg"], input=lm)
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(io.StringIO(res.stdout)))
    assert [r["landmark"] for r in rows] == ["A", "B", "C"]
    for r in rows:
        x, y = {"A": (0, 0), "B": (3, 0), "C": (0, 3)}[r["landmark"]]
        true = math.degrees(math.atan2(y - 1, x - 1)) - 10
        err = (float(r["bearing_deg"]) - true + 180) % 360 - 180
        assert abs(err) < 5 * 0.5  # five sigma


def test_simulate_bearings_needs_landmarks() -> None:
    res = run(["simulate", CORRIDORS, "--pose", "1,1,0", "--bearings"])
    assert res.exit_code == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "landmarks" in lines[0]
