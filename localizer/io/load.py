"""The one place that recognises what a file is, for every command.

A map is a map YAML (SPEC.md), a segment CSV or a ROS map_server grid; a scan
is a scan CSV, a scan or LaserScan JSON object, or a record of a CARMEN log;
a log to track is a ROS bag, a CARMEN log or a bearings file with odometry poses.
Each format's reader lives in its own module; this one only picks the reader.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from localizer.core.map import Map
from localizer.core.scan import BeamDefaults, Scan
from localizer.errors import InputError
from localizer.geometry.facing import orientation_warnings
from localizer.io.kinds import is_bag, is_ros_map_document, looks_like_carmen
from localizer.io.mapfile import map_from_dict
from localizer.io.scanfile import parse_scan_csv, parse_scan_json
from localizer.io.segments import looks_like_segments_csv, map_from_segments_csv
from localizer.io.text import load_yaml, read_gzip_text, read_text

if TYPE_CHECKING:  # the readers of bags, grids and bearings load when a file is one
    from localizer.io.rosgrid import ImportReport

#: What a map file was: its kind as :func:`load_map_report` names it.
MAP_KINDS = ("yaml", "segments-csv", "ros-map")
#: What a log to track was: its kind as :func:`read_track_log` names it.
TRACK_KINDS = ("ros-bag", "carmen", "bearings")


@dataclass(frozen=True)
class GridImport:
    """How a ROS occupancy grid becomes facets (see :func:`localizer.io.rosgrid.import_ros_map`).

    Attributes
    ----------
    tolerance
        How far (m) facets may stray from the cell boundary; ``None`` for one cell.
    min_cells
        Occupied regions of fewer cells are left out.
    inset
        Facets move this far (m) into the occupied cells.
    topic
        A ROS bag's ``nav_msgs/OccupancyGrid`` topic (``/map`` by default).
    """

    tolerance: float | None = None
    min_cells: int = 1
    inset: float = 0.0
    topic: str | None = None


def load_map_report(
    path: str | Path, stdin_text: str | None = None, grid: GridImport | None = None
) -> tuple[Map, ImportReport | None, str]:
    """Read a map in any supported form (``-`` for standard input); see :func:`_read_map`.

    The map's ``warnings`` name the facets that face no free space
    (:func:`localizer.geometry.facing.orientation_warnings`); the check is for
    map YAML, where orientation is the user's (ROS grids are traced facing their
    free cells, segment lists are two-sided).
    """
    m, report, kind = _read_map(path, stdin_text, grid)
    if kind != "yaml":
        # Traced grids face their free cells by construction (the outside of an outer wall faces
        # the unmapped world, as it should), and segment lists are two-sided: nothing to check.
        return m, report, kind
    source = "<stdin>" if stdin_text is not None or str(path) == "-" else str(path)
    return (
        replace(m, warnings=(*m.warnings, *orientation_warnings(m.facets, m.facet_labels, source))),
        report,
        kind,
    )


def _read_map(
    path: str | Path, stdin_text: str | None = None, grid: GridImport | None = None
) -> tuple[Map, ImportReport | None, str]:
    """Read a map in any supported form (``-`` for standard input).

    A file named ``*.csv``, or whose first line is a header naming
    ``x1,y1,x2,y2``, is a list of two-sided wall segments; a YAML document with
    an ``image`` key is a ROS map_server grid, traced into facets as ``grid``
    says; anything else is the map YAML of SPEC.md.

    Returns
    -------
    map, report, kind
        The map, the import report (ROS grids only, else ``None``) and the kind
        of input, one of :data:`MAP_KINDS`.

    Raises
    ------
    InputError
        If the file cannot be read or is not a valid map.
    """
    g = grid or GridImport()
    if stdin_text is None and is_bag(path):
        from localizer.io.rosbag import import_bag_map

        m, report = import_bag_map(path, g.topic or "/map", g.tolerance, min_cells=g.min_cells, inset=g.inset)
        return m, report, "ros-bag"
    if g.topic is not None:
        raise InputError("a map topic is read from a ROS bag only", str(path))
    text, source = read_text(path, stdin_text)
    if not text.strip():
        raise InputError("file is empty", source)
    stem = Path(source).stem if source != "<stdin>" else "map"
    if Path(source).suffix.lower() == ".csv" or looks_like_segments_csv(text):
        return map_from_segments_csv(text, source, name=stem), None, "segments-csv"
    doc = load_yaml(text, source)
    if is_ros_map_document(doc):
        from localizer.io.rosgrid import import_ros_map_document

        base_dir = Path(source).parent if source != "<stdin>" else Path.cwd()
        m, report = import_ros_map_document(
            doc, source, base_dir, g.tolerance, min_cells=g.min_cells, inset=g.inset
        )
        return m, report, "ros-map"
    return map_from_dict(doc, source, default_name=stem), None, "yaml"


def load_map(path: str | Path, stdin_text: str | None = None, grid: GridImport | None = None) -> Map:
    """Read and validate a map in any supported form; see :func:`load_map_report`."""
    return load_map_report(path, stdin_text, grid)[0]


def parse_scan(
    text: str,
    source: str,
    defaults: BeamDefaults,
    *,
    index: int | None = None,
    time: float | None = None,
) -> Scan:
    """Parse a scan: a CARMEN log, JSON if it starts with ``{``, CSV otherwise.

    A text whose first line (after ``#`` comments and blank lines) begins with
    an upper-case record type followed by a space (``FLASER``, ``ROBOTLASER1``,
    ``PARAM``, ``ODOM``, ...) is a CARMEN log: ``index`` (0-based, among its
    laser records) or ``time`` (the nearest logger timestamp) selects the
    record, the first by default; see :mod:`localizer.io.carmen`.

    Examples
    --------
    >>> s = parse_scan("PARAM a 1 h 0\\nFLASER 2 1.5 2 0 0 0 0 0 0 1 h 1\\n", "t.log", BeamDefaults())
    >>> s.ranges.tolist()
    [1.5, 2.0]
    >>> parse_scan("range,angle_deg\\n1,0\\n", "s.csv", BeamDefaults(), index=3)
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: s.csv: a record index or time only selects a scan in a CARMEN log
    """
    if not text.strip():
        raise InputError("file is empty", source)
    if looks_like_carmen(text):
        from localizer.io.carmen import parse_carmen

        return parse_carmen(text, source, defaults, index=index, time=time)[0]
    if index is not None or time is not None:
        raise InputError("a record index or time only selects a scan in a CARMEN log", source)
    if text.lstrip().startswith(("{", "[")):
        return parse_scan_json(text, source, defaults)
    return parse_scan_csv(text, source, defaults)


def load_scan(
    path: str,
    defaults: BeamDefaults,
    stdin_text: str | None = None,
    *,
    index: int | None = None,
    time: float | None = None,
    topic: str | None = None,
    base_frame: str = "base_link",
) -> Scan:
    """Read a scan file (``-`` for standard input), or one scan of a ROS bag.

    A name ending in ``.gz`` is gunzipped first; a name ending in ``.log`` or
    ``.log.gz`` is read as a CARMEN log whatever its first line. ``index`` and
    ``time`` select a record of a CARMEN log (see :func:`parse_scan`) or a scan
    of a bag's LaserScan ``topic``, whose laser is mounted on ``base_frame``
    (see :func:`localizer.io.rosbag.read_scan`, which also gives its stamp and notes).
    """
    if stdin_text is None and is_bag(path):
        from localizer.io.rosbag import read_scan

        bag_scan = read_scan(path, defaults, topic=topic, index=index, time=time, base_frame=base_frame)
        assert bag_scan.scan is not None
        return bag_scan.scan
    if topic is not None:
        raise InputError("a topic only selects a scan in a ROS bag", str(path))
    name = str(path)
    if name != "-" and name.endswith(".gz"):
        text, source = read_gzip_text(name), name
    else:
        text, source = read_text(path, stdin_text)
    if name.endswith((".log", ".log.gz")):
        if not text.strip():
            raise InputError("file is empty", source)
        from localizer.io.carmen import parse_carmen

        return parse_carmen(text, source, defaults, index=index, time=time)[0]
    return parse_scan(text, source, defaults, index=index, time=time)


def load_sensor_layout(path: str, defaults: BeamDefaults, stdin_text: str | None = None) -> Scan:
    """Read a sensor layout: a scan file whose ranges are ignored, where a CSV may leave out ``range``.

    The layout CSV of the README (``x,y,angle_deg,beam_width_deg,sensor``) is one;
    any scan (CSV, JSON, a CARMEN log, a bag) serves as well.
    """
    name = str(path)
    if stdin_text is not None or not (is_bag(path) or name.endswith((".gz", ".log"))):
        text, source = read_text(path, stdin_text)
        if text.strip() and not looks_like_carmen(text) and not text.lstrip().startswith(("{", "[")):
            return parse_scan_csv(text, source, defaults, layout=True)
        return parse_scan(text, source, defaults)
    return load_scan(path, defaults)


@dataclass(frozen=True)
class TrackLog:
    """A log to track, recognised: its kind (one of :data:`TRACK_KINDS`) and, but for a bag, its text.

    Attributes
    ----------
    kind
        ``ros-bag``, ``carmen`` or ``bearings``.
    text
        The file's text (``None`` for a bag, which is read by its own reader).
    source
        The name for messages.
    """

    kind: str
    text: str | None
    source: str


def read_track_log(path: str, stdin_text: str | None = None) -> TrackLog:
    """Recognise and read a log to track (``-`` for standard input).

    A ROS bag (folder, ``.bag``, ``.db3``, ``.mcap``); a bearings file (CSV
    with a ``bearing_deg``/``bearing_rad`` column, or ``{"bearings": ...}``);
    otherwise a CARMEN log (``.gz`` gunzipped first; a name ending in ``.log``
    or ``.log.gz`` is one whatever its first line).

    Raises
    ------
    InputError
        If the file cannot be read or is none of these.
    """
    if stdin_text is None and is_bag(path):
        return TrackLog("ros-bag", None, str(path))
    name = str(path)
    if name != "-" and name.endswith(".gz"):
        text, source = read_gzip_text(name), name
    else:
        text, source = read_text(path, stdin_text)
    from localizer.io.bearinglog import looks_like_bearings

    if not name.endswith((".log", ".log.gz")) and looks_like_bearings(text):
        return TrackLog("bearings", text, source)
    if not looks_like_carmen(text) and not name.endswith((".log", ".log.gz")):
        raise InputError(
            "not a CARMEN log (ODOM and FLASER or ROBOTLASER1 records) nor a bearings file "
            "(scan, landmark, bearing_deg or bearing_rad, odom_x, odom_y, odom_theta)",
            source,
        )
    return TrackLog("carmen", text, source)
