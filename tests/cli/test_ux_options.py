"""Option values that used to give a confident wrong answer are refused or explained."""

from __future__ import annotations

from tests.support.cli import run, stderr_lines
from tests.support.paths import MAPS

OFFICE = str(MAPS / "office.yaml")


def test_bare_heading_beyond_a_turn_is_refused_with_the_degree_form():
    # 45 used to be taken as 45 rad (7 turns and 0.98 rad) without a word.
    for flag in ("--pose",):
        res = run(["simulate", OFFICE, flag, "1.5,1.0,45"])
        assert res.exit_code == 2
        (line,) = stderr_lines(res)
        assert flag in line and "45deg" in line


def test_truth_heading_beyond_a_turn_is_refused():
    res = run(["sivia", OFFICE, "-", "--truth", "1.5,1.0,45"], input="range,angle_deg\n1,0\n")
    assert res.exit_code == 2
    assert "--truth" in res.stderr and "45deg" in res.stderr


def test_bare_heading_within_a_turn_is_radians():
    res = run(["simulate", OFFICE, "--pose", "1.5,1.0,3.0", "--sensors", "1"])
    assert res.exit_code == 0, res.stderr


def test_domain_without_heading_unit_suggests_the_documented_form():
    res = run(["sivia", OFFICE, "-", "--domain", "0:6,0:4,0:90"], input="range,angle_deg\n1,0\n")
    assert res.exit_code == 2
    assert "0:90deg" in res.stderr
    assert "0deg:90deg" not in res.stderr


def test_range_error_help_says_a_bare_number_is_metres():
    res = run(["sivia", "--help"])
    assert "5 is 5 m" in " ".join(res.stdout.split())


def test_range_error_accepts_centimetres():
    ok = run(["simulate", OFFICE, "--pose", "1.5,1.0,0", "--sensors", "1", "--range-error", "5cm"])
    assert ok.exit_code == 0, ok.stderr
    assert ok.stdout.splitlines()[1].split(",")[5] == "0.05"


def test_plot_with_another_suffix_is_refused(tmp_path):
    target = tmp_path / "x.png"
    res = run(["sivia", OFFICE, "-", "--plot", str(target)], input="range,angle_deg\n1,0\n")
    assert res.exit_code == 2
    assert "--plot" in res.stderr and ".svg" in res.stderr
    assert not target.exists()


def test_quiet_after_the_subcommand_silences_warnings():
    scan = "range,angle_deg\n1.0,0\n2.0,90\n"
    loud = run(["sivia", OFFICE, "-", "--max-boxes", "50"], input=scan)
    assert "stopped early" in loud.stderr
    for args in (
        ["-q", "sivia", OFFICE, "-"],
        ["sivia", OFFICE, "-", "-q"],
        ["sivia", OFFICE, "-", "--quiet"],
    ):
        res = run([*args, "--max-boxes", "50"], input=scan)
        assert "stopped early" not in res.stderr, args


def test_version():
    res = run(["--version"])
    assert res.exit_code == 0
    assert res.stdout.startswith("localize ")
