"""``localize bearings`` and ``localize simulate --bearings`` from the command line."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from localize_cli.app import app
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parents[2]
MAP = str(ROOT / "maps" / "landmarks.yaml")
POSE = "3.5,2.5,30deg"

runner = CliRunner()


def simulate(*extra: str) -> str:
    result = runner.invoke(app, ["simulate", MAP, "--pose", POSE, "--bearings", *extra])
    assert result.exit_code == 0, result.stderr
    return result.stdout


def bearings(stdin: str | None, *args: str):
    return runner.invoke(app, ["bearings", MAP, *args], input=stdin)


def one_error_line(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def test_simulate_then_solve_through_stdin() -> None:
    text = simulate("--sigma", "0.5deg", "--seed", "4")
    assert text.splitlines()[0] == "landmark,bearing_deg,sigma_deg"
    result = bearings(text, "-")
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["status"] == "ok" and out["method"] == "shimshoni"
    assert out["map"] == "landmarks-room"
    assert math.hypot(out["pose"]["x"] - 3.5, out["pose"]["y"] - 2.5) < 0.15
    assert abs(out["pose"]["theta"] - math.radians(30)) < 0.02
    assert out["sigma"]["estimated"] is False
    assert out["chi2"]["dof"] == 5 and out["cheirality_ok"] is True
    assert out["input"]["method"] == "shimshoni"


@pytest.mark.parametrize("method", ["linear", "shimshoni", "ml"])
def test_noise_free_bearings_give_the_pose_for_every_method(method: str) -> None:
    result = bearings(simulate("--sigma", "0deg"), "-", "--method", method)
    assert result.exit_code == 0, result.stderr
    pose = json.loads(result.stdout)["pose"]
    assert pose["x"] == pytest.approx(3.5, abs=1e-9)
    assert pose["y"] == pytest.approx(2.5, abs=1e-9)
    assert pose["theta"] == pytest.approx(math.radians(30), abs=1e-10)


def test_misidentified_landmarks_exit_1_unless_rejected() -> None:
    text = simulate("--sigma", "0.5deg", "--outliers", "2", "--seed", "3")
    plain = bearings(text, "-")
    assert plain.exit_code == 1
    assert "--outliers auto" in one_error_line(plain)
    assert json.loads(plain.stdout)["status"] == "inconsistent"  # the result still says why
    robust = bearings(text, "-", "--outliers", "auto", "--truth", POSE)
    assert robust.exit_code == 0, robust.stderr
    out = json.loads(robust.stdout)
    assert len(out["outliers"]) == 2
    assert out["truth"]["position_error_m"] < 0.2
    bounded = bearings(text, "-", "--outliers", "2")
    assert bounded.exit_code == 0
    assert json.loads(bounded.stdout)["outliers"] == out["outliers"]


def test_sigma_estimated_when_not_given() -> None:
    text = "landmark,bearing_deg\n" + "".join(
        line.rsplit(",", 1)[0] + "\n" for line in simulate("--sigma", "1deg", "--seed", "2").splitlines()[1:]
    )
    result = bearings(text, "-")
    assert result.exit_code == 0
    out = json.loads(result.stdout)
    assert out["sigma"]["estimated"] is True and out["chi2"]["value"] is None
    given = json.loads(bearings(text, "-", "--sigma", "1deg").stdout)
    assert given["sigma"]["deg"] == pytest.approx(1.0)
    assert given["chi2"]["value"] is not None


def test_too_few_bearings_exit_1() -> None:
    result = bearings("landmark,bearing_deg\nL1,10\nL2,20\n", "-")
    assert result.exit_code == 1
    assert "at least 3" in one_error_line(result)


def test_degenerate_layout_exit_1() -> None:
    # L1, L2, L3 lie along y ≈ 0.1–0.2; from (-5, 0.15) all three line up in one direction.
    text = "landmark,bearing_deg\nL1,0\nL2,0\nL3,0\n"
    result = bearings(text, "-")
    assert result.exit_code == 1
    assert "do not determine the pose" in one_error_line(result)


@pytest.mark.parametrize(
    ("args", "stdin", "words"),
    [
        (["-"], "landmark,bearing_deg\nL1,10\nL99,20\n", "<stdin>: line 3: unknown landmark 'L99'"),
        (["-"], "landmark,angle\nL1,10\n", "<stdin>: line 1: unknown column 'angle'"),
        (["-"], "", "<stdin>: file is empty"),
        (["-", "--method", "nls"], "landmark,bearing_deg\nL1,1\n", "--method: 'nls' is not one of"),
        (["-", "--sigma", "1"], "landmark,bearing_deg\nL1,1\n", "--sigma: '1' needs a unit"),
        (["-", "--sigma", "-1deg"], "landmark,bearing_deg\nL1,1\n", "must be positive"),
        (
            ["-", "--outliers", "some"],
            "landmark,bearing_deg\nL1,1\n",
            "--outliers: 'some' is not a whole number",
        ),
        (["-", "--format", "xml"], "landmark,bearing_deg\nL1,1\n", "--format: 'xml' is not json or text"),
        (["-", "--truth", "1,2"], "landmark,bearing_deg\nL1,1\n", "--truth: '1,2' is not X,Y,THETA"),
        (["-", "--plot", "out.png"], "landmark,bearing_deg\nL1,1\n", "--plot"),
        (["no-such-file.csv"], None, "no-such-file.csv: no such file"),
    ],
)
def test_bad_input_exits_2_with_one_line(args: list[str], stdin: str | None, words: str) -> None:
    result = bearings(stdin, *args)
    assert result.exit_code == 2
    assert words in one_error_line(result)
    assert result.stdout == ""


def test_both_inputs_from_stdin_is_refused() -> None:
    result = runner.invoke(app, ["bearings", "-", "-"], input="")
    assert result.exit_code == 2
    assert "only one of MAP and BEARINGS" in one_error_line(result)


def test_bad_input_leaves_no_output_file(tmp_path: Path) -> None:
    out = tmp_path / "result.json"
    result = bearings("landmark,bearing_deg\nL1,10\nL1,20\n", "-", "-o", str(out))
    assert result.exit_code == 2
    assert "appears twice" in one_error_line(result)
    assert not out.exists()


def test_missing_output_folder_is_refused_before_solving(tmp_path: Path) -> None:
    result = bearings(simulate(), "-", "-o", str(tmp_path / "no" / "out.json"))
    assert result.exit_code == 2
    assert "folder does not exist" in one_error_line(result)
    svg = tmp_path / "p.svg"
    result = bearings(simulate(), "-", "-o", str(svg), "--plot", str(svg))
    assert result.exit_code == 2
    assert "the same file is already taken by --output" in one_error_line(result)
    assert not svg.exists()


def test_output_that_cannot_be_a_file_is_refused_before_solving(tmp_path: Path) -> None:
    result = bearings(simulate(), "-", "-o", str(tmp_path))
    assert result.exit_code == 2
    assert "is a folder, not a file" in one_error_line(result)
    result = bearings(simulate(), "-", "-o", str(tmp_path) + "/")
    assert result.exit_code == 2
    assert "is not a file name" in one_error_line(result)
    assert list(tmp_path.iterdir()) == []


def batch_text() -> str:
    return (ROOT / "datasets" / "landmarks_batch.csv").read_text()


def test_batch_gives_json_lines_and_exits_0_when_some_scans_solve() -> None:
    result = bearings(batch_text(), "-")
    assert result.exit_code == 0
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    assert [r["scan"] for r in lines] == ["s1", "s2", "s3", "s4", "s5", "s6"]
    statuses = {r["scan"]: r["status"] for r in lines}
    assert statuses["s4"] == "inconsistent"  # it holds a wrong bearing
    assert sum(s == "ok" for s in statuses.values()) == 5
    assert "1 of 6 scans not solved" in result.stderr
    robust = [
        json.loads(line) for line in bearings(batch_text(), "-", "--outliers", "auto").stdout.splitlines()
    ]
    assert all(r["status"] == "ok" for r in robust)


def test_batch_exits_1_when_no_scan_solves() -> None:
    text = "scan,landmark,bearing_deg\na,L1,10\na,L2,20\nb,L3,30\n"
    result = bearings(text, "-")
    assert result.exit_code == 1
    assert "no scan could be solved" in one_error_line(result)
    assert len(result.stdout.splitlines()) == 2


def test_batch_to_csv_file_and_text(tmp_path: Path) -> None:
    out = tmp_path / "poses.csv"
    result = bearings(batch_text(), "-", "-o", str(out))
    assert result.exit_code == 0 and result.stdout == ""
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert [r["scan"] for r in rows] == ["s1", "s2", "s3", "s4", "s5", "s6"]
    assert rows[1]["method"] == "total"  # s2 sees three landmarks
    text = bearings(batch_text(), "-", "--format", "text").stdout
    assert len(text.splitlines()) == 7


def test_text_summary_and_plot(tmp_path: Path) -> None:
    svg = tmp_path / "rays.svg"
    text = simulate("--sigma", "0.5deg", "--outliers", "1", "--seed", "8")
    result = bearings(
        text, "-", "--format", "text", "--outliers", "auto", "--plot", str(svg), "--truth", POSE
    )
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith("map landmarks-room: 8 bearings, method shimshoni, status ok")
    assert "truth   position error" in result.stdout
    content = svg.read_text()
    assert content.lstrip().startswith("<?xml") and "<svg" in content
    again = tmp_path / "again.svg"
    bearings(text, "-", "--format", "text", "--outliers", "auto", "--plot", str(again), "--truth", POSE)
    assert again.read_text() == content  # deterministic


def test_shipped_single_scan_dataset() -> None:
    result = runner.invoke(app, ["bearings", MAP, str(ROOT / "datasets" / "landmarks_bearings.csv")])
    assert result.exit_code == 0
    out = json.loads(result.stdout)
    assert math.hypot(out["pose"]["x"] - 3.5, out["pose"]["y"] - 2.5) < 0.1


def test_real_pipe_between_two_processes() -> None:
    exe = shutil.which("localize", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("the localize console script is not installed beside this Python")
    pipeline = (
        f"'{exe}' simulate '{MAP}' --pose {POSE} --bearings --sigma 0.2deg --seed 9 "
        f"| '{exe}' bearings '{MAP}' - --method ml"
    )
    done = subprocess.run(pipeline, shell=True, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["method"] == "ml"
    assert math.hypot(out["pose"]["x"] - 3.5, out["pose"]["y"] - 2.5) < 0.05
