"""``--time-limit`` bounds the hypotheses too: what the time did not allow is said, not guessed."""

from __future__ import annotations

import json

import numpy as np
from localize_cli.sivia import _ProgressPrinter

from localizer.io.load import load_map
from localizer.ranges import pipeline
from localizer.ranges.hypotheses import HypothesisProgress
from localizer.ranges.options import SiviaOptions
from tests.support.cli import run, stderr_lines
from tests.support.paths import MAPS

OFFICE = str(MAPS / "office.yaml")
FAST = ["--eps", "0.2", "--eps-theta", "10deg", "--outliers", "2"]


def _scan() -> str:
    res = run(["simulate", OFFICE, "--pose", "2.5,2.0,0.3", "--sensors", "12"])
    assert res.exit_code == 0
    return res.stdout


def test_limit_spent_before_the_hypotheses_cuts_them_all():
    res = run(["sivia", OFFICE, "-", *FAST, "--time-limit", "0.000001"], input=_scan())
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    hyps = doc["hypotheses"]
    assert hyps and all(h["cut"] and h["pose_feasible"] is None for h in hyps)
    assert all(h["matching"] == [] and h["outliers"] is None for h in hyps)
    assert doc["stats"]["hypotheses_cut"] == len(hyps)
    warning = f"hypotheses: {len(hyps)} of {len(hyps)} not refined (time limit)"
    assert any(w.startswith(warning) for w in doc["inputs"]["warnings"])
    assert any(warning in ln for ln in stderr_lines(res))
    # The paving is what the solver reached, still an outer approximation.
    assert not doc["stats"]["complete"] and doc["stats"]["stop_reason"] == "time_limit"


def test_text_summary_marks_cut_hypotheses():
    res = run(["sivia", OFFICE, "-", *FAST, "--time-limit", "0.000001", "--format", "text"], input=_scan())
    lines = res.stdout.splitlines()
    rows = [ln for ln in lines if ln[:3].strip().isdigit()]
    assert rows and all(ln[3] == "?" and ln.split()[-1] == "-" for ln in rows)
    assert any(ln.startswith("? cut (") for ln in lines)
    assert any(ln.startswith("warning: hypotheses: ") for ln in lines)


def test_no_limit_cuts_nothing():
    res = run(["sivia", OFFICE, "-", *FAST], input=_scan())
    doc = json.loads(res.stdout)
    assert doc["hypotheses"] and not any("cut" in h for h in doc["hypotheses"])
    assert "hypotheses_cut" not in doc["stats"]


def test_solver_gets_its_share_of_the_limit(monkeypatch):
    seen = []
    real = pipeline.sivia

    def spy(facets, scan, box, options, *args):
        seen.append(options.time_limit)
        return real(facets, scan, box, options, *args)

    monkeypatch.setattr(pipeline, "sivia", spy)
    from localizer.core.scan import BeamDefaults
    from localizer.io.load import parse_scan

    scan = parse_scan(_scan(), "<stdin>", BeamDefaults())
    r = pipeline.localize_ranges(load_map(OFFICE), scan, None, SiviaOptions(eps=0.2, time_limit=60.0))
    assert 0 < seen[0] <= pipeline.SOLVER_SHARE * 60.0
    assert r.hypotheses_cut == 0 and r.options.time_limit == 60.0
    assert np.isfinite(r.hypotheses[0].pose).all()


def test_progress_line_for_the_hypotheses(capsys):
    printer = _ProgressPrinter(True, every_s=2.0)
    printer(HypothesisProgress(64, 1353, 1.0))  # too early: nothing yet
    printer(HypothesisProgress(128, 1353, 2.5))
    assert capsys.readouterr().err == "localize:    2.5 s  hypotheses: 128 of 1353 refined\n"
