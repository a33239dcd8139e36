"""Bearings files in, results out, and simulated bearings."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from localizer.bearings.report import (
    CSV_COLUMNS,
    records_to_csv,
    records_to_jsonl,
    records_to_text,
    solution_record,
    truth_errors,
)
from localizer.bearings.solve import solve_batch, solve_bearings
from localizer.errors import InputError
from localizer.io.bearingsfile import bearings_to_csv, parse_bearings
from localizer.io.mapfile import map_from_dict
from localizer.simulate.bearings import SimulatedBearings, simulate_bearings

IDS = ["L1", "L2", "L3", "L4"]


def as_csv(sim: SimulatedBearings) -> str:
    return bearings_to_csv(sim.landmark_ids, sim.bearings, sim.sigma)


def room():
    return map_from_dict(
        {
            "name": "room",
            "free_space": [[[0, 0], [10, 0], [10, 6], [0, 6]]],
            "landmarks": [
                {"id": "L1", "x": 0.5, "y": 0.5},
                {"id": "L2", "x": 9.5, "y": 0.5},
                {"id": "L3", "x": 9.5, "y": 5.5},
                {"id": "L4", "x": 0.5, "y": 5.5},
                {"id": 7, "x": 5.0, "y": 5.9},
            ],
        }
    )


# --------------------------------------------------------------------------- parsing


def test_csv_single_scan_in_degrees_and_radians() -> None:
    text = "landmark,bearing_deg,bearing_rad,sigma_deg\nL1,90,,0.5\nL2,,-0.5,\nL3,180,,2\n"
    obs = parse_bearings(text, "b.csv", IDS)
    assert obs.scan_ids is None
    assert obs.landmark_ids == (("L1", "L2", "L3"),)
    np.testing.assert_allclose(obs.bearings[0], [math.pi / 2, -0.5, math.pi])
    np.testing.assert_allclose(obs.sigmas[0], [math.radians(0.5), np.nan, math.radians(2)])
    assert obs.landmark_index.tolist() == [[0, 1, 2]]
    assert obs.where.tolist() == [["line 2", "line 3", "line 4"]]


def test_csv_scans_are_grouped_in_order_of_first_appearance() -> None:
    text = "scan,landmark,bearing_deg\nb,L1,10\na,L2,20\nb,L3,30\nb,L4,40\na,L1,50\n\n"
    obs = parse_bearings(text, "b.csv", IDS)
    assert obs.scan_ids == ("b", "a")
    assert obs.landmark_ids == (("L1", "L3", "L4"), ("L2", "L1"))
    assert obs.mask.tolist() == [[True, True, True], [True, True, False]]
    np.testing.assert_allclose(np.degrees(obs.bearings[1, :2]), [20, 50])


def test_comments_and_blank_lines_are_skipped_and_lines_stay_physical() -> None:
    text = "# bearings by hand\nlandmark,bearing_deg\n# L1 first\nL1,10\n\nL2,20\nL5,30\n"
    with pytest.raises(InputError, match=r"^b\.csv: line 7: unknown landmark 'L5'"):
        parse_bearings(text, "b.csv", IDS)
    obs = parse_bearings(text.rsplit("L5", 1)[0], "b.csv", IDS)
    assert obs.where.tolist() == [["line 4", "line 6"]]


def test_landmark_positions_follow_the_map() -> None:
    m = room()
    obs = parse_bearings("landmark,bearing_deg\n7,0\nL3,10\n", "b.csv", m.landmark_ids)
    np.testing.assert_allclose(obs.landmark_positions(m)[0], [[5.0, 5.9], [9.5, 5.5]])


@pytest.mark.parametrize(
    ("text", "where", "words"),
    [
        ("", None, "file is empty"),
        ("landmark,bearing_deg\n", None, "only a header"),
        ("landmark,bearing,x\nL1,3\n", "line 1", "unknown column 'bearing'"),
        ("bearing_deg\n10\n", "line 1", "column 'landmark' is required"),
        ("landmark,sigma_deg\nL1,1\n", "line 1", "bearing_deg or bearing_rad is required"),
        ("landmark,bearing_deg,bearing_deg\nL1,1,2\n", "line 1", "repeated"),
        ("landmark,bearing_deg\nL1,10\nL2\n", "line 3", "1 fields, header has 2"),
        (
            "landmark,bearing_deg\nL1,10\nL9,10\n",
            "line 3",
            "unknown landmark 'L9' (the map has L1, L2, L3, L4)",
        ),
        ("landmark,bearing_deg\nL1,10\n\nL1,11\n", "line 4", "'L1' appears twice (first at line 2)"),
        ("scan,landmark,bearing_deg\na,L1,1\nb,L1,2\na,L1,3\n", "line 4", "twice of scan 'a'"),
        ("landmark,bearing_deg\nL1,nan\n", "line 2", "not a finite number"),
        ("landmark,bearing_deg\nL1,ten\n", "line 2", "'ten' is not a number"),
        ("landmark,bearing_deg,bearing_rad\nL1,10,0.1\n", "line 2", "exactly one of"),
        ("landmark,bearing_deg,bearing_rad\nL1,,\n", "line 2", "exactly one of"),
        ("landmark,bearing_deg\n,10\n", "line 2", "landmark is empty"),
        ("landmark,bearing_deg,sigma_deg\nL1,10,0\n", "line 2", "sigma must be positive"),
        ("landmark,bearing_deg,sigma_deg\nL1,10,-1\n", "line 2", "sigma must be positive"),
        ("landmark,bearing_deg,sigma_deg,sigma_rad\nL1,10,1,0.1\n", "line 2", "at most one of sigma"),
        ("scan,landmark,bearing_deg\n,L1,10\n", "line 2", "scan id is empty"),
        ("landmark,bearing_deg\nL1,1e9\n", "line 2", "out of range"),
        ('landmark,bearing_deg\n"L1,10\n', None, "fields"),
    ],
)
def test_malformed_csv_names_file_line_and_problem(text: str, where: str | None, words: str) -> None:
    with pytest.raises(InputError) as info:
        parse_bearings(text, "obs.csv", IDS)
    message = str(info.value)
    assert message.startswith("obs.csv: ")
    if where:
        assert f": {where}: " in message
    assert words in message
    assert "\n" not in message


def test_json_bearings() -> None:
    text = json.dumps(
        {
            "bearings": [
                {"landmark": "L2", "bearing_deg": 45, "sigma_rad": 0.01, "scan": 1},
                {"landmark": "L1", "bearing_rad": 0.5, "sigma_rad": 0.02, "scan": 1},
            ]
        }
    )
    obs = parse_bearings(text, "b.json", IDS)
    assert obs.scan_ids == ("1",)
    np.testing.assert_allclose(obs.bearings, [[math.pi / 4, 0.5]])
    np.testing.assert_allclose(obs.sigmas, [[0.01, 0.02]])
    assert obs.where.tolist() == [["bearings[0]", "bearings[1]"]]


@pytest.mark.parametrize(
    ("doc", "where", "words"),
    [
        ("{", "line 1", "invalid JSON"),
        ('{"beams": []}', None, 'expected {"bearings"'),
        ('{"bearings": [], "extra": 1}', None, "unknown key 'extra'"),
        ('{"bearings": []}', "bearings", "non-empty list"),
        ('{"bearings": [3]}', "bearings[0]", "must be an object"),
        (
            '{"bearings": [{"landmark": "L1", "bearing_deg": 1, "angle": 2}]}',
            "bearings[0]",
            "unknown field 'angle'",
        ),
        ('{"bearings": [{"landmark": "L1", "bearing_deg": "10"}]}', "bearings[0]", "must be a number"),
        ('{"bearings": [{"landmark": "L1", "bearing_deg": true}]}', "bearings[0]", "not a number"),
        (
            '{"bearings": [{"landmark": "L1", "bearing_deg": 1, "scan": "a"}, '
            '{"landmark": "L2", "bearing_deg": 2}]}',
            "bearings[1]",
            "scan is missing",
        ),
        ('{"bearings": [{"landmark": null, "bearing_deg": 1}]}', "bearings[0]", "landmark is missing"),
        ('{"bearings": [{"landmark": "L5", "bearing_deg": 1}]}', "bearings[0]", "unknown landmark"),
    ],
)
def test_malformed_json_names_file_item_and_problem(doc: str, where: str | None, words: str) -> None:
    with pytest.raises(InputError) as info:
        parse_bearings(doc, "obs.json", IDS)
    message = str(info.value)
    assert message.startswith("obs.json: ")
    if where:
        assert f": {where}: " in message
    assert words in message


def test_a_map_without_landmarks_is_refused() -> None:
    with pytest.raises(InputError, match="no landmarks"):
        parse_bearings("landmark,bearing_deg\nL1,1\n", "b.csv", [])


def test_default_sigma_fills_gaps_and_partial_sigmas_are_refused() -> None:
    text = "scan,landmark,bearing_deg,sigma_deg\na,L1,1,0.5\na,L2,2,\nb,L1,1,\nb,L3,3,\n"
    obs = parse_bearings(text, "b.csv", IDS)
    filled = obs.with_default_sigma(math.radians(2.0))
    np.testing.assert_allclose(np.degrees(filled.sigmas), [[0.5, 2.0], [2.0, 2.0]])
    with pytest.raises(InputError) as info:
        obs.with_default_sigma(None)
    assert str(info.value).startswith("b.csv: line 3: sigma is missing")
    # A scan that gives no sigma at all is fine: it is estimated.
    only_b = parse_bearings("landmark,bearing_deg,sigma_deg\nL1,1,\nL3,3,\n", "b.csv", IDS)
    assert np.isnan(only_b.with_default_sigma(None).sigmas).all()


# --------------------------------------------------------------------------- simulation


def test_simulated_bearings_round_trip_to_the_pose() -> None:
    m = room()
    pose = (3.0, 2.0, math.radians(35.0))
    text = as_csv(simulate_bearings(m, pose, 0.0, 0, np.random.default_rng(1)))
    assert text.splitlines()[0] == "landmark,bearing_deg,sigma_deg"
    obs = parse_bearings(text, "sim.csv", m.landmark_ids)
    assert obs.landmark_ids == (tuple(m.landmark_ids),)
    assert np.isnan(obs.sigmas).all()  # σ = 0: written empty, estimated on reading
    sol = solve_bearings(obs.landmark_positions(m)[0], obs.bearings[0])
    np.testing.assert_allclose(sol.pose, pose, atol=1e-9)


def test_simulated_noise_outliers_and_field_of_view() -> None:
    m = room()
    pose = (5.0, 3.0, 0.0)
    sigma = math.radians(1.0)
    noisy = parse_bearings(
        as_csv(simulate_bearings(m, pose, sigma, 0, np.random.default_rng(2))), "s", m.landmark_ids
    )
    again = parse_bearings(
        as_csv(simulate_bearings(m, pose, sigma, 0, np.random.default_rng(2))), "s", m.landmark_ids
    )
    np.testing.assert_array_equal(noisy.bearings, again.bearings)
    np.testing.assert_allclose(noisy.sigmas, sigma)
    exact = parse_bearings(
        as_csv(simulate_bearings(m, pose, 0.0, 0, np.random.default_rng(2))), "s", m.landmark_ids
    )
    err = np.abs(np.angle(np.exp(1j * (noisy.bearings - exact.bearings))))
    assert 0 < err.max() < 5 * sigma
    bad = parse_bearings(
        as_csv(simulate_bearings(m, pose, sigma, 2, np.random.default_rng(3))), "s", m.landmark_ids
    )
    off = np.abs(np.angle(np.exp(1j * (bad.bearings - exact.bearings))))[0]
    assert (off >= math.radians(5.0)).sum() == 2
    # Facing east with a 90° field of view: only L2, L3 (at ±31°) are in view.
    narrow = as_csv(simulate_bearings(m, pose, 0.0, 0, np.random.default_rng(0), fov=math.radians(90)))
    assert [row.split(",")[0] for row in narrow.splitlines()[1:]] == ["L2", "L3"]


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"outliers": 9}, "only 5 landmarks in view"),
        ({"sigma": -0.1}, "sigma: must not be negative"),
        ({"fov": 0.0}, "fov: must be positive"),
        ({"pose": (5.0, 3.0, math.pi), "fov": math.radians(2)}, "no landmark in the field of view"),
    ],
)
def test_simulation_refuses_impossible_requests(kwargs: dict, words: str) -> None:
    args = {"pose": (5.0, 3.0, 0.0), "sigma": 0.01, "outliers": 0, "fov": None} | kwargs
    # The library names its parameters; the command line adds the "--".
    with pytest.raises(InputError, match=words):
        as_csv(
            simulate_bearings(
                room(),
                args["pose"],
                args["sigma"],
                args["outliers"],
                np.random.default_rng(0),
                fov=args["fov"],
            )
        )


def test_simulation_needs_landmarks() -> None:
    m = map_from_dict({"facets": [[0, 0, 1, 0]]})
    with pytest.raises(InputError, match="no landmarks"):
        as_csv(simulate_bearings(m, (0.5, 0.5, 0.0), 0.01, 0, np.random.default_rng(0)))


# --------------------------------------------------------------------------- results


def solved_records():
    m = room()
    rng = np.random.default_rng(5)
    poses = [(3.0, 2.0, 0.3), (7.0, 4.0, 4.0)]
    lm, beta = [], []
    for p in poses:
        obs = parse_bearings(as_csv(simulate_bearings(m, p, 0.01, 0, rng)), "s", m.landmark_ids)
        lm.append(obs.landmark_positions(m)[0])
        beta.append(obs.bearings[0])
    batch = solve_batch(np.array(lm), np.array(beta), sigmas=np.full((2, 5), 0.01))
    return [
        solution_record(batch.scan(i), m.landmark_ids, beta[i], f"s{i}", truth=poses[i]) for i in range(2)
    ], poses


def test_records_as_json_lines_and_csv() -> None:
    records, poses = solved_records()
    lines = records_to_jsonl(records).splitlines()
    assert len(lines) == 2
    first = json.loads(lines[0])
    assert first["scan"] == "s0" and first["status"] == "ok"
    assert first["pose"]["x"] == pytest.approx(poses[0][0], abs=0.1)
    assert len(first["covariance"]) == 3 and len(first["residuals"]) == 5
    assert first["conditioning"]["total"] is None  # JSON null, not NaN
    rows = list(csv.DictReader(io.StringIO(records_to_csv(records))))
    assert list(rows[0]) == list(CSV_COLUMNS)
    assert [r["scan"] for r in rows] == ["s0", "s1"]
    assert float(rows[1]["theta"]) == pytest.approx(poses[1][2], abs=0.05)
    assert float(rows[0]["cov_xy"]) == pytest.approx(first["covariance"][0][1])
    text = records_to_text(records, "room")
    assert text.splitlines()[0].split()[:3] == ["scan", "status", "method"]
    assert len(text.splitlines()) == 3


def test_truth_errors_and_nees() -> None:
    lm = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0], [0.0, -5.0]])
    pose = np.array([0.1, -0.2, 0.05])
    d = lm - pose[:2]
    beta = np.arctan2(d[:, 1], d[:, 0]) - pose[2] + np.array([0.01, -0.02, 0.015, 0.0])
    sol = solve_bearings(lm, beta, sigmas=0.01)
    got = truth_errors(sol, pose)
    err = sol.pose - pose
    assert got["position_error_m"] == pytest.approx(math.hypot(err[0], err[1]))
    assert got["heading_error_rad"] == pytest.approx(err[2])
    assert got["nees"] == pytest.approx(err @ np.linalg.inv(sol.covariance) @ err)


def test_single_record_text_lists_every_landmark() -> None:
    records, _ = solved_records()
    record = dict(records[0])
    del record["scan"]
    text = records_to_text([record], "room")
    assert text.startswith("map room: 5 bearings, method shimshoni, status ok")
    assert "truth   position error" in text
    assert sum(line.split()[0] in ("L1", "L2", "L3", "L4", "7") for line in text.splitlines()) == 5
