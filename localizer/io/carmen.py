"""Laser scans from CARMEN log files (``FLASER`` and ``ROBOTLASER1`` records).

A CARMEN log is a text file of records, one per line, the first word naming
the type. Two laser records are read; every other type (``PARAM``, ``ODOM``,
``SYNC``, ...) and ``#`` comments are skipped::

    FLASER n r_0 … r_{n-1} x y theta odom_x odom_y odom_theta ipc_t host logger_t
    ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode
                n r_0 … r_{n-1} m v_0 … v_{m-1} laser_x laser_y laser_theta
                robot_x robot_y robot_theta tv rv forward_safety side_safety
                turn_axis ipc_t host logger_t

Ranges are metres; ``x y theta`` is the laser pose. A ``FLASER`` record does
not state its beam directions: they span 180°, the first at −90° (robot
frame, anticlockwise), ``180°/n`` apart for an even ``n`` (180 beams: 1°,
360 beams: 0.5°) and ``180°/(n−1)`` apart for an odd ``n`` (181 beams: 1°,
361 beams: 0.5°, the last at +90°). A ``ROBOTLASER1`` record states them.

Maximum-range readings (no echo) become "no return" (``inf``): a reading at
or above ``range_max`` when given; otherwise, for ``FLASER`` records, at or
above the log's ``PARAM robot_front_laser_max`` when the log sets it, else at
or above the largest reading of the log when that is a saturation value (a
multiple of 10 m, such as the 50 m of the ACES log, or one of the SICK
``2^k − 1`` codes 8.191, 16.383, 32.767 and 81.91 m); otherwise no reading is
taken as a maximum. ``ROBOTLASER1`` records carry their own ``max_range``.
Readings that are not positive, or ``nan``, are dropped with a warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.limits import MAX_ANGLE, MAX_BEAMS, MAX_RANGE
from localizer.core.scan import BeamDefaults, RawBeam, Scan, build_scan
from localizer.errors import InputError

LASER_RECORDS = ("FLASER", "ROBOTLASER1")
_SATURATION_CODES = (8.191, 16.383, 32.767, 81.91)


@dataclass(frozen=True)
class LaserRecord:
    """One laser record of a CARMEN log.

    Attributes
    ----------
    line
        1-based line number in the log.
    kind
        ``"FLASER"`` or ``"ROBOTLASER1"``.
    ranges
        ``(n,)`` readings as logged (m).
    angles
        ``(n,)`` beam directions in the laser frame (rad).
    pose
        The logged laser pose ``(x, y, theta)``.
    timestamp
        The logger timestamp (s).
    max_range
        The record's own maximum range (``ROBOTLASER1`` only).
    """

    line: int
    kind: str
    ranges: np.ndarray
    angles: np.ndarray
    pose: tuple[float, float, float]
    timestamp: float
    max_range: float | None = None


@dataclass(frozen=True)
class CarmenLog:
    """The laser records of a log and the parameters that matter for them.

    Attributes
    ----------
    records
        The ``FLASER`` records if the log has any, else its ``ROBOTLASER1``
        records, in file order.
    front_laser_max
        ``PARAM robot_front_laser_max``, when the log sets it.
    """

    records: tuple[LaserRecord, ...]
    front_laser_max: float | None = None


def flaser_angles(n: int) -> np.ndarray:
    """Beam directions of an ``n``-beam ``FLASER`` record (rad).

    Examples
    --------
    >>> [round(float(np.degrees(a)), 6) for a in flaser_angles(180)[[0, 1, -1]]]
    [-90.0, -89.0, 89.0]
    >>> [round(float(np.degrees(a)), 6) for a in flaser_angles(361)[[0, 1, -1]]]
    [-90.0, -89.5, 90.0]
    """
    if n == 1:
        return np.array([-math.pi / 2])
    step = math.pi / (n - 1) if n % 2 else math.pi / n
    return -math.pi / 2 + step * np.arange(n)


def _numbers(tokens: list[str], source: str, item: str, what: str) -> np.ndarray:
    try:
        return np.array(tokens, dtype=float)
    except ValueError:
        bad = next(t for t in tokens if not _is_number(t))
        raise InputError(f"{what} {bad!r} is not a number", source, item) from None


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _count(token: str, source: str, item: str, what: str) -> int:
    try:
        value = int(token)
    except ValueError:
        raise InputError(f"{what} {token!r} is not a whole number", source, item) from None
    if not 0 < value <= MAX_BEAMS:
        raise InputError(f"{what} {value} is out of range", source, item)
    return value


def _finite(values: np.ndarray, source: str, item: str, what: str) -> None:
    if not np.isfinite(values).all():
        raise InputError(f"{what} must be finite numbers", source, item)


def _flaser(tokens: list[str], lineno: int, source: str) -> LaserRecord:
    item = f"line {lineno}"
    if len(tokens) < 2:
        raise InputError("FLASER without a number of readings", source, item)
    n = _count(tokens[1], source, item, "number of readings")
    expected = n + 11
    if len(tokens) != expected:
        raise InputError(
            f"FLASER with {n} readings needs {expected} fields "
            "(n, readings, x y theta, odometry, ipc time, host, logger time), "
            f"found {len(tokens)}",
            source,
            item,
        )
    ranges = _numbers(tokens[2 : 2 + n], source, item, "reading")
    pose = _numbers(tokens[2 + n : 5 + n], source, item, "pose value")
    _finite(pose, source, item, "the pose")
    stamp = _numbers([tokens[-1]], source, item, "logger time")
    _finite(stamp, source, item, "the logger time")
    return LaserRecord(
        line=lineno,
        kind="FLASER",
        ranges=ranges,
        angles=flaser_angles(n),
        pose=(float(pose[0]), float(pose[1]), float(pose[2])),
        timestamp=float(stamp[0]),
    )


def _robotlaser(tokens: list[str], lineno: int, source: str) -> LaserRecord:
    item = f"line {lineno}"
    if len(tokens) < 10:
        raise InputError("ROBOTLASER1 record is too short", source, item)
    head = _numbers(tokens[2:6], source, item, "laser setting")
    _finite(head, source, item, "start angle, field of view, resolution and max range")
    start, _fov, resolution, max_range = (float(v) for v in head)
    if abs(start) > MAX_ANGLE or abs(resolution) > 2 * math.pi:
        raise InputError("start angle or resolution is out of range (radians expected)", source, item)
    n = _count(tokens[8], source, item, "number of readings")
    if len(tokens) < 10 + n:
        raise InputError(f"ROBOTLASER1 announces {n} readings, found fewer", source, item)
    ranges = _numbers(tokens[9 : 9 + n], source, item, "reading")
    try:
        m = int(tokens[9 + n])
    except ValueError:
        raise InputError(
            f"number of remissions {tokens[9 + n]!r} is not a whole number", source, item
        ) from None
    expected = 10 + n + m + 14
    if m < 0 or len(tokens) != expected:
        raise InputError(
            f"ROBOTLASER1 with {n} readings and {m} remissions needs {expected} fields, found {len(tokens)}",
            source,
            item,
        )
    tail = 10 + n + m
    pose = _numbers(tokens[tail : tail + 3], source, item, "pose value")
    _finite(pose, source, item, "the laser pose")
    stamp = _numbers([tokens[-1]], source, item, "logger time")
    _finite(stamp, source, item, "the logger time")
    return LaserRecord(
        line=lineno,
        kind="ROBOTLASER1",
        ranges=ranges,
        angles=start + resolution * np.arange(n),
        pose=(float(pose[0]), float(pose[1]), float(pose[2])),
        timestamp=float(stamp[0]),
        max_range=max_range if max_range > 0 else None,
    )


def read_carmen_log(text: str, source: str) -> CarmenLog:
    """Parse the laser records of a CARMEN log.

    Raises
    ------
    InputError
        For a malformed laser record (naming its line), or a log without any.

    Examples
    --------
    >>> log = read_carmen_log("# hi\\nODOM 0 0 0 0 0 0 1.0 h 1.0\\n"
    ...                       "FLASER 3 1.0 2.0 50 0.5 0.2 0.1 0 0 0 2.0 h 2.5\\n", "t.log")
    >>> r = log.records[0]
    >>> r.line, r.ranges.tolist(), r.pose, r.timestamp
    (3, [1.0, 2.0, 50.0], (0.5, 0.2, 0.1), 2.5)
    """
    flaser: list[tuple[int, list[str]]] = []
    robotlaser: list[tuple[int, list[str]]] = []
    front_laser_max = None
    for k, line in enumerate(text.splitlines()):
        if not line.startswith(("FLASER", "ROBOTLASER1", "PARAM")):
            continue  # every other record type, comments and blank lines
        tokens = line.split()
        if tokens[0] == "FLASER":
            flaser.append((k + 1, tokens))
        elif tokens[0] == "ROBOTLASER1":
            robotlaser.append((k + 1, tokens))
        elif tokens[0] == "PARAM" and len(tokens) >= 3 and tokens[1] == "robot_front_laser_max":
            value = float(tokens[2]) if _is_number(tokens[2]) else math.nan
            if not (math.isfinite(value) and value > 0):
                raise InputError(
                    f"robot_front_laser_max {tokens[2]!r} is not a positive number", source, f"line {k + 1}"
                )
            front_laser_max = value
    if flaser:
        records = tuple(_flaser(tokens, lineno, source) for lineno, tokens in flaser)
    elif robotlaser:
        records = tuple(_robotlaser(tokens, lineno, source) for lineno, tokens in robotlaser)
    else:
        raise InputError("no FLASER or ROBOTLASER1 record in this CARMEN log", source)
    return CarmenLog(records=records, front_laser_max=front_laser_max)


def _saturation(log: CarmenLog) -> float | None:
    """The no-return threshold the log implies for its FLASER records, if any."""
    if log.front_laser_max is not None:
        return log.front_laser_max
    finite = [r.ranges[np.isfinite(r.ranges)] for r in log.records]
    top = max((float(f.max()) for f in finite if f.size), default=-math.inf)
    if not math.isfinite(top):
        return None
    if top >= 10 and abs(top / 10 - round(top / 10)) < 1e-9:
        return top
    if any(abs(top - code) < 1e-9 for code in _SATURATION_CODES):
        return top
    return None


def select_record(
    log: CarmenLog, source: str, index: int | None = None, time: float | None = None
) -> LaserRecord:
    """The record at ``index`` (0-based), or the one logged nearest ``time``; the first by default."""
    records = log.records
    kind = records[0].kind
    if index is not None and time is not None:
        raise InputError("give a record index or a time, not both", source)
    if time is not None:
        if not math.isfinite(time):
            raise InputError(f"time {time!r} is not a finite number", source)
        stamps = np.array([r.timestamp for r in records])
        return records[int(np.argmin(np.abs(stamps - time)))]
    k = 0 if index is None else index
    if not 0 <= k < len(records):
        raise InputError(
            f"record index {k} is out of range: the log has {len(records)} {kind} records "
            f"(0 to {len(records) - 1})",
            source,
        )
    return records[k]


def record_to_scan(
    record: LaserRecord,
    defaults: BeamDefaults,
    source: str,
    range_max: float | None,
) -> Scan:
    """Build a :class:`Scan` of one record; readings at or above ``range_max`` are no return."""
    beams: list[RawBeam] = []
    warnings: list[str] = []
    for k in range(len(record.ranges)):
        r = float(record.ranges[k])
        too_far = math.isfinite(r) and r > MAX_RANGE and (range_max is None or r < range_max)
        if math.isnan(r) or r <= 0 or too_far:
            warnings.append(f"{source}: line {record.line}: reading {k} ({r:g}) dropped: not a distance")
            continue
        beams.append(RawBeam(range=r, angle=float(record.angles[k]), sensor=f"beam{k}"))
    if not beams:
        raise InputError("no valid reading in this record", source, f"line {record.line}")
    return build_scan(beams, defaults, range_max=range_max, warnings=warnings)


def parse_carmen(
    text: str,
    source: str,
    defaults: BeamDefaults,
    index: int | None = None,
    time: float | None = None,
    range_max: float | None = None,
) -> tuple[Scan, tuple[float, float, float]]:
    """One laser scan of a CARMEN log, with the pose logged with it.

    Parameters
    ----------
    text
        The log.
    source
        File name for messages.
    defaults
        Per-beam values the log does not give (range error, beam width).
    index
        0-based position of the record among the log's ``FLASER`` records
        (its ``ROBOTLASER1`` records if it has no ``FLASER``).
    time
        Instead of ``index``: the record whose logger timestamp is nearest.
    range_max
        Readings at or above it are "no return"; ``None`` for the log's own
        maximum (see the module notes).

    Returns
    -------
    scan, pose
        The scan (beam directions in the laser frame) and the logged laser pose ``(x, y, theta)``.

    Raises
    ------
    InputError
        For a malformed laser record, an index out of range, or a bad ``range_max``.

    Examples
    --------
    >>> text = "FLASER 4 1.5 50 2.25 0 1 2 0.5 1 2 0.5 10.0 host 10.0\\n"
    >>> scan, pose = parse_carmen(text, "t.log", BeamDefaults())
    >>> scan.ranges.tolist(), np.degrees(scan.angles).round(6).tolist(), pose, len(scan.warnings)
    ([1.5, inf, 2.25], [-90.0, -45.0, 0.0], (1.0, 2.0, 0.5), 1)
    """
    if range_max is not None and not (math.isfinite(range_max) and range_max > 0):
        raise InputError(f"range_max {range_max!r} must be a positive number of metres", source)
    log = read_carmen_log(text, source)
    record = select_record(log, source, index, time)
    if range_max is None:
        range_max = record.max_range if record.kind == "ROBOTLASER1" else _saturation(log)
    return record_to_scan(record, defaults, source, range_max), record.pose
