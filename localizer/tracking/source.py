"""Sources of tracking steps: a scan, the odometry since the previous scan, a time, a logged pose.

The observer consumes any iterable of :class:`TrackStep`; :func:`carmen_steps`
reads them from a CARMEN log, :func:`bag_steps` from a ROS bag (a LaserScan
topic and an Odometry topic).

Odometry of a CARMEN log: between two laser records the ``ODOM x y theta …``
records are the robot's odometry. The increment from laser record ``k`` to
``k + 1`` is the last ``ODOM`` before record ``k + 1``, taken relative to
the odometry pose of record ``k`` (a ``FLASER``'s ``odom_x odom_y odom_theta``,
a ``ROBOTLASER1``'s laser pose). In the corrected Radish logs the odometry is
re-anchored to the corrected pose at each ``FLASER``, so that reference is the
corrected pose (METHOD.md §4). Without an ``ODOM`` in between, the odometry
poses of the two laser records give the increment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.scan import BeamDefaults, Scan
from localizer.core.selection import ScanSelection
from localizer.errors import InputError
from localizer.io import carmen, rosbag
from localizer.tracking.odometry import OdometryStep, relative_pose
from localizer.tracking.sightings import LandmarkSightings

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class TrackStep:
    """One step of a run: what the observer needs, and the logged pose for checks.

    Attributes
    ----------
    index
        The scan's index in its source (0-based laser record).
    t
        Time stamp (s).
    observation
        The readings: a range scan, or landmark sightings.
    odometry
        The increments since the previous step, in order (several when scans
        are skipped; empty for the first step).
    truth
        A logged reference pose, when the source has one.
    name
        The step's id in its source when it has one besides its index (a bearings file's ``scan``).
    """

    index: int
    t: float
    observation: Scan | LandmarkSightings
    odometry: tuple[OdometryStep, ...]
    truth: Pose | None = None
    name: str | None = None

    @property
    def scan(self) -> Scan | LandmarkSightings:
        """The observation (the name of range logs)."""
        return self.observation


def _pose_tokens(tokens: list[str], at: int, source: str, item: str) -> Pose:
    try:
        v = [float(t) for t in tokens[at : at + 3]]
    except ValueError:
        raise InputError("odometry pose is not three numbers", source, item) from None
    if len(v) != 3 or not all(math.isfinite(a) for a in v):
        raise InputError("odometry pose must be three finite numbers", source, item)
    return v[0], v[1], v[2]


def _odometry_lines(text: str, source: str) -> tuple[list[int], list[Pose], dict[int, Pose]]:
    """Line numbers and poses of the ``ODOM`` records; odometry poses of the laser records by line."""
    lines, poses, laser_odom = [], [], {}
    for k, line in enumerate(text.splitlines()):
        if line.startswith("ODOM"):
            tokens = line.split()
            if len(tokens) < 4:
                raise InputError("ODOM record needs x y theta", source, f"line {k + 1}")
            lines.append(k + 1)
            poses.append(_pose_tokens(tokens, 1, source, f"line {k + 1}"))
        elif line.startswith("FLASER"):
            tokens = line.split()
            n = int(tokens[1]) if len(tokens) > 1 and tokens[1].isdigit() else -1
            if n >= 0 and len(tokens) == n + 11:
                laser_odom[k + 1] = _pose_tokens(tokens, 5 + n, source, f"line {k + 1}")
    return lines, poses, laser_odom


def carmen_steps(
    text: str,
    source: str,
    defaults: BeamDefaults,
    selection: ScanSelection | None = None,
    range_max: float | None = None,
) -> list[TrackStep]:
    """The selected steps of a CARMEN log, all read before any is used (bad input fails first).

    Raises
    ------
    InputError
        For a malformed record (naming its line), an empty selection, or a log without laser records.
    """
    log = carmen.read_carmen_log(text, source)
    records = log.records
    if range_max is None:
        # The log's own no-return threshold, as read for one record.
        range_max = carmen.parse_carmen(text, source, defaults, index=0)[0].range_max
    odo_lines, odo_poses, laser_odom = _odometry_lines(text, source)
    odo_line_arr = np.array(odo_lines, dtype=np.int64)
    reference = [laser_odom.get(r.line, r.pose) for r in records]

    def increment(k: int) -> OdometryStep:
        """From record ``k`` to record ``k + 1``."""
        lo, hi = records[k].line, records[k + 1].line
        j = int(np.searchsorted(odo_line_arr, hi)) - 1
        if j >= 0 and odo_line_arr[j] > lo:
            return relative_pose(reference[k], odo_poses[j])
        return relative_pose(reference[k], reference[k + 1])

    chosen = list((selection or ScanSelection()).indices(len(records)))
    if not chosen:
        raise InputError(f"the scan selection is empty: the log has {len(records)} laser records", source)

    steps, prev = [], None
    for k in chosen:
        rec = records[k]
        odometry = () if prev is None else tuple(increment(i) for i in range(prev, k))
        scan = carmen.record_to_scan(rec, defaults, source, range_max)
        steps.append(TrackStep(k, rec.timestamp, scan, odometry, rec.pose))
        prev = k
    return steps


def odometry_at(stamps_ns: np.ndarray, poses: np.ndarray, stamp_ns: int) -> Pose:
    """The odometry pose at ``stamp_ns``, interpolated between the two messages around it.

    Before the first message or after the last, the nearest one; the heading
    is interpolated along the shorter arc.

    Examples
    --------
    >>> s = np.array([0, 10]); p = np.array([[0.0, 0.0, 3.0], [1.0, 2.0, -3.0]])
    >>> [round(v, 6) for v in odometry_at(s, p, 5)]
    [0.5, 1.0, 3.141593]
    """
    j = int(np.searchsorted(stamps_ns, stamp_ns, side="right"))
    if j == 0 or j == len(stamps_ns):
        x, y, th = poses[0 if j == 0 else -1]
        return float(x), float(y), float(th)
    t0, t1 = int(stamps_ns[j - 1]), int(stamps_ns[j])
    a, b = poses[j - 1], poses[j]
    w = 0.0 if t1 == t0 else (stamp_ns - t0) / (t1 - t0)
    turn = math.remainder(float(b[2] - a[2]), 2 * math.pi)
    heading = math.remainder(float(a[2]) + w * turn, 2 * math.pi)
    return float(a[0] + w * (b[0] - a[0])), float(a[1] + w * (b[1] - a[1])), heading


def bag_steps(
    path: str,
    defaults: BeamDefaults,
    selection: ScanSelection | None = None,
    *,
    topic: str | None = None,
    odom_topic: str = "/odom",
    base_frame: str = "base_link",
) -> tuple[list[TrackStep], tuple[str, ...]]:
    """The selected steps of a ROS bag: each scan with the odometry increments since the previous one.

    The odometry pose of a scan is interpolated at its stamp between the two
    odometry messages around it; the increment between two scans is the
    second pose relative to the first, in the robot frame at the first (one
    increment per pair of consecutive scans, so a subset chains them as for a
    CARMEN log). Bags carry no reference pose: ``truth`` is ``None``.

    Returns
    -------
    steps, notes
        The steps, and what the reader noted about the laser's mount (one line each).

    Raises
    ------
    InputError
        For a bag, topic or message that cannot be read, or an empty selection.
    """
    odo = rosbag.read_odometry(path, odom_topic)
    scans = list(rosbag.iter_scans(path, defaults, topic=topic, base_frame=base_frame))
    chosen = list((selection or ScanSelection()).indices(len(scans)))
    if not chosen:
        raise InputError(f"the scan selection is empty: the bag has {len(scans)} scans", str(path))
    at = [odometry_at(odo.stamps_ns, odo.poses, s.stamp_ns) for s in scans]
    steps, prev = [], None
    for k in chosen:
        s = scans[k]
        assert s.scan is not None  # iter_scans raises on a bad scan unless told to go on
        odometry = () if prev is None else tuple(relative_pose(at[i], at[i + 1]) for i in range(prev, k))
        steps.append(TrackStep(k, s.stamp_ns * 1e-9, s.scan, odometry, None))
        prev = k
    return steps, scans[0].notes
