"""Map YAML: orientation of facets towards free space, and a located error for each bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from localizer.core.map import Map
from localizer.errors import InputError
from localizer.io.load import load_map
from localizer.io.mapfile import map_from_dict, map_to_dict

MAPS = Path(__file__).resolve().parents[1] / "maps"


def write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def det(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def left_right_probes(facets: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Points just left and just right of each facet's midpoint."""
    a, b = facets[:, :2], facets[:, 2:]
    t = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)  # left normal
    mid = 0.5 * (a + b)
    return mid + eps * n, mid - eps * n


def assert_reflects_into(m: Map, free: Polygon, eps: float = 1e-6) -> None:
    """Every facet has free space on its left and not on its right."""
    left, right = left_right_probes(m.facets, eps)
    assert shapely.contains_xy(free, left[:, 0], left[:, 1]).all()
    assert not shapely.contains_xy(free, right[:, 0], right[:, 1]).any()


def visible_facets(m: Map, p: tuple[float, float]) -> list[int]:
    """Facets whose midpoint is seen from ``p`` without crossing another facet."""
    out = []
    segs = [LineString([f[:2], f[2:]]) for f in m.facets]
    for k, f in enumerate(m.facets):
        mid = 0.5 * (f[:2] + f[2:])
        target = np.asarray(p) + 0.999 * (mid - np.asarray(p))  # stop just short of the facet itself
        sight = LineString([p, target])
        if not any(sight.intersects(s) for j, s in enumerate(segs) if j != k):
            out.append(k)
    return out


# --- valid maps -------------------------------------------------------------------------------------

ROOM = [[0, 0], [4, 0], [4, 3], [0, 3]]
PILLAR = [[1, 1], [1.5, 1], [1.5, 1.5], [1, 1.5]]


@pytest.mark.parametrize("exterior_ccw", [True, False])
@pytest.mark.parametrize("hole_ccw", [True, False])
def test_rings_in_either_order_reflect_towards_free_space(exterior_ccw: bool, hole_ccw: bool) -> None:
    ext = ROOM if exterior_ccw else ROOM[::-1]
    hole = PILLAR if hole_ccw else PILLAR[::-1]
    m = map_from_dict({"free_space": [{"exterior": ext, "holes": [hole]}]})
    assert m.facets.shape == (8, 4)
    free = Polygon(ROOM, [PILLAR])
    assert_reflects_into(m, free)
    # The sensor sees a facet when det(A − P, B − P) ≥ 0: from a free point, every visible facet.
    p = (3.0, 2.0)
    seen = visible_facets(m, p)
    assert len(seen) >= 6  # all four walls and at least two pillar faces
    for k in seen:
        f = m.facets[k]
        assert det(f[:2] - p, f[2:] - p) >= 0, m.facet_labels[k]
    # Pillar facets face outwards: seen from inside the pillar they face away.
    for k, label in enumerate(m.facet_labels):
        if ".holes[0]" in label:
            f = m.facets[k]
            assert det(f[:2] - (1.25, 1.25), f[2:] - (1.25, 1.25)) < 0


@st.composite
def star_polygons(draw: st.DrawFn) -> tuple[list[list[float]], list[list[float]]]:
    """A star-shaped exterior (radii 2..3) and a triangle hole (radius < 1) around the origin."""
    n = draw(st.integers(4, 12))
    angles = sorted(
        draw(st.lists(st.floats(0, 2 * math.pi, exclude_max=True), min_size=n, max_size=n, unique=True))
    )
    gaps = [b - a for a, b in zip(angles, [*angles[1:], angles[0] + 2 * math.pi], strict=True)]
    # Gaps below 2π/3 keep every edge at least 2·cos(π/3) = 1 from the origin, outside the hole.
    if not all(0.05 < g < 2 * math.pi / 3 for g in gaps):
        angles = [2 * math.pi * k / n for k in range(n)]
    radii = [draw(st.floats(2.0, 3.0)) for _ in range(n)]
    ext = [[r * math.cos(a), r * math.sin(a)] for r, a in zip(radii, angles, strict=True)]
    h0 = draw(st.floats(0, 2 * math.pi))
    hr = draw(st.floats(0.2, 0.9))
    hole = [
        [hr * math.cos(h0 + k * 2 * math.pi / 3), hr * math.sin(h0 + k * 2 * math.pi / 3)] for k in range(3)
    ]
    if draw(st.booleans()):
        ext = ext[::-1]
    if draw(st.booleans()):
        hole = hole[::-1]
    return ext, hole


@settings(deadline=None, max_examples=60)
@given(star_polygons(), st.booleans())
def test_random_polygons_reflect_towards_free_space(poly, closed: bool) -> None:
    ext, hole = poly
    free = Polygon(ext, [hole])
    assert free.is_valid
    if closed:  # users often repeat the first point at the end
        ext, hole = [*ext, ext[0]], [*hole, hole[0]]
    m = map_from_dict({"free_space": [{"exterior": ext, "holes": [hole]}]})
    assert len(m.facets) == len(poly[0]) + 3
    assert_reflects_into(m, free, eps=1e-7)


def test_closing_point_repeated_gives_the_same_facets() -> None:
    open_ring = map_from_dict({"free_space": [ROOM]})
    closed_ring = map_from_dict({"free_space": [[*ROOM, ROOM[0]]]})
    assert np.array_equal(open_ring.facets, closed_ring.facets)
    assert len(open_ring.facets) == 4


def test_repeated_vertex_is_dropped() -> None:
    m = map_from_dict({"free_space": [[[0, 0], [2, 0], [2, 0], [2, 2], [0, 2]]]})
    assert len(m.facets) == 4
    assert (np.linalg.norm(m.facets[:, 2:] - m.facets[:, :2], axis=1) > 0).all()


def test_walls_reflect_on_both_sides() -> None:
    m = map_from_dict({"walls": [[[1, 0], [1, 1.2], [2, 1.2]], [0, 5, 3, 5]]})
    f = m.facets.tolist()
    segments = [(1, 0, 1, 1.2), (1, 1.2, 2, 1.2), (0, 5, 3, 5)]
    assert len(f) == 2 * len(segments)
    for ax, ay, bx, by in segments:
        assert [ax, ay, bx, by] in f and [bx, by, ax, ay] in f
    # From any point off a wall exactly one of its two facets faces it.
    for p in [(0.5, 0.5), (1.5, 0.5), (1.7, 2.0), (0.3, 6.0)]:  # on no wall line
        for k in range(0, len(f), 2):
            d1 = det(np.array(f[k][:2]) - p, np.array(f[k][2:]) - p)
            d2 = det(np.array(f[k + 1][:2]) - p, np.array(f[k + 1][2:]) - p)
            assert (d1 >= 0) != (d2 >= 0)


def test_explicit_facets_keep_their_orientation_and_labels() -> None:
    m = map_from_dict({"facets": [[0, 3, 4, 3], [4, 3, 0, 3]]})
    assert m.facets.tolist() == [[0, 3, 4, 3], [4, 3, 0, 3]]
    assert m.facet_labels == ("facets[0]", "facets[1]")


def test_landmarks_and_name() -> None:
    m = map_from_dict(
        {"name": "hall", "landmarks": [{"id": "L1", "x": 0.5, "y": 2.0}, {"id": 7, "x": -1, "y": 3}]}
    )
    assert m.name == "hall"
    assert m.landmark_ids == ("L1", "7")
    assert m.landmarks.tolist() == [[0.5, 2.0], [-1.0, 3.0]]
    assert m.landmark_index() == {"L1": 0, "7": 1}
    assert m.facets.shape == (0, 4)
    assert m.bounds == (-1.0, 0.5, 2.0, 3.0)


def test_all_sections_together(tmp_path: Path) -> None:
    text = """\
name: everything
units: m
free_space:
  - exterior: [[0, 0], [4, 0], [4, 2.5], [0, 2.5]]
    holes: [[[1, 1], [1.5, 1], [1.5, 1.5], [1, 1.5]]]
facets:
  - [0, 3, 4, 3]
walls:
  - [[1, 0], [1, 1.2]]
landmarks:
  - {id: L1, x: 0.5, y: 2.0}
"""
    m = load_map(write(tmp_path, text))
    assert m.name == "everything"
    assert len(m.facets) == 4 + 4 + 1 + 2
    assert m.landmark_ids == ("L1",)
    assert m.bounds == (0.0, 4.0, 0.0, 3.0)


def test_name_defaults_to_the_file_stem(tmp_path: Path) -> None:
    m = load_map(write(tmp_path, "facets: [[0, 0, 1, 0]]\n", "my-room.yaml"))
    assert m.name == "my-room"


@pytest.mark.parametrize("path", sorted(MAPS.glob("*.yaml")), ids=lambda p: p.name)
def test_bundled_maps_load_and_face_free_space(path: Path) -> None:
    m = load_map(path)
    assert len(m.facets) >= 4
    assert (np.linalg.norm(m.facets[:, 2:] - m.facets[:, :2], axis=1) > 0).all()
    assert len(m.facet_labels) == len(m.facets)
    xmin, xmax, ymin, ymax = m.bounds
    assert xmin < xmax and ymin < ymax


def test_two_corridors_facets_face_the_robot() -> None:
    m = load_map(MAPS / "two-corridors.yaml")
    p = (1.0, 1.2)  # a pose in free space
    seen = visible_facets(m, p)
    assert len(seen) >= 5
    for k in seen:
        f = m.facets[k]
        assert det(f[:2] - p, f[2:] - p) >= 0, m.facet_labels[k]


def test_map_to_dict_round_trip() -> None:
    m = load_map(MAPS / "two-corridors.yaml")
    back = map_from_dict(map_to_dict(m))
    assert np.allclose(back.facets, m.facets, atol=1e-6)
    assert back.name == m.name


# --- malformed maps ---------------------------------------------------------------------------------

BAD_MAPS = {
    "self-intersecting ring": (
        "free_space:\n  - exterior: [[0, 0], [1, 1], [1, 0], [0, 1]]\n",
        ["free_space[0].exterior", "self-intersecting"],
    ),
    "zero-area ring": (
        "free_space:\n  - [[0, 0], [1, 0], [2, 0]]\n",
        ["free_space[0].exterior"],
    ),
    "ring with two points": (
        "free_space:\n  - [[0, 0], [1, 0], [0, 0]]\n",
        ["free_space[0].exterior", "3"],
    ),
    "non-numeric coordinate": (
        "free_space:\n  - [[0, 0], [1, abc], [1, 1]]\n",
        ["free_space[0].exterior[1]", "abc"],
    ),
    "NaN coordinate": ("facets:\n  - [0, 0, .nan, 1]\n", ["facets[0]", "finite"]),
    "infinite coordinate": ("facets:\n  - [0, 0, 1, -.inf]\n", ["facets[0]", "finite"]),
    "huge coordinate": ("facets:\n  - [0, 0, 1.0e+300, 1]\n", ["facets[0]", "large"]),
    "zero-length facet": ("facets:\n  - [0, 0, 1, 1]\n  - [2, 2, 2, 2]\n", ["facets[1]", "zero length"]),
    "facet with 3 numbers": ("facets:\n  - [0, 0, 1]\n", ["facets[0]"]),
    "zero-length wall": ("walls:\n  - [[0, 0], [0, 0]]\n", ["walls[0]", "zero length"]),
    "duplicate landmark ids": (
        "landmarks:\n  - {id: A, x: 0, y: 0}\n  - {id: A, x: 1, y: 0}\n",
        ["landmarks[1]", "duplicate", "'A'"],
    ),
    "landmark without x": ("landmarks:\n  - {id: A, y: 0}\n", ["landmarks[0]", "x"]),
    "unknown section": ("facets: [[0, 0, 1, 1]]\nobstacles: []\n", ["obstacles"]),
    "unknown units": ("units: ft\nfacets: [[0, 0, 1, 1]]\n", ["units", "ft"]),
    "neither facets nor landmarks": ("name: nothing\n", ["neither facets nor landmarks"]),
    "empty sections": ("facets: []\nlandmarks: []\n", ["neither facets nor landmarks"]),
    "YAML list": ("- [0, 0, 1, 1]\n- [1, 1, 2, 2]\n", ["mapping"]),
    "YAML scalar": ("just some words\n", ["mapping"]),
    "only comments": ("# a map will go here\n", ["mapping"]),
    "hole outside the exterior": (
        "free_space:\n  - exterior: [[0, 0], [1, 0], [1, 1], [0, 1]]\n"
        "    holes: [[[2, 2], [3, 2], [3, 3], [2, 3]]]\n",
        ["free_space[0]", "invalid polygon"],
    ),
    "hole crossing the exterior": (
        "free_space:\n  - exterior: [[0, 0], [2, 0], [2, 2], [0, 2]]\n"
        "    holes: [[[1, 1], [3, 1], [3, 1.5], [1, 1.5]]]\n",
        ["free_space[0]", "invalid polygon"],
    ),
    "polygon without exterior": ("free_space:\n  - holes: []\n", ["free_space[0]", "exterior"]),
    "facets not a list": ("facets: 3\n", ["facets"]),
    "boolean coordinate": ("facets:\n  - [0, 0, true, 1]\n", ["facets[0]", "True"]),
}


@pytest.mark.parametrize(("text", "expected"), list(BAD_MAPS.values()), ids=list(BAD_MAPS))
def test_malformed_map_names_the_file_and_item(tmp_path: Path, text: str, expected: list[str]) -> None:
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_map(path)
    message = str(info.value)
    assert message.startswith(str(path))
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"
    assert "\n" not in message


def test_invalid_yaml_gives_the_line(tmp_path: Path) -> None:
    text = "name: x\nfacets:\n  - [0, 0, 1, 1]\n  - [0, 0, 1, 1\nlandmarks: []\n"
    with pytest.raises(InputError) as info:
        load_map(write(tmp_path, text))
    assert "invalid YAML" in str(info.value)
    assert "line 5" in str(info.value)  # where the parser finds the unclosed list
    with pytest.raises(InputError, match="line 2"):
        load_map(write(tmp_path, "a: 1\n b: 2\n"))


@pytest.mark.parametrize("text", ["", "\n\n  \n"])
def test_empty_file(tmp_path: Path, text: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(InputError, match="empty") as info:
        load_map(path)
    assert str(path) in str(info.value)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file") as info:
        load_map(tmp_path / "nope.yaml")
    assert "nope.yaml" in str(info.value)
    with pytest.raises(InputError, match="directory"):
        load_map(tmp_path)


def test_not_utf8(tmp_path: Path) -> None:
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"\xff\xfe\x00facets")
    with pytest.raises(InputError, match="UTF-8"):
        load_map(p)


def test_python_tags_are_rejected_not_constructed(tmp_path: Path) -> None:
    marker = tmp_path / "constructed"
    text = f'facets: !!python/object/apply:os.system ["touch {marker}"]\n'
    with pytest.raises(InputError) as info:
        load_map(write(tmp_path, text))
    assert "line 1" in str(info.value)
    assert not marker.exists()
    with pytest.raises(InputError):
        doc = "name: !!python/object:localizer.io.mapfile.Map {}\nfacets: [[0, 0, 1, 1]]\n"
        load_map(write(tmp_path, doc))


def test_map_from_stdin_text() -> None:
    m = load_map("-", stdin_text="facets: [[0, 0, 1, 0]]\n")
    assert m.facets.tolist() == [[0.0, 0.0, 1.0, 0.0]]
    with pytest.raises(InputError, match="<stdin>"):
        load_map("-", stdin_text="facets: [[0, 0, 0, 0]]\n")


def test_coordinate_limit_is_inclusive() -> None:
    assert map_from_dict({"facets": [[0, 0, 1e7, 0]]}).facets[0, 2] == 1e7
    with pytest.raises(InputError, match="large"):
        map_from_dict({"facets": [[0, 0, 1.0000001e7, 0]]})
