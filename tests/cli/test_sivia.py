"""``localize sivia`` through the CLI: summary, paving files, plot, exit codes and messages."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from tests.support import paths
from tests.support.cli import run, stderr_lines

MAPS = paths.MAPS
CORRIDORS = str(MAPS / "two-corridors.yaml")
POSE = (1.0, 1.2, math.radians(20))
POSE_ARG = "1,1.2,20deg"
BOX_COLUMNS = ["x_lo", "x_hi", "y_lo", "y_hi", "theta_lo", "theta_hi", "status", "component"]
TWO_PI = 2 * math.pi


@pytest.fixture(scope="module")
def scan_text() -> str:
    res = run(["simulate", CORRIDORS, "--pose", POSE_ARG, "--seed", "1"])
    assert res.exit_code == 0, res.stderr
    return res.stdout


@pytest.fixture(scope="module")
def scan_file(tmp_path_factory: pytest.TempPathFactory, scan_text: str) -> Path:
    p = tmp_path_factory.mktemp("inputs") / "scan.csv"
    p.write_text(scan_text)
    return p


def arc_contains(start: float, width: float, theta: float) -> bool:
    return float(np.mod(theta - start, TWO_PI)) <= width + 1e-9 or width >= TWO_PI


def in_hypothesis(h: dict, pose: tuple[float, float, float]) -> bool:
    b = h["bounds"]
    return (
        b["x"][0] <= pose[0] <= b["x"][1]
        and b["y"][0] <= pose[1] <= b["y"][1]
        and arc_contains(b["theta"]["from"], b["theta"]["width"], pose[2])
    )


# --- success --------------------------------------------------------------------------------------


def test_sivia_from_stdin_finds_the_pose(scan_text: str) -> None:
    res = run(["sivia", CORRIDORS, "-", "--truth", POSE_ARG], input=scan_text)
    assert res.exit_code == 0, res.stderr
    assert res.stderr == ""  # data alone on stdout, and nothing to warn about
    doc = json.loads(res.stdout)
    assert doc["status"] == "feasible"
    assert doc["stats"]["complete"] is True
    assert doc["truth"]["in_outer_approximation"] is True
    assert doc["truth"]["pose"]["theta"] == pytest.approx(POSE[2])
    hyps = doc["hypotheses"]
    assert len(hyps) >= 1
    assert [h["id"] for h in hyps] == list(range(len(hyps)))
    assert any(in_hypothesis(h, POSE) for h in hyps)
    best = hyps[0]  # the largest: here the one around the true pose
    assert best["pose"]["x"] == pytest.approx(POSE[0], abs=0.1)
    assert best["pose"]["y"] == pytest.approx(POSE[1], abs=0.1)
    assert 0 <= best["pose"]["theta"] < TWO_PI
    assert math.cos(best["pose"]["theta"] - POSE[2]) > math.cos(0.2)
    # The inputs are echoed so that the file explains itself.
    inputs = doc["inputs"]
    assert inputs["map"] == "two-corridors" and inputs["beams"] == 24 and inputs["outliers"] == 0
    assert inputs["scan_file"] == "-"
    for h in hyps:
        assert h["volume"] >= h["inside_volume"] >= 0
        assert h["boxes"]["inside"] + h["boxes"]["boundary"] >= 1
        assert len(h["matching"]) == 24


def test_sivia_text_format(scan_file: Path) -> None:
    res = run(["sivia", CORRIDORS, str(scan_file), "--format", "text"])
    assert res.exit_code == 0, res.stderr
    assert res.stdout.startswith("map two-corridors")
    assert "complete" in res.stdout
    doc = json.loads(run(["sivia", CORRIDORS, str(scan_file)]).stdout)
    rows = [ln.split() for ln in res.stdout.splitlines() if ln.split() and ln.split()[0].isdigit()]
    assert len(rows) == len(doc["hypotheses"])
    assert float(rows[0][1]) == pytest.approx(doc["hypotheses"][0]["pose"]["x"], abs=5e-4)
    assert float(rows[0][2]) == pytest.approx(doc["hypotheses"][0]["pose"]["y"], abs=5e-4)


def test_sivia_is_deterministic(scan_file: Path) -> None:
    args = ["sivia", CORRIDORS, str(scan_file), "--no-timings"]
    assert run(args).stdout == run(args).stdout


def read_boxes_csv(path: Path) -> tuple[list[str], list[dict]]:
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def check_boxes(rows: list[list], doc: dict) -> None:
    """The paving agrees with the summary: statuses, components, counts, bounds."""
    hyps = doc["hypotheses"]
    st = doc["stats"]
    assert len(rows) == st["inside_boxes"] + st["boundary_boxes"]
    assert {r[6] for r in rows} <= {"inside", "boundary"}
    comps = [int(r[7]) for r in rows]
    assert set(comps) == set(range(len(hyps)))
    dom = doc["inputs"]["domain"]
    b = np.array([[float(v) for v in r[:6]] for r in rows])
    assert (b[:, 0::2] <= b[:, 1::2]).all()
    assert b[:, 0].min() >= dom["x"][0] and b[:, 1].max() <= dom["x"][1]
    assert b[:, 2].min() >= dom["y"][0] and b[:, 3].max() <= dom["y"][1]
    assert b[:, 4].min() >= dom["theta"][0] and b[:, 5].max() <= dom["theta"][1]
    for h in hyps:
        mine = np.array([c == h["id"] for c in comps])
        status = np.array([r[6] for r in rows])[mine]
        assert (status == "inside").sum() == h["boxes"]["inside"]
        assert (status == "boundary").sum() == h["boxes"]["boundary"]
        assert h["bounds"]["x"] == [b[mine, 0].min(), b[mine, 1].max()]
        assert h["bounds"]["y"] == [b[mine, 2].min(), b[mine, 3].max()]
    # The truth lies in a box, as the summary says.
    inside = (
        (b[:, 0] <= POSE[0])
        & (POSE[0] <= b[:, 1])
        & (b[:, 2] <= POSE[1])
        & (POSE[1] <= b[:, 3])
        & (b[:, 4] <= POSE[2])
        & (POSE[2] <= b[:, 5])
    )
    assert inside.any() == doc["truth"]["in_outer_approximation"] is True


def test_sivia_boxes_csv_and_json(tmp_path: Path, scan_file: Path) -> None:
    out_csv, out_json = tmp_path / "paving.csv", tmp_path / "paving.json"
    res_csv = run(["sivia", CORRIDORS, str(scan_file), "--truth", POSE_ARG, "--boxes", str(out_csv)])
    res_json = run(["sivia", CORRIDORS, str(scan_file), "--truth", POSE_ARG, "--boxes", str(out_json)])
    assert res_csv.exit_code == 0 and res_json.exit_code == 0, res_csv.stderr + res_json.stderr
    doc = json.loads(res_csv.stdout)
    header, rows = read_boxes_csv(out_csv)
    assert header == BOX_COLUMNS
    csv_rows = [[r[c] for c in BOX_COLUMNS] for r in rows]
    check_boxes(csv_rows, doc)
    paving = json.loads(out_json.read_text())
    assert paving["columns"] == BOX_COLUMNS
    check_boxes(paving["boxes"], json.loads(res_json.stdout))
    # Same paving both ways, to the last bit (floats are written in round-trip form).
    as_csv = [[float(v) for v in r[:6]] + [r[6], int(r[7])] for r in csv_rows]
    assert as_csv == paving["boxes"]


def test_sivia_plot_is_svg(tmp_path: Path, scan_file: Path) -> None:
    out = tmp_path / "plot.svg"
    res = run(["sivia", CORRIDORS, str(scan_file), "--truth", POSE_ARG, "--plot", str(out)])
    assert res.exit_code == 0, res.stderr
    text = out.read_text()
    assert "<svg" in text
    root = ET.fromstring(text)
    assert root.tag.endswith("svg")
    json.loads(res.stdout)  # the summary still goes to stdout


def test_sivia_output_file(tmp_path: Path, scan_file: Path) -> None:
    out = tmp_path / "summary.json"
    res = run(["sivia", CORRIDORS, str(scan_file), "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    assert res.stdout == ""
    assert json.loads(out.read_text())["status"] == "feasible"


@pytest.mark.parametrize("budget", [["--max-boxes", "1"], ["--max-boxes", "50"], ["--time-limit", "0.0001"]])
def test_sivia_anytime_stop(scan_file: Path, budget: list[str]) -> None:
    res = run(["sivia", CORRIDORS, str(scan_file), "--truth", POSE_ARG, *budget])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["stats"]["complete"] is False
    assert doc["stats"]["stop_reason"] in ("max_boxes", "time_limit")
    assert doc["truth"]["in_outer_approximation"] is True
    assert any(in_hypothesis(h, POSE) for h in doc["hypotheses"])
    assert any("stopped early" in ln for ln in stderr_lines(res))


# --- exit 1: the data do not fit the map -------------------------------------------------------------


def test_sivia_inconsistent_scan_exits_1(tmp_path: Path, scan_file: Path) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    small = inputs / "small.yaml"  # 1 m × 1 m: the 2.35 m reading of the scan cannot fit
    small.write_text("name: small\nfree_space:\n  - [[0, 0], [1, 0], [1, 1], [0, 1]]\n")
    out = tmp_path / "summary.json"
    res = run(["sivia", str(small), str(scan_file), "--outliers", "0", "-o", str(out)])
    assert res.exit_code == 1, res.stderr
    lines = stderr_lines(res)
    assert len(lines) == 1 and "outliers" in lines[0]
    assert "Traceback" not in res.stderr
    doc = json.loads(out.read_text())
    assert doc["status"] == "empty"
    assert doc["hypotheses"] == []
    res = run(["sivia", str(small), str(scan_file), "--format", "text"])
    assert res.exit_code == 1
    assert "no feasible pose" in res.stdout


# --- exit 2: bad input --------------------------------------------------------------------------------


def bad_inputs(tmp: Path) -> dict[str, tuple[list[str], str, str | None]]:
    """name -> (argv after 'sivia', text the message must name, stdin); files live in ``tmp``."""
    bad_map, bad_scan, good_scan = tmp / "bad-map.yaml", tmp / "bad-scan.csv", tmp / "scan.csv"
    return {
        "missing map": (["nope.yaml", str(good_scan)], "nope.yaml", None),
        "missing scan": ([CORRIDORS, "nope.csv"], "nope.csv", None),
        "malformed map": ([str(bad_map), str(good_scan)], "facets[1]", None),
        "malformed scan": ([CORRIDORS, str(bad_scan)], "line 3", None),
        "malformed scan on stdin": ([CORRIDORS, "-"], "<stdin>", "range,angle_deg\n1,zero\n"),
        "negative eps": ([CORRIDORS, str(good_scan), "--eps", "-1"], "--eps", None),
        "zero eps-theta": ([CORRIDORS, str(good_scan), "--eps-theta", "0deg"], "--eps-theta", None),
        "beam width without unit": ([CORRIDORS, str(good_scan), "--beam-width", "20"], "--beam-width", None),
        "beam width of 180deg": ([CORRIDORS, str(good_scan), "--beam-width", "180deg"], "--beam-width", None),
        "reversed domain": ([CORRIDORS, str(good_scan), "--domain", "1:0,0:1"], "--domain", None),
        "outliers not a number": ([CORRIDORS, str(good_scan), "--outliers", "x"], "--outliers", None),
        "outliers = beams": ([CORRIDORS, str(good_scan), "--outliers", "24"], "--outliers", None),
        "outliers > beams": ([CORRIDORS, str(good_scan), "--outliers", "100"], "--outliers", None),
        "unknown model": ([CORRIDORS, str(good_scan), "--model", "laser"], "--model", None),
        "range error": ([CORRIDORS, str(good_scan), "--range-error", "abc"], "--range-error", None),
        "format": ([CORRIDORS, str(good_scan), "--format", "xml"], "--format", None),
        "truth": ([CORRIDORS, str(good_scan), "--truth", "1,2"], "--truth", None),
        "time limit": ([CORRIDORS, str(good_scan), "--time-limit", "-3"], "--time-limit", None),
        "max boxes": ([CORRIDORS, str(good_scan), "--max-boxes", "0"], "--max-boxes", None),
        "both from stdin": (["-", "-"], "stdin", "x"),
    }


BAD_NAMES = list(bad_inputs(Path(".")))


@pytest.mark.parametrize("name", BAD_NAMES)
def test_sivia_bad_input_exits_2_with_one_line(tmp_path: Path, scan_text: str, name: str) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    (inputs / "scan.csv").write_text(scan_text)
    (inputs / "bad-map.yaml").write_text("facets:\n  - [0, 0, 1, 1]\n  - [2, 2, 2, 2]\n")
    (inputs / "bad-scan.csv").write_text("range,angle_deg\n1.0,0\n-2,15\n")
    args, named, stdin = bad_inputs(inputs)[name]
    outs = tmp_path / "out"
    outs.mkdir()
    targets = [
        "-o",
        str(outs / "summary.json"),
        "--boxes",
        str(outs / "boxes.csv"),
        "--plot",
        str(outs / "plot.svg"),
    ]
    res = run(["sivia", *args, *targets], input=stdin)
    assert res.exit_code == 2, (res.exit_code, res.stderr)
    lines = stderr_lines(res)
    assert len(lines) == 1, res.stderr
    assert named in lines[0]
    assert lines[0].startswith("localize: error: ")
    assert "Traceback" not in res.stderr
    assert res.stdout == ""
    assert list(outs.iterdir()) == []  # nothing written, not even a temporary


def test_sivia_bad_output_folder_exits_2(tmp_path: Path, scan_file: Path) -> None:
    target = tmp_path / "no-such-folder" / "boxes.csv"
    res = run(["sivia", CORRIDORS, str(scan_file), "--boxes", str(target)])
    assert res.exit_code == 2
    lines = stderr_lines(res)
    assert len(lines) == 1 and "no-such-folder" in lines[0]


def test_sivia_bad_plot_folder_writes_nothing(tmp_path: Path, scan_file: Path) -> None:
    boxes = tmp_path / "boxes.csv"
    res = run(
        ["sivia", CORRIDORS, str(scan_file), "--boxes", str(boxes), "--plot", str(tmp_path / "no" / "p.svg")]
    )
    assert res.exit_code == 2
    assert not boxes.exists()


@pytest.mark.parametrize("args", [["--bogus"], []], ids=["unknown option", "missing argument"])
def test_sivia_usage_errors_are_one_line(scan_file: Path, args: list[str]) -> None:
    extra = [str(scan_file)] if args else []
    res = run(["sivia", CORRIDORS, *extra, *args])
    assert res.exit_code == 2
    assert len(stderr_lines(res)) == 1, res.stderr


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    res = run(["--debug", "sivia", str(tmp_path / "nope.yaml"), "-"], input="")
    assert res.exit_code == 2
    assert "Traceback" in res.stderr
    assert stderr_lines(res)[-1].startswith("localize: error: ")


# --- a real pipeline ----------------------------------------------------------------------------------


def localize_command() -> list[str]:
    script = Path(sys.executable).parent / "localize"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "from localize_cli.app import main; main()"]


def test_simulate_pipes_into_sivia() -> None:
    cmd = localize_command()
    simulate = subprocess.Popen(
        [*cmd, "simulate", CORRIDORS, "--pose", POSE_ARG], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    sivia = subprocess.run(
        [*cmd, "sivia", CORRIDORS, "-", "--truth", POSE_ARG],
        stdin=simulate.stdout,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert simulate.stdout is not None
    simulate.stdout.close()
    assert simulate.wait(timeout=60) == 0
    assert sivia.returncode == 0, sivia.stderr
    doc = json.loads(sivia.stdout)
    assert doc["status"] == "feasible"
    assert doc["truth"]["in_outer_approximation"] is True


def test_jobs_change_nothing_but_the_cores_used(scan_file) -> None:
    outs = [run(["sivia", CORRIDORS, str(scan_file), "--no-timings", "--jobs", jobs]) for jobs in "12"]
    assert all(r.exit_code == 0 for r in outs), outs[0].stderr
    assert outs[0].stdout == outs[1].stdout and outs[0].stdout
    bad = run(["sivia", CORRIDORS, str(scan_file), "--jobs", "0"])
    assert bad.exit_code == 2 and stderr_lines(bad) == ["localize: error: --jobs: '0' must be at least 1"]
