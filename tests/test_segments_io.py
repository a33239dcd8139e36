"""Segment lists (x1,y1,x2,y2 CSV) as two-sided walls, read wherever a map is read."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from localizer.errors import InputError
from localizer.io.load import load_map
from localizer.io.segments import looks_like_segments_csv, map_from_segments_csv

RADISH = Path(__file__).resolve().parents[2] / "shared" / "data" / "radish"


def test_each_segment_becomes_two_opposite_facets():
    m = map_from_segments_csv("x1,y1,x2,y2\n0,0,2,0\n1,1,1,3\n", "w.csv", "w")
    assert m.name == "w"
    assert m.facets.tolist() == [[0, 0, 2, 0], [2, 0, 0, 0], [1, 1, 1, 3], [1, 3, 1, 1]]
    assert m.facet_labels == ("line 2", "line 2'", "line 3", "line 3'")
    assert m.landmark_ids == ()


def test_extra_columns_any_order_comments_and_blank_lines():
    text = "# extracted walls\nrms_m, y2 ,x2,n_points,X1,y1\n\n0.02,5,4,100,1,2\n# done\n"
    m = map_from_segments_csv(text, "w.csv")
    assert m.facets[0].tolist() == [1, 2, 4, 5]
    assert m.facet_labels[0] == "line 4"  # physical line numbers, blank and comment lines counted


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "w.csv: file is empty"),
        ("# only a comment\n", "w.csv: file is empty"),
        ("x1,y1,x2\n0,0,1\n", "w.csv: line 1: a segment CSV needs columns x1,y1,x2,y2 (missing y2)"),
        ("a,b\n1,2\n", "missing x1, y1, x2, y2"),
        ("x1,y1,x2,y2,x1\n0,0,1,1,0\n", "w.csv: line 1: a column name is repeated"),
        ("x1,y1,x2,y2\n", "w.csv: no segments (only a header)"),
        ("x1,y1,x2,y2\n0,0,1\n", "w.csv: line 2: 3 fields, need at least 4"),
        ("x1,y1,x2,y2\n0,0,1,1\n0,zero,1,1\n", "w.csv: line 3: y1 'zero' is not a number"),
        ("x1,y1,x2,y2\n0,0,inf,1\n", "w.csv: line 2: x2 'inf' is not a finite number"),
        ("x1,y1,x2,y2\n0,0,nan,1\n", "x2 'nan' is not a finite number"),
        ("x1,y1,x2,y2\n\n2,3,2,3\n", "w.csv: line 3: segment has zero length"),
        ("x1,y1,x2,y2\n0,0,1e9,0\n", "w.csv: line 2: x2 '1e9' is too large"),
    ],
)
def test_malformed_csv_names_file_and_line(text, message):
    with pytest.raises(InputError) as info:
        map_from_segments_csv(text, "w.csv")
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_content_sniffing():
    assert looks_like_segments_csv("x1,y1,x2,y2\n")
    assert looks_like_segments_csv("\n# c\n x1 , y1 , x2 , y2 , rms_m\n")
    assert not looks_like_segments_csv("range,angle_deg\n1,0\n")
    assert not looks_like_segments_csv("name: x1\nfacets: [[0, 0, 1, 0]]\n")
    assert not looks_like_segments_csv("")


def test_load_map_dispatches_on_name_and_content(tmp_path):
    (tmp_path / "walls.csv").write_text("x1,y1,x2,y2\n0,0,1,0\n")
    m = load_map(tmp_path / "walls.csv")
    assert m.name == "walls" and len(m.facets) == 2
    # The content decides for another name and for standard input.
    (tmp_path / "walls.txt").write_text("x1,y1,x2,y2\n0,0,1,0\n")
    assert len(load_map(tmp_path / "walls.txt").facets) == 2
    assert load_map("-", stdin_text="x1,y1,x2,y2\n0,0,1,0\n").name == "map"
    # A .csv name is read as segments even with a bad header, and says what is missing.
    (tmp_path / "bad.csv").write_text("facets:\n  - [0, 0, 1, 0]\n")
    with pytest.raises(InputError, match="needs columns x1,y1,x2,y2"):
        load_map(tmp_path / "bad.csv")
    # YAML maps are unaffected.
    (tmp_path / "m.yaml").write_text("facets:\n  - [0, 0, 1, 0]\n")
    assert len(load_map(tmp_path / "m.yaml").facets) == 1


def test_load_map_points_ros_grids_to_the_import(tmp_path):
    (tmp_path / "grid.yaml").write_text("image: g.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match=r"ROS map_server grid .*localize map import"):
        load_map(tmp_path / "grid.yaml")


@pytest.mark.parametrize(
    "name", ["aces_segments.csv", "aces_coarse_segments.csv", "freiburg-101_segments.csv"]
)
def test_real_segment_maps(name):
    path = RADISH / name
    if not path.exists():
        pytest.skip(f"{path} not available (shared data folder absent)")
    m = load_map(path)
    raw = np.loadtxt(path, delimiter=",", skiprows=1)
    assert len(m.facets) == 2 * len(raw)
    np.testing.assert_array_equal(m.facets[0::2], raw[:, :4])
    np.testing.assert_array_equal(m.facets[1::2], raw[:, [2, 3, 0, 1]])
    bounds = m.bounds
    assert bounds == (
        raw[:, [0, 2]].min(),
        raw[:, [0, 2]].max(),
        raw[:, [1, 3]].min(),
        raw[:, [1, 3]].max(),
    )
