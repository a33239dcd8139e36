"""Range scans: the beam list of SPEC.md from CSV, JSON or a ROS LaserScan.

Every beam carries its own mount, direction, range, error bound and aperture;
columns a file leaves out take the defaults the caller passes (the CLI's
``--range-error`` and ``--beam-width``).

Readings follow REP 117 in every format, as :mod:`localizer.io.laserscan`
states once: ``inf`` is no return, ``nan`` an erroneous reading, dropped with a
warning. An empty ``range`` cell (or ``null`` in a beam object) is no return too.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from localizer.core.limits import MAX_ANGLE, MAX_BEAMS, MAX_MOUNT, MAX_RANGE
from localizer.core.scan import BeamDefaults, RawBeam, Scan, build_scan
from localizer.errors import InputError, short

_CSV_COLUMNS = {
    "range",
    "angle_deg",
    "angle_rad",
    "x",
    "y",
    "beam_width_deg",
    "beam_width_rad",
    "range_error",
    "sensor",
}


def _field_number(text: Any, source: str, item: str, name: str, allow_missing: bool) -> float | None:
    if text is None or (isinstance(text, str) and text.strip() == ""):
        if allow_missing:
            return None
        raise InputError(f"{name} is missing", source, item)
    if isinstance(text, bool):
        raise InputError(f"{name} {text!r} is not a number", source, item)
    try:
        value = float(text)
    except OverflowError:  # an integer beyond the float range
        value = math.inf if text > 0 else -math.inf
    except (TypeError, ValueError):
        raise InputError(f"{name} {short(text)} is not a number", source, item) from None
    return value


def _check_beam(raw: dict[str, Any], source: str, item: str) -> RawBeam | str:
    """Validate one beam record (CSV row or JSON object) into a :class:`RawBeam`.

    A NaN reading (REP 117: erroneous) gives the warning that drops it instead.
    """
    if "range" not in raw:
        raise InputError("range is missing", source, item)
    rng = _field_number(raw.get("range"), source, item, "range", allow_missing=True)
    if rng is not None and math.isnan(rng):
        return f"{source}: {item}: NaN reading dropped (REP 117: erroneous; inf means no return)"
    rng = math.inf if rng is None else rng
    if rng < 0:
        raise InputError(f"range {short(raw['range'])} is negative", source, item)
    if math.isfinite(rng) and rng > MAX_RANGE:
        raise InputError(f"range {short(raw['range'])} is too large", source, item)
    has_deg, has_rad = raw.get("angle_deg") is not None, raw.get("angle_rad") is not None
    if has_deg == has_rad:
        raise InputError("give exactly one of angle_deg and angle_rad", source, item)
    key = "angle_deg" if has_deg else "angle_rad"
    angle = _field_number(raw[key], source, item, key, allow_missing=False)
    assert angle is not None
    if not math.isfinite(angle) or abs(angle) > MAX_ANGLE:
        raise InputError(f"{key} {short(raw[key])} is not a finite angle", source, item)
    angle = math.radians(angle) if has_deg else angle
    values: dict[str, float | None] = {}
    for name in ("x", "y", "range_error", "beam_width_deg", "beam_width_rad"):
        v = _field_number(raw.get(name), source, item, name, allow_missing=True)
        if v is not None and not math.isfinite(v):
            raise InputError(f"{name} {short(raw[name])} is not a finite number", source, item)
        limit = MAX_MOUNT if name in ("x", "y") else MAX_RANGE
        if v is not None and abs(v) > limit:
            raise InputError(f"{name} {short(raw[name])} is out of range (at most {limit:g})", source, item)
        values[name] = v
    if values["beam_width_deg"] is not None and values["beam_width_rad"] is not None:
        raise InputError("give at most one of beam_width_deg and beam_width_rad", source, item)
    width = values["beam_width_rad"]
    if values["beam_width_deg"] is not None:
        width = math.radians(values["beam_width_deg"])
    if width is not None and not 0 <= width < math.pi:
        raise InputError("beam width must be in [0, 180) degrees", source, item)
    if values["range_error"] is not None and values["range_error"] < 0:
        raise InputError(f"range_error {short(raw['range_error'])} is negative", source, item)
    sensor = raw.get("sensor")
    if isinstance(sensor, (dict, list)):
        raise InputError("sensor must be a name", source, item)
    return RawBeam(
        range=rng,
        angle=angle,
        x=values["x"] or 0.0,
        y=values["y"] or 0.0,
        beam_width=width,
        range_error=values["range_error"],
        sensor=None if sensor is None or sensor == "" else str(sensor),
    )


def read_csv_rows(text: str, source: str, max_rows: int | None = None) -> list[tuple[int, list[str]]]:
    """Non-blank CSV records with their physical line numbers; ``#`` lines are comments.

    With ``max_rows``, a file of more records (header included) is refused as
    soon as that is known.

    Examples
    --------
    >>> read_csv_rows("a,b\\n\\n# note\\n1,2\\n", "f.csv")
    [(1, ['a', 'b']), (4, ['1', '2'])]
    """
    reader = csv.reader(io.StringIO(text))
    rows: list[tuple[int, list[str]]] = []
    start = 1
    try:
        for row in reader:
            if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#"):
                rows.append((start, row))
                if max_rows is not None and len(rows) > max_rows:
                    raise InputError(f"more than {max_rows - 1} beams", source, f"line {start}")
            start = reader.line_num + 1
    except csv.Error as exc:
        raise InputError(f"not valid CSV ({exc})", source, f"line {reader.line_num}") from None
    return rows


def check_csv_header(
    header: list[str], known: Sequence[str], required: str, one_of: tuple[str, str], source: str, where: str
) -> None:
    """Refuse a CSV header with an unknown or repeated column, or without the columns it needs.

    ``known`` is listed in messages in the order given; ``required`` must be
    present, and at least one of ``one_of``.

    Examples
    --------
    >>> angles = ("angle_deg", "angle_rad")
    >>> check_csv_header(["range", "angle_deg"], ["angle_deg", "range"], "range", angles, "s", "line 1")
    >>> check_csv_header(["range"], ["range"], "range", angles, "s", "line 1")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: s: line 1: column angle_deg or angle_rad is required
    """
    for h in header:
        if h not in known:
            raise InputError(f"unknown column {h!r} (known: {', '.join(known)})", source, where)
    if len(set(header)) != len(header):
        raise InputError("a column name is repeated", source, where)
    if required not in header:
        raise InputError(f"column {required!r} is required", source, where)
    if one_of[0] not in header and one_of[1] not in header:
        raise InputError(f"column {one_of[0]} or {one_of[1]} is required", source, where)


def _collect(
    records: list[tuple[str, dict[str, Any]]], source: str, defaults: BeamDefaults, empty: str
) -> Scan:
    """The scan of checked beam records ``(item, fields)``: NaN readings dropped, degrees checked."""
    beams: list[RawBeam] = []
    warnings: list[str] = []
    for k, (item, raw) in enumerate(records):
        beam = _check_beam(raw, source, item)
        if isinstance(beam, str):
            warnings.append(beam)
            continue
        # A beam keeps the name of its place in the file when an earlier one is dropped.
        beam.sensor = f"beam{k}" if beam.sensor is None else beam.sensor
        beams.append(beam)
    if not beams:
        raise InputError(empty, source)
    degrees = [float(raw["angle_deg"]) for _, raw in records if raw.get("angle_deg") not in (None, "")]
    return build_scan(beams, defaults, warnings=warnings, notes=degrees_note(degrees, source))


def degrees_note(angles_deg: list[float], source: str) -> list[str]:
    """A warning when ``angle_deg`` values look like radians: all within ±π over a wide field.

    Examples
    --------
    >>> degrees_note([-1.5, 0.0, 1.5], "s.csv")
    [...radians? write the column as angle_rad']
    >>> degrees_note([-90.0, 0.0, 90.0], "s.csv"), degrees_note([-0.5, 0.0, 0.5], "s.csv")
    ([], [])
    """
    if len(angles_deg) < 3:
        return []
    lo, hi = min(angles_deg), max(angles_deg)
    # Read as radians, the values would span more than a quarter turn; read as degrees
    # (as the column says) the whole scan would fit in a few degrees.
    if max(abs(lo), abs(hi)) <= math.pi + 1e-6 and hi - lo >= math.pi / 2:
        return [
            f"{source}: angle_deg: every value lies within ±{math.pi:.4f} ({lo:g} to {hi:g}): "
            "radians? write the column as angle_rad"
        ]
    return []


def parse_scan_csv(text: str, source: str, defaults: BeamDefaults, *, layout: bool = False) -> Scan:
    """Parse the CSV beam list of SPEC.md.

    With ``layout``, the file is a sensor layout: the ``range`` column may be
    left out (every beam then reads no return).

    Examples
    --------
    >>> s = parse_scan_csv("range,angle_deg\\n1.5,90\\n,0\\ninf,10\\nnan,20\\n", "s.csv", BeamDefaults())
    >>> s.ranges.tolist(), round(float(s.angles[0]), 4), round(float(s.range_errors[0]), 4)
    ([1.5, inf, inf], 1.5708, 0.03)
    >>> s.warnings
    ('s.csv: line 5: NaN reading dropped (REP 117: erroneous; inf means no return)',)
    >>> parse_scan_csv("range,angle\\n1,2\\n", "s.csv", BeamDefaults())
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: s.csv: line 1: unknown column 'angle' (known: angle_deg, ...)
    """
    rows = read_csv_rows(text, source, max_rows=MAX_BEAMS + 1)
    if not rows:
        raise InputError("file is empty", source)
    header_line, header = rows[0][0], [h.strip() for h in rows[0][1]]
    no_range = layout and "range" not in header
    check_csv_header(
        [*header, "range"] if no_range else header,
        sorted(_CSV_COLUMNS),
        "range",
        ("angle_deg", "angle_rad"),
        source,
        f"line {header_line}",
    )
    records = []
    for lineno, row in rows[1:]:
        item = f"line {lineno}"
        if len(row) != len(header):
            raise InputError(f"{len(row)} fields, header has {len(header)}", source, item)
        raw = dict(zip(header, (c.strip() for c in row), strict=True))
        if no_range:
            raw["range"] = ""
        records.append((item, raw))
    if not records:
        raise InputError("no beams (only a header)", source)
    return _collect(records, source, defaults, "no valid readings (every range is NaN)")


def _laserscan(doc: dict[str, Any], source: str, defaults: BeamDefaults) -> Scan:
    """A LaserScan-shaped JSON object: its values checked here, its rules in :mod:`localizer.io.laserscan`."""
    for key in ("angle_min", "angle_increment", "ranges"):
        if key not in doc:
            raise InputError(f"LaserScan field {key!r} is missing", source)
    header = {
        key: _json_number(doc, key, source)
        for key in ("angle_min", "angle_increment", "range_min", "range_max", "angle_max")
        if key in doc
    }
    ranges = doc["ranges"]
    if not isinstance(ranges, list) or not ranges:
        raise InputError("'ranges' must be a non-empty list", source, "ranges")
    if len(ranges) > MAX_BEAMS:
        raise InputError(f"{len(ranges)} readings: at most {MAX_BEAMS}", source, "ranges")
    values = np.empty(len(ranges))
    for k, r in enumerate(ranges):
        if r is None:
            r = math.nan
        if isinstance(r, str) and r.strip().lower() in ("inf", "+inf", "infinity", "-inf", "nan"):
            r = float(r)
        if isinstance(r, bool) or not isinstance(r, (int, float)):
            raise InputError(f"{short(r)} is not a number", source, f"ranges[{k}]")
        if isinstance(r, int) and abs(r) > MAX_RANGE:  # an integer reading, maybe beyond floats
            r = 2 * MAX_RANGE if r > 0 else -2 * MAX_RANGE
        values[k] = float(r)
    from localizer.io.laserscan import laserscan_scan  # only LaserScan-shaped scans need it

    return laserscan_scan(
        header["angle_min"],
        header["angle_increment"],
        values,
        source,
        defaults,
        range_min=header.get("range_min", 0.0),
        range_max=header.get("range_max"),
        angle_max=header.get("angle_max"),
    )


def _json_number(doc: dict[str, Any], key: str, source: str) -> float:
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(_as_float(v)):
        raise InputError(f"{short(v)} is not a finite number", source, key)
    return float(v)


def _as_float(v: int | float) -> float:
    """``float(v)``, infinite for an integer beyond the float range."""
    try:
        return float(v)
    except OverflowError:
        return math.inf


def _json_kind(doc: Any) -> str:
    """What a JSON value is, for messages: ``a list``, ``a number``, ..."""
    kinds = {list: "a list", str: "a string", bool: "true or false", type(None): "null"}
    return kinds.get(type(doc), "a number")


def parse_scan_json(text: str, source: str, defaults: BeamDefaults) -> Scan:
    """Parse ``{"beams": [...]}`` or a ROS ``sensor_msgs/LaserScan``-shaped object.

    Examples
    --------
    >>> s = parse_scan_json('{"angle_min": 0, "angle_increment": 0.5, "ranges": [1, 9, null],'
    ...                     ' "range_max": 8}', "l.json", BeamDefaults())
    >>> s.ranges.tolist(), len(s.warnings)
    ([1.0, inf], 1)
    """
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", source, f"line {exc.lineno}") from None
    except ValueError as exc:  # e.g. an integer of thousands of digits
        raise InputError(f"invalid JSON: {' '.join(str(exc).split())[:100]}", source) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", source) from None
    if not isinstance(doc, dict):
        raise InputError(
            f'a JSON scan must be an object ({{"beams": [...]}} or a LaserScan), not {_json_kind(doc)}',
            source,
        )
    if "ranges" in doc or ("beams" not in doc and {"angle_min", "angle_increment"} & set(doc)):
        return _laserscan(doc, source, defaults)
    if "beams" not in doc:
        raise InputError("expected {\"beams\": [...]} or a LaserScan with 'ranges'", source)
    beams_raw = doc["beams"]
    if not isinstance(beams_raw, list) or not beams_raw:
        raise InputError("'beams' must be a non-empty list", source, "beams")
    if len(beams_raw) > MAX_BEAMS:
        raise InputError(f"{len(beams_raw)} beams: at most {MAX_BEAMS}", source, "beams")
    records = []
    for k, b in enumerate(beams_raw):
        item = f"beams[{k}]"
        if not isinstance(b, dict):
            raise InputError("a beam must be an object", source, item)
        extra = set(b) - _CSV_COLUMNS
        if extra:
            raise InputError(f"unknown field {sorted(extra)[0]!r}", source, item)
        records.append((item, b))
    return _collect(records, source, defaults, "no valid readings (every range is NaN)")


def scan_to_csv(scan: Scan) -> str:
    """Write a scan as the CSV of SPEC.md, every per-beam value explicit."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    # The sensor name comes last: a row then always starts with a number, never
    # with a '#' that would make a reader take it for a comment.
    w.writerow(["x", "y", "angle_deg", "beam_width_deg", "range", "range_error", "sensor"])
    for k in range(len(scan)):
        r = scan.ranges[k]
        w.writerow(
            [
                _fmt(scan.mounts[k, 0]),
                _fmt(scan.mounts[k, 1]),
                _fmt(round(math.degrees(scan.angles[k]), 10)),
                _fmt(round(math.degrees(2 * scan.half_widths[k]), 10)),
                _fmt(r) if math.isfinite(r) else "inf",
                _fmt(scan.range_errors[k]) if math.isfinite(r) else "",
                scan.sensors[k],
            ]
        )
    return out.getvalue()


def _fmt(v: float) -> str:
    """Shortest text that reads back to the same float."""
    return repr(float(v))
