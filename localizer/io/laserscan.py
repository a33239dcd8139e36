"""The rules of a ROS ``sensor_msgs/LaserScan``, shared by every reader of one.

A LaserScan gives ``angle_min``, ``angle_increment`` (either sign: a negative
increment sweeps clockwise), ``range_min``, ``range_max`` and the readings,
beam ``k`` at ``angle_min + k · angle_increment`` in the laser frame. Readings
keep their REP 117 meanings:

- ``+inf``, or a reading at or above ``range_max``: no return (the beam saw nothing);
- ``NaN``: an erroneous reading, dropped with a warning;
- ``-inf``, or a reading below ``range_min``: too close to measure, dropped with a warning.

These are the rules of every scan format (the CSV and ``{"beams": [...]}``
readers drop a NaN reading with the same warning). Angles are radians; a scan
whose beams span more than a turn is refused as written in degrees.
``angle_max`` may differ from ``angle_min + (n − 1) · angle_increment`` by one
increment either way (drivers round it differently); a count further off is refused.

``time_increment`` and ``scan_time`` are not used: a scan is taken as seen from
one pose, so the robot's motion during a sweep (a few centimetres at walking
speed for a 40 Hz laser) must fit within the range error bound.

The JSON reader (:mod:`localizer.io.scanfile`) and the bag reader
(:mod:`localizer.io.rosbag`) turn their input into plain numbers and call
:func:`laserscan_scan`, so that both apply the same checks with the same messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from localizer.core.limits import MAX_ANGLE, MAX_BEAMS, MAX_RANGE
from localizer.core.scan import BeamDefaults, RawBeam, Scan, build_scan
from localizer.errors import InputError


@dataclass(frozen=True)
class LaserMount:
    """Where a laser sits on the robot, in the plane.

    Attributes
    ----------
    x, y
        Position of the laser in the robot frame (m).
    yaw
        Direction of the laser's ``x`` axis in the robot frame (rad).
    mirrored
        Whether the laser is upside down (its ``y`` axis points to the robot's
        right): a beam at ``α`` in the laser frame is then at ``yaw − α``.
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    mirrored: bool = False

    def beam_angles(self, laser_angles: np.ndarray) -> np.ndarray:
        """Directions in the robot frame of beams at ``laser_angles`` in the laser frame.

        Examples
        --------
        >>> LaserMount(yaw=1.0, mirrored=True).beam_angles(np.array([0.25])).tolist()
        [0.75]
        """
        sign = -1.0 if self.mirrored else 1.0
        return self.yaw + sign * np.asarray(laser_angles, dtype=float)


def _finite(value: float, source: str, item: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{value!r} is not a finite number", source, item)
    return v


def laserscan_scan(
    angle_min: float,
    angle_increment: float,
    ranges: np.ndarray,
    source: str,
    defaults: BeamDefaults,
    *,
    range_min: float | None = 0.0,
    range_max: float | None = None,
    angle_max: float | None = None,
    mount: LaserMount | None = None,
    where: str = "",
) -> Scan:
    """The :class:`~localizer.core.scan.Scan` of one LaserScan, by the rules of the module notes.

    Parameters
    ----------
    angle_min, angle_increment
        First beam direction and the step between beams (rad, laser frame).
    ranges
        ``(n,)`` readings as floats (``nan``, ``±inf`` allowed).
    source
        The file (or bag and topic) for messages.
    defaults
        Range error and beam width for every beam.
    range_min, range_max
        Valid range interval; ``None`` for no ``range_max`` (every finite reading is a distance).
    angle_max
        When given, checked against the number of readings.
    mount
        The laser on the robot: its offset becomes every beam's mount, and beam
        directions are turned into the robot frame; ``None`` for the robot's centre.
    where
        Prefix of the item names in messages (``"scan 3: "``).

    Returns
    -------
    Scan
        Beams in the robot frame; dropped readings are in ``warnings``.

    Raises
    ------
    InputError
        For a bad header value or a reading that cannot be a range, naming it.

    Examples
    --------
    >>> s = laserscan_scan(0.0, -0.5, np.array([1.0, np.nan, 9.0, 0.01]), "l", BeamDefaults(),
    ...                    range_min=0.1, range_max=8.0)
    >>> s.ranges.tolist(), s.angles.tolist(), len(s.warnings)
    ([1.0, inf], [0.0, -1.0], 2)
    """
    angle_min = _finite(angle_min, source, f"{where}angle_min")
    inc = _finite(angle_increment, source, f"{where}angle_increment")
    values = np.asarray(ranges, dtype=float).reshape(-1)
    n = len(values)
    if n == 0:
        raise InputError("'ranges' must be a non-empty list", source, f"{where}ranges")
    if n > MAX_BEAMS:
        raise InputError(f"{n} readings: at most {MAX_BEAMS}", source, f"{where}ranges")
    range_min = 0.0 if range_min is None else _finite(range_min, source, f"{where}range_min")
    if range_max is not None:
        range_max = _finite(range_max, source, f"{where}range_max")
    if range_min < 0:
        raise InputError(f"{range_min!r} is negative", source, f"{where}range_min")
    if range_max is not None and range_max <= range_min:
        raise InputError("range_max must exceed range_min", source, f"{where}range_max")
    if inc == 0:
        raise InputError("angle_increment is zero", source, f"{where}angle_increment")
    if abs(inc) > 2 * math.pi:
        raise InputError(f"{inc!r} rad is more than a turn", source, f"{where}angle_increment")
    last = angle_min + (n - 1) * inc
    span = abs(angle_max - angle_min) if angle_max is not None and math.isfinite(angle_max) else 0.0
    if max(abs(last - angle_min), span) > 2 * math.pi + 1e-6:
        raise InputError(
            f"beam angles span {max(abs(last - angle_min), span):.4g} rad, more than a turn: in degrees? "
            "(a LaserScan gives radians)",
            source,
            f"{where}angle_increment",
        )
    if max(abs(angle_min), abs(last)) > MAX_ANGLE:
        raise InputError(
            f"beam angles reach {max(abs(angle_min), abs(last)):.3g} rad", source, f"{where}angle_min"
        )
    if angle_max is not None:
        angle_max = _finite(angle_max, source, f"{where}angle_max")
        count = (angle_max - angle_min) / inc + 1
        expected = round(count) if abs(count) <= 2 * MAX_BEAMS else f"{count:.3g}"
        if isinstance(expected, str) or abs(expected - n) > 1:
            raise InputError(
                f"{n} ranges, but angle_min/angle_max/angle_increment give {expected}",
                source,
                f"{where}ranges",
            )
    mount = mount or LaserMount()
    laser_angles = angle_min + np.arange(n) * inc
    robot_angles = mount.beam_angles(laser_angles)
    beams, warnings = [], []
    for k in range(n):
        r = float(values[k])
        item = f"{where}ranges[{k}]"
        if math.isnan(r):
            warnings.append(f"{source}: {item}: NaN reading dropped (REP 117: erroneous)")
            continue
        if r == -math.inf or (math.isfinite(r) and r < range_min):
            warnings.append(f"{source}: {item}: reading below range_min dropped")
            continue
        if math.isfinite(r) and r > MAX_RANGE and (range_max is None or r < range_max):
            raise InputError(f"{r!r} is too large for a range in metres", source, item)
        beams.append(RawBeam(range=r, angle=float(robot_angles[k]), x=mount.x, y=mount.y))
    if not beams:
        raise InputError("no valid readings", source, f"{where}ranges")
    return build_scan(beams, defaults, range_max=range_max, warnings=warnings)
