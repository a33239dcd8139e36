"""``localize map import`` and ``localize map show`` through the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from localize_cli.app import app
from typer.testing import CliRunner

from localizer.io.load import load_map
from localizer.io.rosgrid import import_ros_map
from tests.support import paths

RADISH = paths.RADISH
RES = 0.05

runner = CliRunner()


def ros_map(folder: Path, name: str = "room") -> Path:
    """A 30x40-cell room with 2-cell walls and a pillar, as a ROS map."""
    grid = np.full((30, 40), 205, dtype=np.uint8)
    grid[2:28, 2:38] = 0
    grid[4:26, 4:36] = 254
    grid[12:16, 18:22] = 0
    (folder / f"{name}.pgm").write_bytes(b"P5\n40 30\n255\n" + grid.tobytes())
    path = folder / f"{name}.yaml"
    path.write_text(
        f"image: {name}.pgm\nresolution: {RES}\norigin: [-1.0, 2.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return path


def run(*args: str, input: str | None = None):
    return runner.invoke(app, list(args), input=input)


def one_line(text: str) -> bool:
    return text.strip() != "" and "\n" not in text.strip()


# --- import -----------------------------------------------------------------------------------


def test_import_writes_yaml_to_stdout_and_the_report_to_stderr(tmp_path):
    path = ros_map(tmp_path)
    result = run("map", "import", str(path))
    assert result.exit_code == 0, result.stderr
    m = load_map("-", stdin_text=result.stdout)
    expected, report = import_ros_map(str(path))
    assert m.name == "room"
    np.testing.assert_allclose(m.facets, expected.facets, atol=5e-7)  # 6 decimals in the YAML
    assert result.stdout.startswith("# Facets traced from the ROS map")
    assert one_line(result.stderr)
    assert f"{report.facets} facets" in result.stderr
    assert f"max {report.max_error:.4f} m" in result.stderr and "RMS" in result.stderr


def test_import_to_a_file_with_a_json_report(tmp_path):
    path = ros_map(tmp_path)
    out, rep = tmp_path / "room_facets.yaml", tmp_path / "report.json"
    result = run("map", "import", str(path), "-o", str(out), "--tolerance", "0", "--report", str(rep))
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    report = json.loads(rep.read_text())
    assert report["tolerance"] == 0.0
    assert report["facets"] == len(load_map(out).facets) == 12  # three rectangles on the cell edges
    assert report["max_error"] == 0.0 and report["regions"] == 2
    # The written map is a map like any other: facets reflect on their left.
    assert "facets:\n- [" in out.read_text()


def test_import_options_change_the_result(tmp_path):
    path = str(ros_map(tmp_path))
    fine = json.loads(run("map", "show", path, "--tolerance", "0").stdout)
    coarse = json.loads(run("map", "show", path, "--tolerance", "0.2").stdout)
    assert fine["import"]["tolerance"] == 0.0 and coarse["import"]["tolerance"] == 0.2
    assert coarse["facets"] <= fine["facets"]
    inset = json.loads(run("map", "show", path, "--tolerance", "0", "--inset", "0.025m").stdout)
    assert inset["import"]["inset"] == 0.025
    assert inset["bounds"]["xmin"] == pytest.approx(fine["bounds"]["xmin"] + 0.025)


def test_import_writes_nothing_when_a_destination_is_bad(tmp_path):
    path = str(ros_map(tmp_path))
    out, rep = tmp_path / "out.yaml", tmp_path / "missing" / "report.json"
    result = run("map", "import", path, "-o", str(out), "--report", str(rep))
    assert result.exit_code == 2 and one_line(result.stderr) and "folder does not exist" in result.stderr
    assert not out.exists()


def test_import_quiet_prints_no_report(tmp_path):
    result = run("--quiet", "map", "import", str(ros_map(tmp_path)))
    assert result.exit_code == 0 and result.stderr == ""


def test_import_of_a_segment_csv(tmp_path):
    seg = tmp_path / "walls.csv"
    seg.write_text("x1,y1,x2,y2,rms_m\n0,0,4,0,0.01\n4,0,4,3,0.01\n")
    result = run("map", "import", str(seg))
    assert result.exit_code == 0, result.stderr
    m = load_map("-", stdin_text=result.stdout)
    assert m.facets.tolist() == [[0, 0, 4, 0], [4, 0, 0, 0], [4, 0, 4, 3], [4, 3, 4, 0]]
    assert "4 facets" in result.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tolerance", "-0.1"], "--tolerance: '-0.1' must not be negative"),
        (["--tolerance", "fine"], "--tolerance: 'fine' is not a length"),
        (["--min-cells", "0"], "--min-cells: '0' must be at least 1"),
        (["--inset", "-1"], "--inset: '-1' must not be negative"),
        (["--inset", "2"], "inset: 2.0 must be between 0 and 10 cells"),
    ],
)
def test_import_bad_options_exit_2_one_line(tmp_path, args, message):
    out = tmp_path / "out.yaml"
    result = run("map", "import", str(ros_map(tmp_path)), "-o", str(out), *args)
    assert result.exit_code == 2
    assert one_line(result.stderr) and message in result.stderr
    assert not out.exists()


def test_import_bad_map_exit_2_one_line_and_no_file(tmp_path):
    path = ros_map(tmp_path)
    (tmp_path / "room.pgm").write_bytes(b"P5\n40 30\n255\n\x00\x00")
    out = tmp_path / "out.yaml"
    result = run("map", "import", str(path), "-o", str(out))
    assert result.exit_code == 2
    assert one_line(result.stderr) and "room.pgm: image data truncated" in result.stderr
    assert not out.exists()
    (tmp_path / "room.pgm").unlink()
    result = run("map", "import", str(path), "-o", str(out))
    assert result.exit_code == 2 and one_line(result.stderr) and "not found" in result.stderr
    path.write_text("resolution: 0.05\nimage: room.pgm\n")
    result = run("map", "import", str(path))
    assert result.exit_code == 2 and "key 'origin' is missing" in result.stderr
    result = run("map", "import", str(tmp_path / "absent.yaml"))
    assert result.exit_code == 2 and one_line(result.stderr) and "no such file" in result.stderr


# --- show -------------------------------------------------------------------------------------


def test_show_summarises_a_yaml_map(tmp_path):
    path = tmp_path / "hall.yaml"
    path.write_text(
        "name: hall\nfree_space:\n  - [[0, 0], [4, 0], [4, 3], [0, 3]]\n"
        "landmarks:\n  - {id: L1, x: 5, y: 1}\n  - {id: L2, x: 1, y: -2}\n"
    )
    result = run("map", "show", str(path))
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["name"] == "hall" and doc["format"] == "yaml"
    assert (doc["facets"], doc["landmarks"]) == (4, 2)
    assert doc["bounds"] == {"xmin": 0, "xmax": 5, "ymin": -2, "ymax": 3}
    assert "import" not in doc


def test_show_reads_segments_csv_and_ros_maps(tmp_path):
    seg = tmp_path / "walls.csv"
    seg.write_text("x1,y1,x2,y2\n0,0,4,0\n")
    doc = json.loads(run("map", "show", str(seg)).stdout)
    assert (doc["format"], doc["facets"], doc["name"]) == ("segments-csv", 2, "walls")
    doc = json.loads(run("map", "show", str(ros_map(tmp_path))).stdout)
    assert doc["format"] == "ros-map" and doc["facets"] == doc["import"]["facets"] > 0
    # The room's walls: x from -1 + 2 cells, y from 2 + 2 cells (rows 2..28 of 30).
    assert doc["bounds"]["xmin"] == pytest.approx(-1.0 + 2 * RES)
    assert doc["bounds"]["ymax"] == pytest.approx(2.0 + 28 * RES)
    stdin = run("map", "show", "-", input="x1,y1,x2,y2\n0,0,1,1\n")
    assert json.loads(stdin.stdout)["facets"] == 2


def test_show_plot_is_a_deterministic_svg(tmp_path):
    path = str(ros_map(tmp_path))
    first, second = tmp_path / "a.svg", tmp_path / "b.svg"
    assert run("map", "show", path, "--plot", str(first), "--normals").exit_code == 0
    assert run("map", "show", path, "--plot", str(second), "--normals").exit_code == 0
    svg = first.read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    assert first.read_bytes() == second.read_bytes()
    plain = tmp_path / "plain.svg"
    assert run("map", "show", path, "--plot", str(plain)).exit_code == 0
    assert plain.read_bytes() != first.read_bytes()  # the normals are drawn


def test_show_bad_input_exit_2_one_line(tmp_path):
    result = run("map", "show", str(tmp_path / "nope.yaml"))
    assert result.exit_code == 2 and one_line(result.stderr) and "no such file" in result.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("x1,y1,x2,y2\n0,0,1\n")
    result = run("map", "show", str(bad))
    assert result.exit_code == 2 and one_line(result.stderr) and "bad.csv: line 2" in result.stderr
    seg = tmp_path / "walls.csv"
    seg.write_text("x1,y1,x2,y2\n0,0,4,0\n")
    result = run("map", "show", str(seg), "--plot", str(tmp_path / "no" / "such" / "dir.svg"))
    assert result.exit_code == 2 and one_line(result.stderr) and "folder does not exist" in result.stderr
    assert result.stdout == ""


def test_map_help_lists_the_commands():
    result = run("map", "--help")
    assert result.exit_code == 0
    assert "import" in result.stdout and "show" in result.stdout


def test_real_aces_import_through_the_cli(tmp_path):
    path = RADISH / "aces.yaml"
    if not path.exists():
        pytest.skip(f"{path} not available (shared data folder absent)")
    out = tmp_path / "aces.yaml"
    result = run("map", "import", str(path), "-o", str(out))
    assert result.exit_code == 0, result.stderr
    m = load_map(out)
    assert m.name == "aces" and len(m.facets) > 1000
    assert f"{len(m.facets)} facets" in result.stderr
