"""Landmark classes: the map YAML (reading, validation, writing) and bearing rows naming a class."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from localizer.bearings.constraints import BearingConstraints
from localizer.errors import InputError
from localizer.io.bearinglog import parse_bearing_log
from localizer.io.bearingsfile import parse_bearings
from localizer.io.load import load_map
from localizer.io.mapfile import map_from_dict, map_to_dict
from tests.support.paths import MAPS

LANDMARKS = [
    {"id": "R1", "x": 0, "y": 0, "class": "reflector"},
    {"id": "B1", "x": 1, "y": 0},
    {"id": "R2", "x": 2, "y": 0, "class": "reflector"},
    {"id": "C1", "x": 3, "y": 1, "class": "beacon"},
]


def classed_map():
    return map_from_dict({"name": "m", "landmarks": LANDMARKS})


def test_classes_are_read_and_grouped() -> None:
    m = classed_map()
    assert m.landmark_classes == ("reflector", "", "reflector", "beacon")
    assert m.class_members() == {"reflector": (0, 2), "beacon": (3,)}


def test_a_map_without_classes_has_none() -> None:
    m = map_from_dict({"landmarks": [{"id": "a", "x": 0, "y": 0}]})
    assert m.landmark_classes == () and m.class_members() == {}


def test_the_writer_keeps_the_classes_and_reads_back_the_same() -> None:
    m = classed_map()
    doc = map_to_dict(m)
    assert [lm.get("class") for lm in doc["landmarks"]] == ["reflector", None, "reflector", "beacon"]
    again = map_from_dict(yaml.safe_load(yaml.safe_dump(doc)))
    assert again.landmark_classes == m.landmark_classes
    assert again.landmark_ids == m.landmark_ids


def test_the_shipped_reflector_hall() -> None:
    m = load_map(MAPS / "reflectors.yaml")
    counts = {k: len(v) for k, v in m.class_members().items()}
    assert counts == {"reflector": 6, "beacon": 4}
    assert sum(1 for c in m.landmark_classes if not c) == 2


@pytest.mark.parametrize(
    ("cls", "item", "words"),
    [
        ("", "landmarks[1]", "class is empty"),
        ("   ", "landmarks[1]", "class is empty"),
        (3, "landmarks[1]", "class must be a name (a string), not 3"),
        (None, "landmarks[1]", "class must be a name (a string), not None"),
        (["a"], "landmarks[1]", "class must be a name (a string), not ['a']"),
        ("R1", "landmarks[1]", "class 'R1' is also a landmark id (ambiguous in bearings)"),
    ],
)
def test_bad_classes_are_refused_naming_the_item(cls, item: str, words: str) -> None:
    lms = [dict(lm) for lm in LANDMARKS]
    lms[1]["class"] = cls
    with pytest.raises(InputError) as err:
        map_from_dict({"landmarks": lms}, "m.yaml")
    assert str(err.value) == f"m.yaml: {item}: {words}"
    assert "\n" not in str(err.value)


def test_a_class_named_like_a_later_id_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text("landmarks:\n  - {id: a, x: 0, y: 0, class: b}\n  - {id: b, x: 1, y: 0}\n")
    with pytest.raises(InputError, match=r"m\.yaml: landmarks\[0\]: class 'b' is also a landmark id"):
        load_map(p)


def test_other_unknown_keys_are_still_refused() -> None:
    with pytest.raises(InputError, match=r"landmarks\[0\]: unknown key 'kind'"):
        map_from_dict({"landmarks": [{"id": "a", "x": 0, "y": 0, "kind": "x"}]}, "m.yaml")


# Bearing rows naming a class.


def parse(text: str, **kw):
    m = classed_map()
    return parse_bearings(text, "b.csv", m.landmark_ids, classes=m.class_members(), **kw)


def test_rows_naming_a_class_have_its_landmarks_as_candidates() -> None:
    obs = parse("landmark,bearing_deg\nreflector,10\nB1,20\nreflector,30\nbeacon,40\n")
    assert obs.candidate_sets(0) == [(0, 2), (1,), (0, 2), (3,)]
    # A class of several landmarks has no single index; a class of one is that landmark.
    assert obs.landmark_index.tolist() == [[-1, 1, -1, 3]]
    assert obs.landmark_ids == (("reflector", "B1", "reflector", "beacon"),)
    c = BearingConstraints.build(
        classed_map().landmarks, obs.bearings[0], 0.01, candidate_sets=obs.candidate_sets(0)
    )
    assert c.candidates.tolist() == [
        [True, False, True, False],
        [False, True, False, False],
        [True, False, True, False],
        [False, False, False, True],
    ]


def test_rows_naming_ids_only_have_no_class_table() -> None:
    obs = parse("landmark,bearing_deg\nR1,10\nB1,20\n")
    assert obs.classes is None
    assert obs.candidate_sets(0) == [(0,), (1,)]


def test_json_rows_may_name_a_class_per_scan() -> None:
    text = (
        '{"bearings": [{"landmark": "reflector", "bearing_deg": 1, "scan": "a"},'
        ' {"landmark": "reflector", "bearing_deg": 2, "scan": "b"},'
        ' {"landmark": "R1", "bearing_deg": 3, "scan": "b"}]}'
    )
    obs = parse(text)
    assert obs.scan_ids == ("a", "b")
    assert obs.candidate_sets(0) == [(0, 2)]
    assert obs.candidate_sets(1) == [(0, 2), (0,)]


def test_anonymous_ignores_what_the_row_names() -> None:
    obs = parse("landmark,bearing_deg\nreflector,10\nwhatever,20\n", anonymous=True)
    assert obs.classes is None
    assert obs.landmark_index.tolist() == [[-1, -1]]


@pytest.mark.parametrize(
    ("text", "where", "words"),
    [
        (
            "landmark,bearing_deg\nreflector,10\npole,20\n",
            "line 3",
            "unknown landmark 'pole' (the map has R1, B1, R2, C1; classes reflector, beacon)",
        ),
        # A class of one landmark is that landmark: seen once a scan, by id or by class.
        (
            "landmark,bearing_deg\nbeacon,10\nC1,20\n",
            "line 3",
            "landmark 'C1' appears twice (first at line 2)",
        ),
        (
            "landmark,bearing_deg\nC1,10\nbeacon,20\n",
            "line 3",
            "landmark 'beacon' appears twice (first at line 2)",
        ),
    ],
)
def test_bad_rows_are_refused_in_one_line(text: str, where: str, words: str) -> None:
    m = classed_map()
    with pytest.raises(InputError) as err:
        parse_bearings(text, "b.csv", m.landmark_ids, classes=m.class_members())
    assert str(err.value) == f"b.csv: {where}: {words}"


def test_several_rows_may_name_a_class_of_several() -> None:
    obs = parse("landmark,bearing_deg\nreflector,10\nreflector,20\nreflector,30\n")
    assert len(obs.candidate_sets(0)) == 3


def test_a_bearing_log_reads_class_rows() -> None:
    m = classed_map()
    text = (
        "scan,landmark,bearing_rad,odom_x,odom_y,odom_theta\n"
        "0,reflector,0.5,0,0,0\n0,B1,0.1,0,0,0\n1,reflector,0.4,1,0,0\n"
    )
    log = parse_bearing_log(text, "b.csv", m.landmark_ids, classes=m.class_members())
    assert log.scans.candidate_sets(0) == [(0, 2), (1,)]
    assert log.scans.candidate_sets(1) == [(0, 2)]
    assert np.allclose(log.odometry[1], [1, 0, 0])
