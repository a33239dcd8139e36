"""ROS bags in (scans, the laser's mount, odometry, maps), ``/initialpose`` and pose arrays out.

Bags are written in tmp folders with ``rosbags``' own writers (ROS 1, ROS 2
sqlite3, ROS 2 MCAP), from simulated scans and from real Radish scans. A scan
read from a bag is compared with the same readings given directly, built here
from the message's numbers and the mount, never through the bag reader.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from localize_cli.app import app
from typer.testing import CliRunner

from localizer.core.bounds import Domain, RangeErrorModel
from localizer.core.scan import BeamDefaults, RawBeam, Scan, build_scan
from localizer.errors import InputError
from localizer.io.carmen import read_carmen_log
from localizer.io.kinds import is_bag
from localizer.io.load import GridImport, load_map, load_map_report
from localizer.io.rosbag import (
    LASERSCAN,
    iter_scans,
    laserscan_topics,
    read_odometry,
    read_scan,
)
from localizer.io.rosgrid import import_ros_map
from localizer.io.scanfile import parse_scan_json
from localizer.io.text import read_gzip_text
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import localize_ranges
from localizer.simulate.ranges import SensorLayout, true_ranges
from tests.support import paths
from tests.support.bagwriter import (
    KINDS,
    ROS2,
    build,
    laserscan,
    occupancy_grid,
    odometry,
    static_tf,
    storage_file,
    write_bag,
)

RADISH = paths.RADISH
OFFICE = paths.MAPS / "office.yaml"
MOUNT = 0.2  # the laser sits 0.2 m ahead of base_link in every bag here
SIM_POSE = (5.3, 3.0, 0.4)  # of base_link
SIM_BEAMS = 91
F32 = np.float32
T0 = 1_700_000_000_000_000_000  # ns: stamps of a real robot's clock


def run(args: list[str]):
    return CliRunner().invoke(app, args)


def f32(v: float) -> float:
    return float(F32(v))


def laser_angles(angle_min: float, inc: float, n: int) -> np.ndarray:
    """Beam directions by the LaserScan definition, from the message's float32 numbers."""
    return f32(angle_min) + np.arange(n) * f32(inc)


def direct_scan(
    ranges: np.ndarray,
    angles: np.ndarray,
    mount: tuple[float, float],
    defaults: BeamDefaults,
    range_max: float,
) -> Scan:
    """The readings given directly: float32 ranges, robot-frame angles, one mount for every beam."""
    beams = [
        RawBeam(range=float(F32(r)), angle=float(a), x=mount[0], y=mount[1])
        for r, a in zip(ranges, angles, strict=True)
    ]
    return build_scan(beams, defaults, range_max=f32(range_max))


# --- simulated bags ----------------------------------------------------------------------------


def sim_ranges() -> tuple[np.ndarray, float, float]:
    angle_min, inc = -math.pi / 2, math.pi / (SIM_BEAMS - 1)
    angles = laser_angles(angle_min, inc, SIM_BEAMS)
    layout = SensorLayout(
        np.tile([MOUNT, 0.0], (SIM_BEAMS, 1)),
        angles,
        np.full(SIM_BEAMS, 0.01),
        tuple(map(str, range(SIM_BEAMS))),
    )
    ranges = true_ranges(load_map(str(OFFICE)).facets, layout, SIM_POSE)
    return np.where(np.isfinite(ranges), ranges, 30.0), angle_min, inc


def sim_topics(ranges: np.ndarray, angle_min: float, inc: float, count: int = 3) -> dict:
    scans = [
        (T0 + k * 10**8, laserscan(T0 + k * 10**8, ranges, angle_min, inc, range_max=30.0))
        for k in range(count)
    ]
    cells = np.zeros((40, 50), dtype=np.int8)
    cells[:, 0] = cells[:, -1] = cells[0, :] = cells[-1, :] = 100
    cells[10:15, 20:30] = 100
    cells[30:35, 5:8] = -1
    return {
        "/scan": (LASERSCAN, scans),
        "/tf_static": (
            "tf2_msgs/msg/TFMessage",
            [(T0 - 1, {"transforms": [static_tf("base_link", "laser", (MOUNT, 0.0, 0.3))]})],
        ),
        "/odom": (
            "nav_msgs/msg/Odometry",
            [(T0 + k * 10**8, odometry(T0 + k * 10**8, 0.1 * k, 0.0, 0.05 * k)) for k in range(count)],
        ),
        "/map": ("nav_msgs/msg/OccupancyGrid", [(T0 - 1, occupancy_grid(cells, 0.1, (-1.0, -2.0, 0.3)))]),
    }


@pytest.fixture(scope="module")
def sim() -> tuple[np.ndarray, float, float]:
    return sim_ranges()


@pytest.fixture(scope="module", params=KINDS)
def sim_bag(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, sim) -> Path:
    return write_bag(tmp_path_factory.mktemp("bags"), "sim", request.param, sim_topics(*sim))


DEFAULTS = BeamDefaults(RangeErrorModel(0.02, 0.01), math.radians(1.0))
SIM_DOMAIN = Domain(
    (SIM_POSE[0] - 0.3, SIM_POSE[0] + 0.3),
    (SIM_POSE[1] - 0.3, SIM_POSE[1] + 0.3),
    (SIM_POSE[2] - 0.1, SIM_POSE[2] + 0.1),
)
SIM_OPTS = SiviaOptions(eps=0.05, eps_theta=math.radians(2), outliers=2)


def test_bag_scan_is_the_scan_with_its_mount(sim_bag: Path, sim) -> None:
    ranges, angle_min, inc = sim
    got = read_scan(sim_bag, DEFAULTS, index=1)
    assert (got.topic, got.index, got.frame_id, got.stamp_ns, got.notes) == (
        "/scan",
        1,
        "laser",
        T0 + 10**8,
        (),
    )
    expected = direct_scan(ranges, laser_angles(angle_min, inc, SIM_BEAMS), (MOUNT, 0.0), DEFAULTS, 30.0)
    for name in ("ranges", "angles", "mounts", "half_widths", "range_errors"):
        np.testing.assert_array_equal(getattr(got.scan, name), getattr(expected, name), err_msg=name)
    m = load_map(str(OFFICE))
    a = localize_ranges(m, got.scan, SIM_DOMAIN, SIM_OPTS)
    b = localize_ranges(m, expected, SIM_DOMAIN, SIM_OPTS)
    np.testing.assert_array_equal(a.paving.boxes, b.paving.boxes)
    np.testing.assert_array_equal(a.paving.inside, b.paving.inside)
    assert a.paving.contains(np.array([SIM_POSE]))[0]  # the base frame's pose, not the laser's


def test_storage_files_are_bags_too(sim_bag: Path) -> None:
    if sim_bag.suffix == ".bag":
        pytest.skip("a ROS 1 bag is one file already")
    single = storage_file(sim_bag)
    assert is_bag(single) and is_bag(sim_bag)
    a, b = read_scan(single, DEFAULTS, index=2), read_scan(sim_bag, DEFAULTS, index=2)
    np.testing.assert_array_equal(a.scan.ranges, b.scan.ranges)


def test_scan_by_time_index_and_iteration(sim_bag: Path) -> None:
    assert read_scan(sim_bag, DEFAULTS, time=(T0 + 1.6e8) / 1e9).index == 2
    assert read_scan(sim_bag, DEFAULTS, time=0.0).index == 0
    scans = list(iter_scans(sim_bag, DEFAULTS))
    assert [s.index for s in scans] == [0, 1, 2]
    assert [s.stamp_ns for s in scans] == [T0, T0 + 10**8, T0 + 2 * 10**8]
    assert [t.name for t in laserscan_topics(sim_bag)] == ["/scan"]


def test_odometry(sim_bag: Path) -> None:
    odom = read_odometry(sim_bag)
    np.testing.assert_allclose(odom.poses, [[0, 0, 0], [0.1, 0, 0.05], [0.2, 0, 0.1]], atol=1e-12)
    assert (odom.frame_id, odom.child_frame_id, odom.stamps_ns.tolist()[1]) == (
        "odom",
        "base_link",
        T0 + 10**8,
    )


def test_map_topic_imports_as_the_same_grid_through_map_server(sim_bag: Path, tmp_path: Path, sim) -> None:
    # The same cells as map_saver writes them (occupied 0, free 254, unknown 205; row 0 at the top).
    grid = build(ROS2, "nav_msgs/msg/OccupancyGrid", sim_topics(*sim)["/map"][1][0][1]).data
    cells = np.asarray(grid, dtype=np.int8).reshape(40, 50)
    pgm = np.where(cells < 0, 205, np.where(cells > 65, 0, np.where(cells < 19.6, 254, 205))).astype(np.uint8)
    (tmp_path / "m.pgm").write_bytes(b"P5\n50 40\n255\n" + np.flipud(pgm).tobytes())
    # The message holds the resolution as a float32.
    (tmp_path / "m.yaml").write_text(
        f"image: m.pgm\nresolution: {f32(0.1)!r}\norigin: [-1.0, -2.0, 0.3]\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    ref, ref_report = import_ros_map(str(tmp_path / "m.yaml"))
    m, report, kind = load_map_report(str(sim_bag), grid=GridImport(topic="/map"))
    assert kind == "ros-bag"
    np.testing.assert_allclose(m.facets, ref.facets, atol=1e-12, rtol=0)
    assert (report.occupied_cells, report.free_cells, report.unknown_cells) == (
        ref_report.occupied_cells,
        ref_report.free_cells,
        ref_report.unknown_cells,
    )
    assert report.unknown_cells == 15
    out = tmp_path / "imported.yaml"
    res = run(["map", "import", str(sim_bag), "--topic", "/map", "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    np.testing.assert_allclose(
        load_map(str(out)).facets, ref.facets, atol=1e-6, rtol=0
    )  # written to 6 places


# --- the laser's mount --------------------------------------------------------------------------


def one_scan_bag(
    folder: Path,
    kind: str,
    tfs: list[dict] | None,
    ranges: np.ndarray,
    angle_min: float,
    inc: float,
    name: str = "b",
    frame: str = "laser",
    range_max: float = 30.0,
) -> Path:
    scan = laserscan(T0, ranges, angle_min, inc, frame_id=frame, range_max=range_max)
    topics = {"/scan": (LASERSCAN, [(T0, scan)])}
    if tfs is not None:
        topics["/tf_static"] = ("tf2_msgs/msg/TFMessage", [(T0 - 1, {"transforms": tfs})])
    return write_bag(folder, name, kind, topics)


@pytest.mark.parametrize("kind", KINDS)
def test_chain_with_yaw_and_upside_down(tmp_path: Path, kind: str) -> None:
    ranges = np.array([1.0, 2.0, 3.0])
    angle_min, inc = -0.5, 0.25
    alpha = laser_angles(angle_min, inc, 3)
    # base_link -> plate (0.1 ahead, turned 90°) -> laser (0.05 along the plate's x, turned 0.3 rad more).
    chain = [
        static_tf("base_link", "plate", (0.1, 0.0, 0.2), yaw=math.pi / 2),
        static_tf("plate", "laser", (0.05, 0.0, 0.0), yaw=0.3),
    ]
    got = read_scan(one_scan_bag(tmp_path, kind, chain, ranges, angle_min, inc), DEFAULTS)
    np.testing.assert_allclose(got.scan.mounts, np.tile([0.1, 0.05], (3, 1)), atol=1e-12)
    np.testing.assert_allclose(got.scan.angles, math.pi / 2 + 0.3 + alpha, atol=1e-12)
    assert not got.mount.mirrored
    # Upside down (rolled half a turn): a beam at +α in the laser frame is at −α on the robot.
    flipped = [static_tf("base_link", "laser", (MOUNT, 0.0, 0.3), roll=math.pi)]
    got = read_scan(one_scan_bag(tmp_path, kind, flipped, ranges, angle_min, inc, name="f"), DEFAULTS)
    assert got.mount.mirrored
    np.testing.assert_allclose(got.scan.angles, -alpha, atol=1e-12)
    # A laser mounted upside down and backwards: pitch π turns x back and keeps y.
    back = [static_tf("base_link", "laser", (-MOUNT, 0.0, 0.3), pitch=math.pi)]
    got = read_scan(one_scan_bag(tmp_path, kind, back, ranges, angle_min, inc, name="p"), DEFAULTS)
    np.testing.assert_allclose(np.cos(got.scan.angles), np.cos(math.pi - alpha), atol=1e-12)
    np.testing.assert_allclose(np.sin(got.scan.angles), np.sin(math.pi - alpha), atol=1e-12)
    np.testing.assert_allclose(got.scan.mounts[:, 0], -MOUNT, atol=1e-12)


def test_tilted_laser_is_refused_and_missing_transforms_noted(tmp_path: Path) -> None:
    ranges = np.array([1.0, 2.0])
    tilted = [static_tf("base_link", "laser", (MOUNT, 0.0, 0.3), pitch=math.radians(10))]
    with pytest.raises(InputError, match=r"tilted 10\.0 deg"):
        read_scan(one_scan_bag(tmp_path, "mcap", tilted, ranges, 0.0, 0.1), DEFAULTS)
    slight = [static_tf("base_link", "laser", (MOUNT, 0.0, 0.3), roll=math.radians(1))]
    assert read_scan(one_scan_bag(tmp_path, "mcap", slight, ranges, 0.0, 0.1, name="s"), DEFAULTS).notes == ()
    got = read_scan(one_scan_bag(tmp_path, "mcap", None, ranges, 0.0, 0.1, name="n"), DEFAULTS)
    assert got.mount.x == 0 and "no /tf_static" in got.notes[0]
    other = [static_tf("base_link", "camera", (MOUNT, 0.0, 0.3))]
    got = read_scan(one_scan_bag(tmp_path, "mcap", other, ranges, 0.0, 0.1, name="o"), DEFAULTS)
    assert got.mount.x == 0 and "no chain from 'laser' to 'base_link'" in got.notes[0]
    # A laser whose frame is the base frame itself needs no transform.
    got = read_scan(
        one_scan_bag(tmp_path, "mcap", None, ranges, 0.0, 0.1, name="i", frame="base_link"), DEFAULTS
    )
    assert got.notes == ()


# --- REP 117: the same rules as a LaserScan JSON file -----------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_rep117_readings_as_the_json_reader(tmp_path: Path, kind: str) -> None:
    ranges = np.array([1.5, math.inf, math.nan, -math.inf, 0.01, 30.0, 45.0, 2.25], dtype=F32)
    bag = one_scan_bag(tmp_path, kind, None, ranges, 1.0, -0.125, frame="base_link")
    got = read_scan(bag, DEFAULTS).scan
    doc = {
        "angle_min": f32(1.0),
        "angle_increment": f32(-0.125),
        "range_min": f32(0.05),
        "range_max": 30.0,
        "ranges": [
            "inf"
            if math.isinf(r) and r > 0
            else "-inf"
            if math.isinf(r)
            else "nan"
            if math.isnan(r)
            else float(r)
            for r in ranges
        ],
    }
    ref = parse_scan_json(json.dumps(doc), "s.json", DEFAULTS)
    np.testing.assert_array_equal(got.ranges, ref.ranges)
    np.testing.assert_array_equal(got.angles, ref.angles)
    assert got.ranges.tolist() == [1.5, math.inf, math.inf, math.inf, 2.25]  # ≥ range_max: no return
    assert np.all(np.diff(got.angles) < 0)  # a negative increment sweeps clockwise
    assert len(got.warnings) == len(ref.warnings) == 3
    assert ["NaN" in w for w in got.warnings] == [True, False, False]


# --- errors: one line naming the bag, the topic and the problem ---------------------------------------


def error_of(args: list[str]) -> str:
    res = run(args)
    assert res.exit_code == 2, (res.exit_code, res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    return lines[0]


@pytest.fixture(scope="module")
def error_bags(tmp_path_factory: pytest.TempPathFactory, sim) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("errors")
    ranges, angle_min, inc = sim
    scan = [(T0, laserscan(T0, ranges, angle_min, inc, frame_id="base_link", range_max=30.0))]
    odom = ("nav_msgs/msg/Odometry", [(T0, odometry(T0, 0, 0, 0))])
    bags = {
        "no_scan": write_bag(folder, "noscan", "mcap", {"/odom": odom}),
        "two": write_bag(folder, "two", "ros1", {"/front": (LASERSCAN, scan), "/rear": (LASERSCAN, scan)}),
        "good": write_bag(folder, "good", "ros1", {"/scan": (LASERSCAN, scan * 1), "/odom": odom}),
    }
    data = bags["good"].read_bytes()
    (folder / "truncated.bag").write_bytes(data[: len(data) // 2])
    bags["truncated"] = folder / "truncated.bag"
    mcap = storage_file(write_bag(folder, "m", "mcap", {"/scan": (LASERSCAN, scan)}))
    raw = mcap.read_bytes()
    (folder / "cut.mcap").write_bytes(raw[: len(raw) // 2])
    bags["truncated_mcap"] = folder / "cut.mcap"
    (folder / "garbage.db3").write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 8)
    bags["corrupt_db3"] = folder / "garbage.db3"
    return bags


@pytest.mark.parametrize(
    ("bag", "extra", "expected"),
    [
        ("no_scan", [], ["noscan", "no sensor_msgs/msg/LaserScan topic"]),
        ("two", [], ["two.bag", "2 LaserScan topics (/front, /rear)", "choose one"]),
        ("good", ["--topic", "/laser"], ["good.bag", "/laser", "no topic", "/scan"]),
        (
            "good",
            ["--topic", "/odom"],
            ["good.bag", "/odom", "nav_msgs/msg/Odometry, not sensor_msgs/msg/LaserScan"],
        ),
        ("good", ["--scan-index", "5"], ["good.bag", "/scan", "scan index 5 is out of range", "1 messages"]),
        ("truncated", [], ["truncated.bag", "cannot read the bag"]),
        ("truncated_mcap", [], ["cut.mcap", "cannot read the bag"]),
        ("corrupt_db3", [], ["garbage.db3", "cannot read the bag"]),
    ],
)
def test_bad_bags(error_bags: dict[str, Path], bag: str, extra: list[str], expected: list[str]) -> None:
    line = error_of(["sivia", str(OFFICE), str(error_bags[bag]), *extra])
    assert line.startswith("localize: error: ")
    for part in expected:
        assert part in line, line


def test_bad_map_and_odometry_topics(error_bags: dict[str, Path]) -> None:
    line = error_of(["map", "import", str(error_bags["good"]), "--topic", "/scan"])
    assert (
        "good.bag: /scan: topic '/scan' carries sensor_msgs/msg/LaserScan, not nav_msgs/msg/OccupancyGrid"
        in line
    )
    assert "no topic '/map'" in error_of(["map", "import", str(error_bags["good"])])
    with pytest.raises(InputError, match="no topic '/wheel'"):
        read_odometry(error_bags["good"], "/wheel")


# --- /initialpose and the pose array ------------------------------------------------------------------


def test_initialpose_and_pose_array_parse_back(sim_bag: Path, tmp_path: Path) -> None:
    pose_file, array_file, summary = tmp_path / "pose.yaml", tmp_path / "poses.yaml", tmp_path / "s.json"
    d = SIM_DOMAIN
    res = run(
        [
            "sivia",
            str(OFFICE),
            str(sim_bag),
            "--scan-index",
            "2",
            "--range-error",
            "0.02+1%",
            "--beam-width",
            "1deg",
            "--outliers",
            "2",
            "--eps",
            "0.05",
            "--eps-theta",
            "2deg",
            f"--domain={d.x[0]}:{d.x[1]},{d.y[0]}:{d.y[1]},{d.theta[0]}:{d.theta[1]}rad",
            "--initialpose",
            str(pose_file),
            "--hypotheses-poses",
            str(array_file),
            "-o",
            str(summary),
        ]
    )
    assert res.exit_code == 0, res.stderr
    doc = json.loads(summary.read_text())
    assert doc["inputs"]["laser_mount"] == {"x": MOUNT, "y": 0.0, "yaw": 0.0, "mirrored": False}
    largest = doc["hypotheses"][0]
    # Exactly the fields of the ROS message types, and the message survives CDR serialization.
    for path, msgtype in (
        (pose_file, "geometry_msgs/msg/PoseWithCovarianceStamped"),
        (array_file, "geometry_msgs/msg/PoseArray"),
    ):
        msg = build(ROS2, msgtype, yaml.safe_load(path.read_text()), strict=True)
        back = ROS2.deserialize_cdr(ROS2.serialize_cdr(msg, msgtype), msgtype)
        assert back.header.frame_id == "map"
        assert back.header.stamp.sec * 10**9 + back.header.stamp.nanosec == T0 + 2 * 10**8
    msg = build(
        ROS2, "geometry_msgs/msg/PoseWithCovarianceStamped", yaml.safe_load(pose_file.read_text()), True
    )
    p = msg.pose.pose
    q = p.orientation
    assert (p.position.x, p.position.y) == (largest["pose"]["x"], largest["pose"]["y"])
    assert math.isclose(2 * math.atan2(q.z, q.w) % (2 * math.pi), largest["pose"]["theta"], abs_tol=1e-12)
    cov = msg.pose.covariance.reshape(6, 6)
    bbox = largest["bounds"]
    wx, wy, wt = bbox["x"][1] - bbox["x"][0], bbox["y"][1] - bbox["y"][0], bbox["theta"]["width"]
    np.testing.assert_allclose(np.diag(cov), [wx**2 / 12, wy**2 / 12, 0, 0, 0, wt**2 / 12], rtol=1e-12)
    assert np.count_nonzero(cov - np.diag(np.diag(cov))) == 0
    poses = build(ROS2, "geometry_msgs/msg/PoseArray", yaml.safe_load(array_file.read_text()), True).poses
    assert [(q.position.x, q.position.y) for q in poses] == [
        (h["pose"]["x"], h["pose"]["y"]) for h in doc["hypotheses"]
    ]


# --- real scans: Radish ACES, the CARMEN log and the same scan in a bag -------------------------


@pytest.fixture(scope="module")
def aces_record():
    log_path = RADISH / "aces-corrected.log.gz"
    if not log_path.is_file():
        pytest.skip(f"real data not found: {log_path} (the shared data folder is absent)")
    return read_carmen_log(read_gzip_text(str(log_path)), str(log_path)).records[22]


@pytest.mark.parametrize("kind", KINDS)
def test_real_scan_from_bag_matches_the_carmen_log(tmp_path: Path, kind: str, aces_record) -> None:
    rec = aces_record
    n = len(rec.ranges)
    angle_min, inc = float(rec.angles[0]), float(rec.angles[1] - rec.angles[0])
    tf = [static_tf("base_link", "laser", (MOUNT, 0.0, 0.3))]
    bag = one_scan_bag(tmp_path, kind, tf, np.asarray(rec.ranges), angle_min, inc, range_max=50.0)
    defaults = BeamDefaults(RangeErrorModel(0.1, 0.01), math.radians(1.0))
    got = read_scan(bag, defaults, base_frame="base_link").scan
    # The log's laser pose, moved back along the heading to base_link.
    lx, ly, th = rec.pose
    robot = (lx - MOUNT * math.cos(th), ly - MOUNT * math.sin(th), th)
    # The CARMEN readings as the bag holds them (float32), with the mount: the same scan in the base frame.
    expected = direct_scan(rec.ranges, laser_angles(angle_min, inc, n), (MOUNT, 0.0), defaults, 50.0)
    np.testing.assert_array_equal(got.ranges, expected.ranges)
    np.testing.assert_allclose(got.angles, rec.angles, atol=1e-6)  # float32 angles of the log's beams
    m = load_map(str(RADISH / "aces_segments.csv"))
    domain = Domain(
        (robot[0] - 0.3, robot[0] + 0.3), (robot[1] - 0.3, robot[1] + 0.3), (th - 0.06, th + 0.06)
    )
    opts = SiviaOptions(eps=0.1, eps_theta=math.radians(2), outliers=int(0.3 * n))
    a, b = localize_ranges(m, got, domain, opts), localize_ranges(m, expected, domain, opts)
    np.testing.assert_array_equal(a.paving.boxes, b.paving.boxes)
    np.testing.assert_array_equal(a.paving.inside, b.paving.inside)
    assert len(a.paving.boxes) and a.paving.contains(np.array([robot]))[0]
