"""ROS map_server grids to facets: geometry, orientation, frames, formats, bad input."""

from __future__ import annotations

import csv
import gzip
import math
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely import affinity

from localizer.errors import InputError
from localizer.geometry.gridtrace import grid_to_facets
from localizer.geometry.raycast import cast_rays
from localizer.io.load import load_map_report
from localizer.io.rosgrid import import_ros_map, read_pnm
from localizer.plot.map import facet_normal_ticks
from tests.support import paths

RADISH = paths.RADISH
RES = 0.05
OCC, FREE, UNKNOWN = 0, 254, 205
HALF_DIAGONAL = math.sqrt(0.125) * RES  # a grid corner to a cut corner of the trace
H, W = 38, 50


def room_grid() -> np.ndarray:
    """A room with 2-cell walls and a 4x4 pillar, unknown outside (image rows, top first).

    In the grid frame (metres / RES, y up): walls' outside x 3..47, y 2..36; the
    free inside x 5..45, y 4..34; the pillar x 20..24, y 20..24.
    """
    g = np.full((H, W), UNKNOWN, dtype=np.uint8)
    g[2:36, 3:47] = OCC
    g[4:34, 5:45] = FREE
    g[14:18, 20:24] = OCC
    return g


def room_boundary() -> shapely.Geometry:
    """The true boundary between occupied and other cells of :func:`room_grid`, grid frame."""
    rects = [(3, 2, 47, 36), (5, 4, 45, 34), (20, 20, 24, 24)]
    return shapely.union_all([shapely.box(*(c * RES for c in r)).boundary for r in rects])


def to_world(geom: shapely.Geometry, origin: tuple[float, float, float]) -> shapely.Geometry:
    ox, oy, yaw = origin
    rotated = affinity.rotate(geom, yaw, origin=(0, 0), use_radians=True)
    return affinity.translate(rotated, ox, oy)


def write_pgm(path: Path, pixels: np.ndarray, maxval: int = 255, ascii_: bool = False) -> None:
    h, w = pixels.shape
    if ascii_:
        rows = "\n".join(" ".join(str(int(v)) for v in row) for row in pixels)
        path.write_text(f"P2\n# written by a test\n{w} {h}\n{maxval}\n{rows}\n")
        return
    dtype = ">u2" if maxval > 255 else "u1"
    path.write_bytes(f"P5\n# a comment\n{w} {h}\n{maxval}\n".encode() + pixels.astype(dtype).tobytes())


def write_map(
    folder: Path,
    pixels: np.ndarray,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    image: str = "room.pgm",
    extra: str = "",
    **pgm: object,
) -> Path:
    if image.endswith(".pgm"):
        write_pgm(folder / image, pixels, **pgm)  # type: ignore[arg-type]
    yaml_path = folder / "room.yaml"
    yaml_path.write_text(
        f"image: {image}\nresolution: {RES}\norigin: [{origin[0]}, {origin[1]}, {origin[2]}]\n"
        f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    )
    return yaml_path


def sample_facets(facets: np.ndarray, k: int = 5) -> np.ndarray:
    t = np.linspace(0, 1, k)[None, :, None]
    return (facets[:, None, :2] * (1 - t) + facets[:, None, 2:] * t).reshape(-1, 2)


def cell_is_occupied(points: np.ndarray, grid: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    """Whether each world point falls in an occupied cell of ``grid`` (image rows)."""
    ox, oy, yaw = origin
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - ox, points[:, 1] - oy
    gx, gy = c * dx + s * dy, -s * dx + c * dy
    col = np.floor(gx / RES).astype(int)
    row = grid.shape[0] - 1 - np.floor(gy / RES).astype(int)
    inside = (row >= 0) & (row < grid.shape[0]) & (col >= 0) & (col < grid.shape[1])
    occ = np.zeros(len(points), dtype=bool)
    occ[inside] = grid[row[inside], col[inside]] == OCC
    return occ


# --- geometry and orientation ---------------------------------------------------------------


@pytest.mark.parametrize("tolerance", [0.0, RES])
@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (1.5, -2.0, math.radians(30))])
def test_room_facets_lie_on_the_true_boundary(tmp_path, tolerance, origin):
    m, report = import_ros_map(str(write_map(tmp_path, room_grid(), origin)), tolerance)
    truth = to_world(room_boundary(), origin)
    bound = tolerance + 1e-9
    # Every facet lies near the true boundary...
    assert shapely.distance(shapely.points(sample_facets(m.facets)), truth).max() <= bound
    # ... and every part of the true boundary is near a facet.
    along = shapely.line_interpolate_point(truth, np.linspace(0, 1, 2000), normalized=True)
    facets = shapely.union_all(shapely.linestrings(m.facets.reshape(-1, 2, 2)))
    assert shapely.distance(along, facets).max() <= bound
    assert report.max_error <= bound
    # Rectangles of cells come out as rectangles, on the cell edges.
    assert len(m.facets) == 12 and report.max_error == 0.0


@pytest.mark.parametrize("tolerance", [0.0, RES])
@pytest.mark.parametrize("origin", [(0.0, 0.0, 0.0), (-3.0, 4.0, math.radians(-100))])
def test_facets_reflect_towards_the_non_occupied_side(tmp_path, tolerance, origin):
    grid = room_grid()
    m, _ = import_ros_map(str(write_map(tmp_path, grid, origin)), tolerance)
    left = facet_normal_ticks(m.facets, 0.6 * RES)[:, 1]
    right = facet_normal_ticks(m.facets, -0.6 * RES)[:, 1]
    assert not cell_is_occupied(left, grid, origin).any()
    assert cell_is_occupied(right, grid, origin).all()


def test_rotated_origin_is_the_rigid_motion_of_the_unrotated_map(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    plain, _ = import_ros_map(str(write_map(tmp_path / "a", room_grid())))
    yaw = math.radians(73)
    turned, _ = import_ros_map(str(write_map(tmp_path / "b", room_grid(), (10.0, -5.0, yaw))))
    c, s = math.cos(yaw), math.sin(yaw)
    pts = plain.facets.reshape(-1, 2)
    expected = np.stack([10 + c * pts[:, 0] - s * pts[:, 1], -5 + s * pts[:, 0] + c * pts[:, 1]], axis=1)
    np.testing.assert_allclose(turned.facets, expected.reshape(-1, 4), atol=1e-9)


def test_image_row_zero_is_the_top_of_the_map(tmp_path):
    grid = np.full((10, 20), FREE, dtype=np.uint8)
    grid[0:3, 0:2] = OCC  # top-left corner of the image
    m, _ = import_ros_map(str(write_map(tmp_path, grid, (100.0, 200.0, 0.0))), 0.0)
    xmin, xmax, ymin, ymax = m.bounds
    assert (xmin, xmax) == pytest.approx((100.0, 100.0 + 2 * RES))
    assert (ymin, ymax) == pytest.approx((200.0 + 7 * RES, 200.0 + 10 * RES))


def test_report_counts_cells_edges_and_facets(tmp_path):
    grid = room_grid()
    m, report = import_ros_map(str(write_map(tmp_path, grid)), 0.0)
    assert report.facets == len(m.facets) == 12  # three rectangles, on the cell edges
    assert report.regions == 2  # the walls (with the room as a hole) and the pillar
    assert (report.width, report.height) == (W, H)
    assert report.occupied_cells == int((grid == OCC).sum())
    assert report.free_cells == int((grid == FREE).sum())
    assert report.unknown_cells == int((grid == UNKNOWN).sum())
    # Perimeters in cell edges: walls outside 2*(44+34), inside 2*(40+30), pillar 4*4.
    assert report.boundary_edges == 156 + 140 + 16
    assert report.max_error == report.rms_error == 0.0
    assert report.tolerance == 0.0


def test_default_tolerance_keeps_a_pillar_and_walls_axis_aligned(tmp_path):
    grid = np.full((80, 90), FREE, dtype=np.uint8)
    grid[10:16, 20:26] = OCC  # a 6 x 6 cell pillar
    grid[40:42, 2:72] = OCC  # a 3.5 m wall, two cells thick
    grid[50:56, 60:62] = OCC
    grid[56, 62] = OCC  # a cell touching the last one at a corner only
    m, report = import_ros_map(str(write_map(tmp_path, grid)))
    assert report.tolerance == RES
    dx, dy = m.facets[:, 2] - m.facets[:, 0], m.facets[:, 3] - m.facets[:, 1]
    straight = (dx == 0) | (dy == 0)
    # Every facet of the pillar and the wall lies along an axis; only the corner join is diagonal.
    assert straight.sum() >= 8 and (~straight).sum() <= 4
    pillar = shapely.box(20 * RES, (80 - 16) * RES, 26 * RES, (80 - 10) * RES).boundary
    ends = shapely.points(m.facets.reshape(-1, 2))
    on_pillar = shapely.distance(ends, pillar) <= 1e-9
    assert on_pillar.sum() == 8  # four facets, both ends on the pillar's cell edges
    assert report.max_error <= RES + 1e-9


def test_default_tolerance_is_one_cell(tmp_path):
    _, report = import_ros_map(str(write_map(tmp_path, room_grid())))
    assert report.tolerance == RES


def test_simplification_removes_staircase_vertices(tmp_path):
    grid = np.full((60, 60), FREE, dtype=np.uint8)
    rows, cols = np.mgrid[0:60, 0:60]
    grid[(rows - 30) ** 2 + (cols - 30) ** 2 <= 20**2] = OCC  # a round pillar
    fine, r0 = import_ros_map(str(write_map(tmp_path, grid)), 0.0)
    coarse, r1 = import_ros_map(str(write_map(tmp_path, grid)), 2 * RES)
    assert len(coarse.facets) < len(fine.facets) / 2
    assert r0.max_error <= HALF_DIAGONAL + 1e-9
    assert r1.max_error <= 2 * RES + HALF_DIAGONAL + 1e-9
    assert r1.rms_error > r0.rms_error


SLIVER = """
...#...
...#...
..##...
...#...
..#....
...#...
..##...
...#...
..##...
..#....
..#....
..##...
..##...
..##...
...#...
.......
..#....
..#....
...#...
"""


def test_thin_wiggly_wall_stays_within_tolerance(tmp_path):
    """A sliver thinner than the tolerance must not come out as a far-off triangle."""
    rows = SLIVER.split()
    grid = np.array([[OCC if ch == "#" else FREE for ch in row] for row in rows], dtype=np.uint8)
    m, report = import_ros_map(str(write_map(tmp_path, grid)), RES)
    h = grid.shape[0]
    cells = [
        shapely.box(c * RES, (h - 1 - r) * RES, (c + 1) * RES, (h - r) * RES)
        for r, c in zip(*np.nonzero(grid == OCC), strict=True)
    ]
    boundary = shapely.union_all(cells).boundary
    samples = shapely.line_interpolate_point(boundary, np.linspace(0, 1, 1000), normalized=True)
    facets = shapely.union_all(shapely.linestrings(m.facets.reshape(-1, 2, 2)))
    bound = RES + HALF_DIAGONAL + 1e-9
    assert shapely.distance(samples, facets).max() <= bound
    assert report.max_error <= bound


def test_cells_touching_at_a_corner_form_a_closed_wall(tmp_path):
    grid = np.full((30, 30), FREE, dtype=np.uint8)
    k = np.arange(5, 25)
    grid[k, k] = OCC  # a diagonal staircase, cells touching only at corners
    m, report = import_ros_map(str(write_map(tmp_path, grid)), 0.0)
    assert report.regions == 1
    # The cell centres lie on x + y = 30 * RES. Rays cross that line at right angles,
    # from 0.4 / sqrt(2) = 0.28 m on its free side, at 300 places along it.
    t = np.linspace(7, 23, 300) * RES
    origins = np.stack([t - 0.2, 30 * RES - t - 0.2], axis=1)
    dist, _ = cast_rays(m.facets, origins, np.full(len(t), math.pi / 4))
    assert np.isfinite(dist).all()
    assert dist.max() < 0.3


def test_min_cells_drops_specks_but_keeps_joined_cells(tmp_path):
    grid = room_grid()
    specks = [(8, 10), (25, 30), (30, 40)]
    for r, c in specks:
        grid[r, c] = OCC
    grid[10, 35] = grid[11, 36] = OCC  # two cells joined at a corner: one region of 2
    _, with_specks = import_ros_map(str(write_map(tmp_path, grid)), 0.0)
    m, report = import_ros_map(str(write_map(tmp_path, grid)), 0.0, min_cells=2)
    assert with_specks.regions == 2 + len(specks) + 1
    assert (report.regions, report.regions_dropped, report.cells_dropped) == (3, len(specks), len(specks))
    # Each speck is gone from the map and from the error samples.
    for r, c in specks:
        centre = shapely.Point((c + 0.5) * RES, (H - 1 - r + 0.5) * RES)
        facets = shapely.linestrings(m.facets.reshape(-1, 2, 2))
        assert shapely.distance(centre, facets).min() > RES
    assert report.boundary_edges == with_specks.boundary_edges - 4 * len(specks)
    with pytest.raises(InputError, match="fewer than 1000 cells"):
        import_ros_map(str(write_map(tmp_path, grid)), 0.0, min_cells=1000)


def test_inset_moves_every_facet_into_the_occupied_side(tmp_path):
    path = str(write_map(tmp_path, room_grid()))
    plain, _ = import_ros_map(path, 0.0)
    inset, report = import_ros_map(path, 0.0, inset=RES / 2)
    assert report.inset == RES / 2 and len(inset.facets) == len(plain.facets)
    a, b = plain.facets[:, :2], plain.facets[:, 2:]
    d = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    right = np.stack([d[:, 1], -d[:, 0]], axis=1)
    for end in (inset.facets[:, :2], inset.facets[:, 2:]):
        offset = np.sum((end - a) * right, axis=1)  # signed distance to the original line
        np.testing.assert_allclose(offset, RES / 2, atol=1e-12)
    # The pillar's facets now run through the centres of its boundary cells.
    pillar = shapely.box(20.5 * RES, 20.5 * RES, 23.5 * RES, 23.5 * RES).boundary
    near_pillar = np.linalg.norm((inset.facets[:, :2] - 22 * RES), axis=1) < 3 * RES
    pts = shapely.points(sample_facets(inset.facets[near_pillar]))
    assert shapely.distance(pts, pillar).max() <= HALF_DIAGONAL + 1e-9


# --- image formats and occupancy rules ------------------------------------------------------


def _facets(path: Path) -> np.ndarray:
    return import_ros_map(str(path), 0.0)[0].facets


def test_ascii_16bit_and_png_images_match_the_binary_pgm(tmp_path):
    grid = room_grid()
    reference = _facets(write_map(tmp_path, grid))
    np.testing.assert_array_equal(_facets(write_map(tmp_path, grid, ascii_=True)), reference)
    wide = grid.astype(np.uint32) * 257  # 0..255 -> 0..65535, same occupancy
    np.testing.assert_array_equal(_facets(write_map(tmp_path, wide, maxval=65535)), reference)
    from PIL import Image

    Image.fromarray(grid, mode="L").save(tmp_path / "room.png")
    np.testing.assert_array_equal(_facets(write_map(tmp_path, grid, image="room.png")), reference)
    rgb = np.repeat(grid[:, :, None], 3, axis=2)
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "rgb.png")
    np.testing.assert_array_equal(_facets(write_map(tmp_path, grid, image="rgb.png")), reference)


def test_negate_and_raw_mode_give_the_same_walls(tmp_path):
    grid = room_grid()
    reference = _facets(write_map(tmp_path, grid))
    negated = write_map(tmp_path, 255 - grid)
    negated.write_text(negated.read_text().replace("negate: 0", "negate: 1"))
    np.testing.assert_array_equal(_facets(negated), reference)
    raw = np.where(grid == OCC, 100, np.where(grid == FREE, 0, 255)).astype(np.uint8)
    np.testing.assert_array_equal(_facets(write_map(tmp_path, raw, extra="mode: raw\n")), reference)
    np.testing.assert_array_equal(_facets(write_map(tmp_path, grid, extra="mode: scale\n")), reference)


def test_occupied_threshold_decides_grey_cells(tmp_path):
    grid = np.full((10, 10), FREE, dtype=np.uint8)
    grid[4:6, 4:6] = 128  # p = 0.498
    path = write_map(tmp_path, grid)
    with pytest.raises(InputError, match="no occupied cells"):
        import_ros_map(str(path))
    path.write_text(path.read_text().replace("occupied_thresh: 0.65", "occupied_thresh: 0.4"))
    _, report = import_ros_map(str(path))
    assert report.occupied_cells == 4


def test_read_pnm_header_comments_and_16_bit():
    data = b"P5 # magic\n# size next\n2 1\n# max\n65535\n" + np.array([1, 65535], ">u2").tobytes()
    px, maxval = read_pnm(data, "t.pgm")
    assert maxval == 65535 and px.tolist() == [[1.0, 65535.0]]


def test_grid_to_facets_rejects_an_empty_grid():
    with pytest.raises(InputError, match="no occupied cells"):
        grid_to_facets(np.zeros((4, 4), dtype=bool), RES, 0.0)


# --- malformed input ------------------------------------------------------------------------

GOOD_KEYS = {
    "image": "room.pgm",
    "resolution": "0.05",
    "origin": "[0, 0, 0]",
    "negate": "0",
    "occupied_thresh": "0.65",
    "free_thresh": "0.196",
}


def _yaml_with(tmp_path: Path, **changes: str | None) -> Path:
    write_pgm(tmp_path / "room.pgm", room_grid())
    keys = {**GOOD_KEYS, **changes}
    text = "".join(f"{k}: {v}\n" for k, v in keys.items() if v is not None)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"image": None}, "key 'image' is missing"),
        ({"resolution": None}, "key 'resolution' is missing"),
        ({"origin": None}, "key 'origin' is missing"),
        ({"occupied_thresh": None}, "key 'occupied_thresh' is missing"),
        ({"free_thresh": None}, "key 'free_thresh' is missing"),
        ({"free_thresh": "0.9"}, "free_thresh: 0.9 is above occupied_thresh"),
        ({"occupied_thresh": "1.5"}, r"occupied_thresh: 1.5 is not in \[0, 1\]"),
        ({"free_thresh": "low"}, "free_thresh: 'low' is not a finite number"),
        ({"resolution": "-0.05"}, "resolution: -0.05 must be positive"),
        ({"resolution": ".nan"}, "resolution: nan is not a finite number"),
        ({"origin": "[0, 0]"}, r"origin: must be \[x, y, yaw\]"),
        ({"origin": "[0, a, 0]"}, "origin: 'a' is not a finite number"),
        ({"negate": "2"}, "negate: 2 is not 0 or 1"),
        ({"mode": "fancy"}, "mode: 'fancy' is not one of trinary, scale, raw"),
        ({"image": "missing.pgm"}, "image: image file '.*missing.pgm' not found"),
        ({"image": "[a, b]"}, "image: must be the image file name"),
    ],
)
def test_bad_yaml_is_rejected_naming_file_and_key(tmp_path, changes, message):
    path = _yaml_with(tmp_path, **changes)
    with pytest.raises(InputError, match=message) as info:
        import_ros_map(str(path))
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"P5\n4 4\n255\n\x00\x00\x00", "image data truncated: 3 of 16 bytes"),
        (b"P5\n4 4\n", "malformed or truncated header: no maxval"),
        (b"P5\n4 x\n255\n", "malformed or truncated header: no height"),
        (b"P2\n2 2\n255\n0 1 2\n", "image data truncated: 3 of 4 values"),
        (b"P2\n2 1\n255\n0 x\n", "not a whole number"),
        (b"P2\n2 1\n100\n0 101\n", "above maxval 100"),
        (b"P5\n2 1\n0\n\x00\x00", "maxval 0 is not in 1..65535"),
        (b"P7\n", "not a PGM/PPM image"),
        (b"GIF89a-not-really", "cannot decode image"),
    ],
)
def test_bad_image_is_rejected_naming_the_image(tmp_path, content, message):
    path = _yaml_with(tmp_path)
    (tmp_path / "room.pgm").write_bytes(content)
    with pytest.raises(InputError, match=message) as info:
        import_ros_map(str(path))
    assert "room.pgm" in str(info.value)


def test_empty_and_non_mapping_yaml(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("")
    with pytest.raises(InputError, match="file is empty"):
        import_ros_map(str(path))
    path.write_text("- image\n- resolution\n")
    with pytest.raises(InputError, match="must be a mapping"):
        import_ros_map(str(path))
    path.write_text("image: [unclosed\n")
    with pytest.raises(InputError, match="invalid YAML"):
        import_ros_map(str(path))


def test_bad_tolerance_and_inset(tmp_path):
    path = str(write_map(tmp_path, room_grid()))
    with pytest.raises(InputError, match="non-negative"):
        import_ros_map(path, -0.1)
    with pytest.raises(InputError, match="between 0 and 10 cells"):
        import_ros_map(path, inset=1.0)


def test_load_map_report_tells_the_kinds_apart(tmp_path):
    ros = write_map(tmp_path, room_grid())
    seg = tmp_path / "walls.txt"
    seg.write_text("x1,y1,x2,y2\n0,0,1,0\n")
    ours = tmp_path / "ours.yaml"
    ours.write_text("facets:\n  - [0, 0, 1, 0]\n")
    kinds = [load_map_report(str(p))[2] for p in (ros, seg, ours)]
    assert kinds == ["ros-map", "segments-csv", "yaml"]
    assert load_map_report(str(ros))[1] is not None and load_map_report(str(ours))[1] is None


# --- real maps --------------------------------------------------------------------------------


def _radish(name: str) -> Path:
    path = RADISH / name
    if not path.exists():
        pytest.skip(f"{path} not available (shared data folder absent)")
    return path


@pytest.mark.parametrize("env", ["aces", "freiburg-101"])
def test_real_map_import(env):
    path = _radish(f"{env}.yaml")
    start = time.perf_counter()
    m, report = import_ros_map(str(path))
    elapsed = time.perf_counter() - start
    assert elapsed < 15
    assert report.facets == len(m.facets) > 1000
    assert report.max_error <= report.tolerance + HALF_DIAGONAL + 1e-9
    assert report.rms_error < report.tolerance
    # The segment map extracted independently from the same grid lies on our facets:
    # a wrong origin, flip or scale would put it metres away.
    segments = np.loadtxt(_radish(f"{env}_segments.csv"), delimiter=",", skiprows=1, usecols=(0, 1, 2, 3))
    mids = shapely.points((segments[:, :2] + segments[:, 2:]) / 2)
    tree = shapely.STRtree(shapely.linestrings(m.facets.reshape(-1, 2, 2)))
    _, dist = tree.query_nearest(mids, return_distance=True, all_matches=False)
    assert np.median(dist) < 2 * RES
    assert np.percentile(dist, 90) < 3 * RES


def test_real_map_orientation_towards_free_cells():
    path = _radish("aces.yaml")
    m, report = import_ros_map(str(path), 0.0)
    raw = (RADISH / "aces.pgm").read_bytes()
    pixels, maxval = read_pnm(raw, "aces.pgm")
    grid = np.where((maxval - pixels) / maxval > 0.65, OCC, FREE)
    left = facet_normal_ticks(m.facets, 0.6 * RES)[:, 1]
    assert not cell_is_occupied(left, grid, report.origin).any()


@pytest.mark.parametrize(("env", "least"), [("aces", 0.55), ("freiburg-101", 0.65)])
def test_real_map_explains_held_out_scans(env, least):
    """Beams of the 50 scans left out of the grid, cast from their logged poses, mostly agree."""
    from localizer.io.carmen import read_carmen_log, select_record

    m, _ = import_ros_map(str(_radish(f"{env}.yaml")))
    with gzip.open(_radish(f"{env}-corrected.log.gz"), "rt") as fh:
        log = read_carmen_log(fh.read(), env)
    with open(_radish(f"{env}_50scans_index.csv")) as fh:
        times = [float(row["t"]) for row in csv.DictReader(fh)]
    agree = []
    for t in times[::2]:
        rec = select_record(log, env, time=t)
        x, y, theta = rec.pose
        ok = rec.ranges < 49.9  # leave out the maximum readings of both logs
        dist, _ = cast_rays(m.facets, np.tile([x, y], (int(ok.sum()), 1)), theta + rec.angles[ok])
        agree.append(np.abs(dist - rec.ranges[ok]) < 0.1)
    assert np.concatenate(agree).mean() >= least
