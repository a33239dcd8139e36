"""ROS bags as inputs: laser scans, odometry, the laser's mount and occupancy grids.

A bag is a ROS 1 ``.bag`` file or a ROS 2 bag (its folder, or one ``.db3`` or
``.mcap`` storage file), read with ``rosbags`` (pure Python, no ROS needed).
Messages are taken in the order they were logged.

- Scans: ``sensor_msgs/msg/LaserScan``, by the rules of :mod:`localizer.io.laserscan`
  (the same as for a LaserScan JSON file). The topic defaults to the bag's only
  LaserScan topic; a scan is picked by its index on the topic or by the header
  stamp nearest a time.
- The laser's mount: the chain of ``/tf_static`` transforms from the scan's
  ``frame_id`` to the robot's base frame gives its offset and yaw, put into
  every beam, so that poses are those of the base frame. A laser mounted upside
  down (rolled or pitched by half a turn) has its beam angles mirrored; one tilted
  more than :data:`MAX_TILT_DEG` out of the plane is refused. Without a transform
  the laser is taken at the base frame's origin, with a note.
- ``nav_msgs/msg/Odometry`` poses, and ``nav_msgs/msg/OccupancyGrid`` maps
  (turned into facets by :mod:`localizer.io.rosgrid`, cells classified as map_server
  does with thresholds 0.65 and 0.196).

Every problem with a bag (missing, truncated or corrupt, no such topic, a topic
of another type, an index out of range) is an :class:`~localizer.errors.InputError`
naming the bag and the topic.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.core.scan import BeamDefaults, Scan
from localizer.errors import InputError
from localizer.io.kinds import BAG_SUFFIXES
from localizer.io.laserscan import LaserMount, laserscan_scan
from localizer.io.rosgrid import MAX_CELLS, ImportReport, import_grid, parse_ros_map_yaml

LASERSCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
TF_STATIC = "/tf_static"
#: Largest tilt (degrees) of a laser's plane from the robot's that is read as level.
#: A range ``d`` measured in a plane tilted by ``t`` lies ``d (1 − cos t)`` from its
#: projection: 0.06 % of the range at 2°, well inside any range error bound.
MAX_TILT_DEG = 2.0


@dataclass(frozen=True)
class BagTopic:
    """A topic of a bag: its name, message type and message count."""

    name: str
    msgtype: str
    count: int


@dataclass(frozen=True)
class BagScan:
    """One laser scan of a bag.

    Attributes
    ----------
    scan
        The beams, in the base frame (``None`` when ``error`` says why it could not be read).
    index
        Position of the message on its topic (0-based).
    stamp_ns
        Header stamp (ns); the time it was logged when the header has none.
    topic, frame_id
        Where it came from.
    mount
        The laser's mount on the robot, as used.
    notes
        Things the user should know (no transform found, ...), one line each.
    error
        Why this scan could not be read, when reading goes on past bad scans.
    """

    scan: Scan | None
    index: int
    stamp_ns: int
    topic: str
    frame_id: str
    mount: LaserMount
    notes: tuple[str, ...] = ()
    error: InputError | None = None


@dataclass(frozen=True)
class OdometryTrack:
    """The planar poses of an odometry topic.

    Attributes
    ----------
    stamps_ns
        ``(n,)`` header stamps (ns).
    poses
        ``(n, 3)`` ``(x, y, yaw)`` of the child frame in ``frame_id`` (m, m, rad).
    frame_id, child_frame_id
        The frames of the first message.
    """

    stamps_ns: np.ndarray
    poses: np.ndarray
    frame_id: str
    child_frame_id: str


@dataclass(frozen=True)
class OccupancyGrid:
    """A ``nav_msgs/OccupancyGrid`` as plain data.

    Attributes
    ----------
    cells
        ``(height, width)`` int8 occupancy in percent, ``-1`` unknown; row 0 is the
        grid's first row (lowest ``y``), as in the message.
    resolution
        Cell size (m).
    origin
        ``(x, y, yaw)`` of the grid's first cell corner.
    frame_id
        The grid's frame.
    stamp_ns
        Header stamp (ns).
    """

    cells: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    frame_id: str
    stamp_ns: int




def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    # For ROS 2 bags that carry no message definitions; the others bring their own.
    return get_typestore(Stores.ROS2_HUMBLE)


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


class _Bag:
    """An open bag whose failures are :class:`InputError` naming it (a context manager)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.source = str(path)
        self.reader: Any = None

    def __enter__(self) -> _Bag:
        from rosbags.highlevel import AnyReader

        if not self.path.exists():
            raise InputError("no such file or folder", self.source)
        path = self.path
        if path.is_file() and path.suffix.lower() not in BAG_SUFFIXES:
            raise InputError(
                "a bag must be named *.bag, *.db3 or *.mcap (or be a ROS 2 bag folder)", self.source
            )
        try:
            self.reader = AnyReader([path], default_typestore=_typestore())
            self.reader.open()
        except Exception as exc:  # rosbags raises many kinds on a damaged file: all mean "bad input"
            raise InputError(f"cannot read the bag: {_reason(exc)}", self.source) from None
        return self

    def __exit__(self, *_: object) -> None:
        if self.reader is not None:
            # Closing a damaged bag may fail again: the first error is the one to report.
            with contextlib.suppress(Exception):
                self.reader.close()

    def topics(self) -> list[BagTopic]:
        """Every topic, sorted by name."""
        out: dict[str, list[Any]] = {}
        for c in self.reader.connections:
            out.setdefault(c.topic, []).append(c)
        return [
            BagTopic(name, conns[0].msgtype, sum(int(c.msgcount) for c in conns))
            for name, conns in sorted(out.items())
        ]

    def topic(self, name: str, msgtype: str, what: str) -> BagTopic:
        """The topic ``name``, which must carry ``msgtype``; ``what`` names the topic's role in messages."""
        topics = {t.name: t for t in self.topics()}
        if name not in topics:
            same = [t.name for t in topics.values() if t.msgtype == msgtype]
            hint = f"its {msgtype} topics: {', '.join(same)}" if same else f"it has no {msgtype} topic"
            raise InputError(f"no topic {name!r} in the bag ({hint})", self.source, what)
        if topics[name].msgtype != msgtype:
            raise InputError(
                f"topic {name!r} carries {topics[name].msgtype}, not {msgtype}", self.source, what
            )
        return topics[name]

    def messages(self, topic: str, decode: bool = True) -> Iterator[tuple[int, int, Any]]:
        """``(index, logged time in ns, message)`` of ``topic``, in logged order.

        A message that does not decode is the exception instead; with ``decode``
        false it is the raw message, for :meth:`decode`. A bag that cannot be
        read further raises :class:`InputError`.
        """
        conns = [c for c in self.reader.connections if c.topic == topic]
        it = self.reader.messages(connections=conns)
        k = 0
        while True:
            try:
                conn, logtime, raw = next(it)
            except StopIteration:
                return
            except Exception as exc:  # truncated or corrupt storage
                raise InputError(f"cannot read the bag: {_reason(exc)}", self.source, topic) from None
            yield k, int(logtime), self.decode((raw, conn.msgtype)) if decode else (raw, conn.msgtype)
            k += 1

    def decode(self, raw: tuple[bytes, str]) -> Any:
        """The message of a raw ``(data, msgtype)`` pair, or the exception that decoding it raised."""
        try:
            return self.reader.deserialize(*raw)
        except Exception as exc:  # one damaged message
            return exc


def _stamp_ns(msg: Any, logtime: int) -> int:
    stamp = msg.header.stamp
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns if ns > 0 else logtime


def _quaternion_matrix(q: Any, source: str, item: str) -> np.ndarray:
    v = np.array([q.x, q.y, q.z, q.w], dtype=float)
    norm = float(np.linalg.norm(v))
    if not (math.isfinite(norm) and norm > 1e-6):
        raise InputError("rotation is not a valid quaternion", source, item)
    x, y, z, w = v / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _static_transforms(bag: _Bag) -> dict[str, tuple[str, np.ndarray]] | None:
    """``child → (parent, 4×4 transform of the child frame in the parent)`` from ``/tf_static``;
    ``None`` when the bag has no such topic. The last transform given for a child wins."""
    topics = {t.name: t for t in bag.topics()}
    if TF_STATIC not in topics or topics[TF_STATIC].msgtype != TF_MESSAGE:
        return None
    tree: dict[str, tuple[str, np.ndarray]] = {}
    for k, _, msg in bag.messages(TF_STATIC):
        if isinstance(msg, Exception):
            raise InputError(f"message {k} does not decode: {_reason(msg)}", bag.source, TF_STATIC)
        for tf in msg.transforms:
            child, parent = tf.child_frame_id.lstrip("/"), tf.header.frame_id.lstrip("/")
            item = f"{TF_STATIC}: {parent} -> {child}"
            t = tf.transform.translation
            T = np.eye(4)
            T[:3, :3] = _quaternion_matrix(tf.transform.rotation, bag.source, item)
            T[:3, 3] = [t.x, t.y, t.z]
            if not np.isfinite(T).all():
                raise InputError("translation is not finite", bag.source, item)
            tree[child] = (parent, T)
    return tree


def _to_root(tree: dict[str, tuple[str, np.ndarray]], frame: str) -> tuple[str, np.ndarray]:
    """The root of ``frame``'s tree and ``frame``'s transform in it."""
    T, seen = np.eye(4), {frame}
    while frame in tree:
        parent, step = tree[frame]
        T = step @ T
        frame = parent
        if frame in seen:  # a cycle: stop rather than loop
            break
        seen.add(frame)
    return frame, T


def laser_mount(
    tree: dict[str, tuple[str, np.ndarray]] | None, frame_id: str, base_frame: str, source: str
) -> tuple[LaserMount, tuple[str, ...]]:
    """The mount of the laser frame ``frame_id`` on ``base_frame``, from static transforms.

    Returns
    -------
    mount, notes
        The planar mount, and a note when there is no transform (the identity is used then).

    Raises
    ------
    InputError
        For a laser tilted out of the robot's plane (neither level nor upside down).

    Examples
    --------
    >>> T = np.eye(4); T[:3, 3] = [0.2, 0.0, 0.3]
    >>> laser_mount({"laser": ("base_link", T)}, "laser", "base_link", "b.bag")
    (LaserMount(x=0.2, y=0.0, yaw=0.0, mirrored=False), ())
    """
    frame, base = frame_id.lstrip("/"), base_frame.lstrip("/")
    if frame == base:
        return LaserMount(), ()
    if tree is None:
        return LaserMount(), (
            f"{source}: no {TF_STATIC} in the bag: the laser (frame {frame_id!r}) is taken at the origin "
            f"of {base_frame!r}",
        )
    root_l, T_l = _to_root(tree, frame)
    root_b, T_b = _to_root(tree, base)
    if root_l != root_b:
        return LaserMount(), (
            f"{source}: {TF_STATIC} has no chain from {frame_id!r} to {base_frame!r}: the laser is taken "
            f"at the origin of {base_frame!r}",
        )
    T = np.linalg.solve(T_b, T_l)  # the laser frame in the base frame
    R = T[:3, :3]
    tilt = math.degrees(math.acos(min(1.0, abs(float(R[2, 2])))))
    if tilt > MAX_TILT_DEG:
        raise InputError(
            f"the laser frame {frame_id!r} is tilted {tilt:.1f} deg out of the plane of {base_frame!r} "
            f"(at most {MAX_TILT_DEG:g} deg, or upside down): not a planar scan",
            source,
            TF_STATIC,
        )
    yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    return LaserMount(float(T[0, 3]), float(T[1, 3]), yaw, mirrored=bool(R[2, 2] < 0)), ()


def laserscan_topics(path: str | Path) -> list[BagTopic]:
    """The ``sensor_msgs/LaserScan`` topics of a bag, sorted by name."""
    with _Bag(path) as bag:
        return [t for t in bag.topics() if t.msgtype == LASERSCAN]


def _scan_topic(bag: _Bag, topic: str | None) -> BagTopic:
    if topic is not None:
        return bag.topic(topic, LASERSCAN, topic)
    scans = [t for t in bag.topics() if t.msgtype == LASERSCAN]
    if not scans:
        raise InputError(f"the bag has no {LASERSCAN} topic", bag.source)
    if len(scans) > 1:
        names = ", ".join(t.name for t in scans)
        raise InputError(f"the bag has {len(scans)} LaserScan topics ({names}): choose one", bag.source)
    return scans[0]


class _ScanReader:
    """Turns the LaserScan messages of one topic into :class:`BagScan`, the mount looked up once per frame."""

    def __init__(self, bag: _Bag, topic: str, defaults: BeamDefaults, base_frame: str):
        self.bag, self.topic, self.defaults, self.base_frame = bag, topic, defaults, base_frame
        self.tree: dict[str, tuple[str, np.ndarray]] | None = None
        self.tree_read = False
        self.mounts: dict[str, tuple[LaserMount, tuple[str, ...]]] = {}

    def mount(self, frame_id: str) -> tuple[LaserMount, tuple[str, ...]]:
        if frame_id not in self.mounts:
            if not self.tree_read:
                self.tree, self.tree_read = _static_transforms(self.bag), True
            self.mounts[frame_id] = laser_mount(self.tree, frame_id, self.base_frame, self.bag.source)
        return self.mounts[frame_id]

    def scan(self, index: int, logtime: int, msg: Any) -> BagScan:
        where = f"{self.topic}: message {index}"
        if isinstance(msg, Exception):
            raise InputError(f"does not decode: {_reason(msg)}", self.bag.source, where)
        mount, notes = self.mount(msg.header.frame_id)
        scan = laserscan_scan(
            float(msg.angle_min),
            float(msg.angle_increment),
            np.asarray(msg.ranges, dtype=float),
            self.bag.source,
            self.defaults,
            range_min=float(msg.range_min),
            range_max=float(msg.range_max),
            angle_max=float(msg.angle_max),
            mount=mount,
            where=f"{where}: ",
        )
        return BagScan(scan, index, _stamp_ns(msg, logtime), self.topic, msg.header.frame_id, mount, notes)


def read_scan(
    path: str | Path,
    defaults: BeamDefaults,
    *,
    topic: str | None = None,
    index: int | None = None,
    time: float | None = None,
    base_frame: str = "base_link",
) -> BagScan:
    """One laser scan of a bag.

    Parameters
    ----------
    path
        The bag.
    defaults
        Range error and beam width for every beam.
    topic
        The LaserScan topic; ``None`` for the bag's only one.
    index
        0-based position of the message on the topic (the first by default).
    time
        Instead of ``index``: the message whose header stamp (s) is nearest.
    base_frame
        The robot's frame, for the laser's mount.

    Raises
    ------
    InputError
        Naming the bag, the topic and the problem.
    """
    if index is not None and time is not None:
        raise InputError("give a scan index or a time, not both", str(path))
    if time is not None and not math.isfinite(time):
        raise InputError(f"time {time!r} is not a finite number", str(path))
    with _Bag(path) as bag:
        chosen = _scan_topic(bag, topic)
        reader = _ScanReader(bag, chosen.name, defaults, base_frame)
        if time is None:
            k = 0 if index is None else index
            for i, logtime, raw in bag.messages(chosen.name, decode=False):
                if i == k:
                    return reader.scan(i, logtime, bag.decode(raw))
            count = chosen.count
            raise InputError(
                f"scan index {k} is out of range: the topic has {count} messages"
                + (f" (0 to {count - 1})" if count else ""),
                bag.source,
                chosen.name,
            )
        target = round(time * 1e9)
        best: tuple[int, int, int, Any] | None = None
        for i, logtime, msg in bag.messages(chosen.name):
            stamp = logtime if isinstance(msg, Exception) else _stamp_ns(msg, logtime)
            if best is None or abs(stamp - target) < abs(best[0] - target):
                best = (stamp, i, logtime, msg)
        if best is None:
            raise InputError("the topic has no messages", bag.source, chosen.name)
        return reader.scan(best[1], best[2], best[3])


def iter_scans(
    path: str | Path,
    defaults: BeamDefaults,
    *,
    topic: str | None = None,
    base_frame: str = "base_link",
    keep_going: bool = False,
) -> Iterator[BagScan]:
    """Every laser scan of a topic, in logged order.

    With ``keep_going``, a scan that cannot be read is yielded with its
    ``error`` (and no ``scan``) instead of stopping the iteration; a bag that
    cannot be read further stops it in both cases.
    """
    with _Bag(path) as bag:
        chosen = _scan_topic(bag, topic)
        reader = _ScanReader(bag, chosen.name, defaults, base_frame)
        for i, logtime, msg in bag.messages(chosen.name):
            try:
                yield reader.scan(i, logtime, msg)
            except InputError as exc:
                if not keep_going:
                    raise
                yield BagScan(None, i, logtime, chosen.name, "", LaserMount(), (), exc)


def _yaw(q: Any, source: str, item: str) -> float:
    R = _quaternion_matrix(q, source, item)
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


def read_odometry(path: str | Path, topic: str = "/odom") -> OdometryTrack:
    """The planar poses of a ``nav_msgs/Odometry`` topic, in logged order."""
    with _Bag(path) as bag:
        chosen = bag.topic(topic, ODOMETRY, topic)
        stamps, poses, frames = [], [], ("", "")
        for i, logtime, msg in bag.messages(chosen.name):
            if isinstance(msg, Exception):
                raise InputError(f"does not decode: {_reason(msg)}", bag.source, f"{topic}: message {i}")
            p = msg.pose.pose
            pose = (float(p.position.x), float(p.position.y), _yaw(p.orientation, bag.source, topic))
            if not all(map(math.isfinite, pose)):
                raise InputError("pose is not finite", bag.source, f"{topic}: message {i}")
            if not stamps:
                frames = (msg.header.frame_id, msg.child_frame_id)
            stamps.append(_stamp_ns(msg, logtime))
            poses.append(pose)
        if not stamps:
            raise InputError("the topic has no messages", bag.source, topic)
        return OdometryTrack(np.array(stamps, dtype=np.int64), np.array(poses), *frames)


def read_occupancy_grid(path: str | Path, topic: str = "/map") -> OccupancyGrid:
    """The last ``nav_msgs/OccupancyGrid`` of a topic (a map topic is latched: usually its only one)."""
    with _Bag(path) as bag:
        chosen = bag.topic(topic, OCCUPANCY_GRID, topic)
        last: tuple[int, int, Any] | None = None
        for i, logtime, raw in bag.messages(chosen.name, decode=False):
            last = (i, logtime, raw)
        if last is None:
            raise InputError("the topic has no messages", bag.source, topic)
        i, logtime, msg = last[0], last[1], bag.decode(last[2])
        where = f"{topic}: message {i}"
        if isinstance(msg, Exception):
            raise InputError(f"does not decode: {_reason(msg)}", bag.source, where)
        w, h = int(msg.info.width), int(msg.info.height)
        if w * h == 0:
            raise InputError("the grid has no cells", bag.source, where)
        if w * h > MAX_CELLS:
            raise InputError(f"{w}x{h} cells: at most {MAX_CELLS:.0e}", bag.source, where)
        data = np.asarray(msg.data, dtype=np.int8)
        if data.size != w * h:
            raise InputError(f"{data.size} cells for a {w}x{h} grid", bag.source, where)
        o = msg.info.origin
        origin = (float(o.position.x), float(o.position.y), _yaw(o.orientation, bag.source, where))
        cells, resolution = data.reshape(h, w), float(msg.info.resolution)
        return OccupancyGrid(cells, resolution, origin, msg.header.frame_id, _stamp_ns(msg, logtime))


def import_bag_map(
    path: str | Path,
    topic: str = "/map",
    tolerance: float | None = None,
    *,
    min_cells: int = 1,
    inset: float = 0.0,
) -> tuple[Map, ImportReport]:
    """A bag's occupancy grid as facets, as :func:`~localizer.io.rosgrid.import_ros_map` does for a ROS map.

    Cells are classified with map_server's thresholds (occupied above 0.65,
    free below 0.196, ``-1`` unknown).

    Returns
    -------
    map, report
        A :class:`~localizer.core.map.Map` and its :class:`~localizer.io.rosgrid.ImportReport`.
    """
    grid = read_occupancy_grid(path, topic)
    source = f"{path}: {topic}"
    # The same checks as a map_server YAML, with the thresholds map_server uses by default.
    doc = {
        "image": topic,
        "resolution": grid.resolution,
        "origin": list(grid.origin),
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "raw",
    }
    info = parse_ros_map_yaml(doc, source, ".")
    tol = info.resolution if tolerance is None else float(tolerance)
    if not math.isfinite(tol) or tol < 0:
        raise InputError(f"{tolerance!r} must be a non-negative number of metres", "tolerance")
    if not (math.isfinite(inset) and 0 <= inset <= 10 * info.resolution):
        raise InputError(f"{inset!r} must be between 0 and 10 cells ({10 * info.resolution:g} m)", "inset")
    # Raw mode reads percent, above 100 unknown: -1 as a byte is 255. Row 0 of an image is its top.
    pixels = np.flipud(grid.cells.astype(np.uint8)).astype(float)
    name = Path(str(path).rstrip("/")).stem or "map"
    return import_grid(pixels, 255.0, info, source, topic, tol, min_cells=min_cells, inset=inset, name=name)
