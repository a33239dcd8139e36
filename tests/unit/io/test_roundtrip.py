"""What ``localize`` writes, read back by its own readers (and by plain csv/json): nothing lost.

Property tests over generated pavings, summaries and sensor layouts: box
files (CSV and JSON) give back every bound bit for bit, the status and the
component; summaries parse back to the same numbers; a simulated scan read
back is the scan that was simulated, its bounds still hold and it feeds
``localize sivia`` unchanged.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from localize_cli.app import app
from typer.testing import CliRunner

from localizer.core.bounds import RangeErrorModel
from localizer.core.scan import BeamDefaults
from localizer.io.floattext import BOX_COLUMNS
from localizer.io.jsontext import clean_json, to_json
from localizer.io.load import load_map
from localizer.io.mapfile import map_from_dict
from localizer.io.scanfile import parse_scan_csv, scan_to_csv
from localizer.ranges.options import SiviaOptions
from localizer.ranges.paving import Paving, SolveStats
from localizer.ranges.pipeline import RangeLocalization
from localizer.ranges.report import boxes_csv, boxes_csv_chunks, boxes_json, boxes_json_chunks
from localizer.simulate.ranges import SensorLayout, simulate_scan, true_ranges
from tests.support import paths

MAPS = paths.MAPS
TWO_PI = 2 * math.pi
FLOATS = st.floats(-1e7, 1e7, allow_nan=False, allow_infinity=False)


@st.composite
def pavings(draw: st.DrawFn) -> RangeLocalization:
    """A localization result with arbitrary float boxes, statuses and labels."""
    k = draw(st.integers(0, 40))
    lo = np.array(draw(st.lists(st.tuples(FLOATS, FLOATS, FLOATS), min_size=k, max_size=k)), dtype=float)
    width = np.array(
        draw(st.lists(st.tuples(*[st.floats(0, 1e3, allow_nan=False)] * 3), min_size=k, max_size=k)),
        dtype=float,
    )
    boxes = np.zeros((k, 6))
    if k:
        boxes[:, 0::2], boxes[:, 1::2] = lo, lo + width
    inside = np.array(draw(st.lists(st.booleans(), min_size=k, max_size=k)), dtype=bool)
    labels = np.array(draw(st.lists(st.integers(0, 5), min_size=k, max_size=k)), dtype=np.int64)
    paving = Paving(boxes, inside, np.array([0, 1, 0, 1, 0, TWO_PI]), True, SolveStats())
    return RangeLocalization(paving, [], labels, SiviaOptions(), 0.0)


@settings(max_examples=60, deadline=None)
@given(result=pavings(), rows=st.integers(1, 7))
def test_boxes_csv_round_trip(result: RangeLocalization, rows: int) -> None:
    text = boxes_csv(result)
    assert "".join(boxes_csv_chunks(result, rows)) == text  # chunking changes nothing
    table = list(csv.reader(io.StringIO(text)))
    assert tuple(table[0]) == BOX_COLUMNS
    back = np.array([[float(v) for v in r[:6]] for r in table[1:]]).reshape(-1, 6)
    assert np.array_equal(back, result.paving.boxes)  # shortest repr: bit for bit
    assert [r[6] for r in table[1:]] == ["inside" if v else "boundary" for v in result.paving.inside]
    assert [int(r[7]) for r in table[1:]] == result.labels.tolist()


@settings(max_examples=60, deadline=None)
@given(result=pavings(), rows=st.integers(1, 7))
def test_boxes_json_round_trip(result: RangeLocalization, rows: int) -> None:
    text = boxes_json(result)
    assert "".join(boxes_json_chunks(result, rows)) == text
    doc = json.loads(text)
    assert tuple(doc["columns"]) == BOX_COLUMNS
    back = np.array([r[:6] for r in doc["boxes"]], dtype=float).reshape(-1, 6)
    assert np.array_equal(back, result.paving.boxes)
    assert [r[6] == "inside" for r in doc["boxes"]] == result.paving.inside.tolist()
    assert [r[7] for r in doc["boxes"]] == result.labels.tolist()


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=30,
)


@settings(max_examples=100, deadline=None)
@given(doc=JSON_VALUES)
def test_summary_json_round_trip(doc: object) -> None:
    """``to_json`` writes strict JSON (NaN and infinities as null) that reads back equal."""
    text = to_json(doc)

    def no_constant(name: str) -> None:
        raise AssertionError(f"{name} in strict JSON")

    assert json.loads(text, parse_constant=no_constant) == clean_json(doc)
    assert to_json(json.loads(text)) == text  # a fixed point: writing it again changes nothing


NAMES = st.text(
    st.characters(codec="utf-8", exclude_categories=("Cs", "Cc", "Zs", "Zl", "Zp")), min_size=1, max_size=8
) | st.sampled_from(["#front", "a,b", 'say "hi"', "x\ny", "1.5", "ön°"])


@st.composite
def layouts(draw: st.DrawFn) -> SensorLayout:
    n = draw(st.integers(1, 12))
    mounts = np.array(draw(st.lists(st.tuples(*[st.floats(-0.3, 0.3)] * 2), min_size=n, max_size=n)))
    angles = np.array(draw(st.lists(st.floats(-math.pi, math.pi), min_size=n, max_size=n)))
    widths = np.array(draw(st.lists(st.floats(0.0, math.radians(40)), min_size=n, max_size=n)))
    names = tuple(draw(st.lists(NAMES, min_size=n, max_size=n)))
    return SensorLayout(mounts.reshape(n, 2), angles, widths / 2, names)


ROOM = map_from_dict(
    {"free_space": [[[0, 0], [6, 0], [6, 4], [3, 4.5], [0, 4]]], "walls": [[[2, 1], [2, 2.5]]]}
)


@settings(max_examples=int(os.environ.get("LOCALIZE_FUZZ_EXAMPLES", "80")), deadline=None)
@given(
    layout=layouts(),
    pose=st.tuples(st.floats(0.5, 5.5), st.floats(0.5, 3.5), st.floats(-10, 10)),
    absolute=st.floats(0, 0.2),
    relative=st.floats(0, 0.1),
    max_range=st.floats(0.5, 8),
    seed=st.integers(0, 2**32),
    model=st.sampled_from(["sector", "cone"]),
)
def test_simulated_scan_round_trip(layout, pose, absolute, relative, max_range, seed, model) -> None:
    rng = np.random.default_rng(seed)
    bound = RangeErrorModel(absolute, relative)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 0·inf or inf - inf on the way
        scan, _ = simulate_scan(ROOM.facets, layout, pose, bound, rng, max_range=max_range, model=model)
        back = parse_scan_csv(scan_to_csv(scan), "sim.csv", BeamDefaults())
    assert len(back) == len(scan)
    assert np.array_equal(back.ranges, scan.ranges)
    assert np.array_equal(back.mounts, scan.mounts)
    assert np.allclose(back.angles, scan.angles, rtol=0, atol=1e-9)  # written in degrees, 10 decimals
    assert np.allclose(back.half_widths, scan.half_widths, rtol=0, atol=1e-9)
    assert np.array_equal(np.isnan(back.range_errors), np.isnan(scan.range_errors))
    assert np.array_equal(back.range_errors[scan.has_return], scan.range_errors[scan.has_return])
    assert back.sensors == tuple(name.strip() or f"beam{k}" for k, name in enumerate(layout.names))
    # The readings keep their promise: below the maximum range, within their written bound.
    truth = true_ranges(ROOM.facets, layout, pose, model)
    ret = back.has_return
    assert np.all(back.ranges[ret] < max_range)
    assert np.all(np.abs(back.ranges[ret] - truth[ret]) <= back.range_errors[ret] * (1 + 1e-12) + 1e-12)
    assert np.all(~ret | (truth < max_range))


def test_simulate_then_sivia_through_the_cli(tmp_path: Path) -> None:
    """The CSV that ``simulate`` writes is read by ``sivia`` as it is; the truth is covered."""
    runner = CliRunner()
    room = str(MAPS / "two-corridors.yaml")
    sim = runner.invoke(app, ["simulate", room, "--pose", "1,1.2,20deg", "--seed", "4", "--sensors", "16"])
    assert sim.exit_code == 0, sim.stderr
    boxes = tmp_path / "b.json"
    res = runner.invoke(
        app, ["sivia", room, "-", "--truth", "1,1.2,20deg", "--boxes", str(boxes)], input=sim.stdout
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["truth"]["in_outer_approximation"] is True
    assert doc["inputs"]["beams"] == 16
    table = json.loads(boxes.read_text())["boxes"]
    assert len(table) == doc["stats"]["inside_boxes"] + doc["stats"]["boundary_boxes"]
    assert {r[7] for r in table} == {h["id"] for h in doc["hypotheses"]}
    for h in doc["hypotheses"]:
        assert 0.0 <= h["pose"]["theta"] < TWO_PI
        assert 0.0 <= h["bounds"]["theta"]["from"] < TWO_PI


def test_map_import_round_trip(tmp_path: Path) -> None:
    """``map import`` writes a map YAML that loads back to the same facets (to its 6 decimals)."""
    out = tmp_path / "office.yaml"
    res = CliRunner().invoke(app, ["-q", "map", "import", str(MAPS / "office.yaml"), "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    original, back = load_map(MAPS / "office.yaml"), load_map(out)
    assert back.facets.shape == original.facets.shape
    assert np.allclose(back.facets, original.facets, rtol=0, atol=5e-7)
    assert back.landmark_ids == original.landmark_ids


@pytest.mark.parametrize("name", ["two-corridors", "hall"])
def test_summary_poses_read_back(name: str) -> None:
    runner = CliRunner()
    room = str(MAPS / f"{name}.yaml")
    sim = runner.invoke(app, ["simulate", room, "--pose", "1.5,1.2,2.9", "--seed", "2", "--sensors", "12"])
    res = runner.invoke(app, ["sivia", room, "-", "--no-timings", "--outliers", "1"], input=sim.stdout)
    assert res.exit_code in (0, 1), res.stderr
    doc = json.loads(res.stdout)
    assert to_json(doc) == res.stdout  # what was written is what reads back, to the byte
