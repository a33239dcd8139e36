"""The text summary says what matters: the truth covered or not, doubtful poses, readings dropped."""

from __future__ import annotations

from tests.support.cli import run
from tests.support.paths import MAPS

OFFICE = str(MAPS / "office.yaml")
FAST = ["--eps", "0.2", "--eps-theta", "10deg", "--format", "text"]


def _scan() -> str:
    res = run(["simulate", OFFICE, "--pose", "2.5,2.0,0.3", "--sensors", "12"])
    assert res.exit_code == 0
    return res.stdout + "nan,0,0,20,nan,,x\n"


def test_text_summary_reports_truth_and_dropped_readings():
    scan = _scan()
    covered = run(["sivia", OFFICE, "-", *FAST, "--truth", "2.5,2.0,0.3"], input=scan)
    assert covered.exit_code == 0
    assert "12 of 13 readings used, 1 dropped: <stdin>: line 14: NaN reading dropped" in covered.stdout
    assert "truth (2.5, 2, 17.19°): covered" in covered.stdout
    assert "38 facets" in covered.stdout and "0 outliers allowed" in covered.stdout
    # A pose far from the scan's: the summary must not be silent about it.
    missed = run(["sivia", OFFICE, "-", *FAST, "--truth", "8,6,0"], input=scan)
    assert "truth (8, 6, 0.00°): NOT COVERED" in missed.stdout


def test_text_summary_marks_hypotheses_whose_pose_is_not_feasible():
    res = run(["sivia", OFFICE, "-", *FAST, "--outliers", "1"], input=_scan())
    lines = res.stdout.splitlines()
    rows = [ln for ln in lines if ln[:3].strip().isdigit()]
    marked = [ln for ln in rows if ln[3] == "*"]
    footnote = [ln for ln in lines if ln.startswith("* pose_feasible: false")]
    assert bool(marked) == bool(footnote)
    json_run = run(
        ["sivia", OFFICE, "-", "--eps", "0.2", "--eps-theta", "10deg", "--outliers", "1"], input=_scan()
    )
    import json

    feasible = [h["pose_feasible"] for h in json.loads(json_run.stdout)["hypotheses"]]
    assert [ln[3] == "*" for ln in rows] == [not f for f in feasible]


def test_singular_forms():
    res = run(["sivia", OFFICE, "-", *FAST, "--outliers", "1"], input="range,angle_deg\n1.0,0\n1.0,90\n")
    assert "1 outlier allowed" in res.stdout and "1 outliers" not in res.stdout
