"""Bearings files as tracking logs: the bearings of SPEC.md plus each scan's odometry pose.

A bearings file (CSV or JSON, :mod:`localizer.io.bearingsfile`) whose rows
also give, per scan, the robot's odometry pose in ``odom_x, odom_y,
odom_theta`` (m, m, rad) is a log that ``localize track`` follows: the
increment between two scans is the second odometry pose relative to the first
(as for CARMEN's odometry poses). Optional columns: ``truth_x, truth_y,
truth_theta`` (a reference pose, for ``--truth-from-log``) and ``t`` (s; the
scan's position in the file when absent). These values are constant within a
scan: a cell may be left empty (it takes the scan's value), and two rows of
one scan that disagree are refused, naming the line.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from localizer.errors import InputError
from localizer.io.bearingsfile import POSE_COLUMNS, BearingScans, parse_bearings
from localizer.io.scanfile import read_csv_rows

ODOMETRY, TRUTH = POSE_COLUMNS[1:4], POSE_COLUMNS[4:7]


@dataclass(frozen=True)
class BearingLog:
    """The scans of a bearings file with their odometry poses.

    Attributes
    ----------
    scans
        The bearings, grouped into scans.
    t
        ``(B,)`` time of each scan (s).
    odometry
        ``(B, 3)`` odometry pose of each scan.
    truth
        ``(B, 3)`` reference pose of each scan, or ``None`` when the file has none.
    """

    scans: BearingScans
    t: np.ndarray
    odometry: np.ndarray
    truth: np.ndarray | None


def looks_like_bearings(text: str) -> bool:
    """Whether ``text`` is a bearings file: ``{"bearings": ...}``, or a CSV header with a bearing column.

    Examples
    --------
    >>> looks_like_bearings("# frames\\nscan,landmark,bearing_rad\\n1,L1,0.5\\n")
    True
    >>> looks_like_bearings("ODOM 0 0 0 0 0 0 0 h 0\\n")
    False
    """
    head = text.lstrip("\ufeff \t\r\n")
    if head.startswith("{"):
        return '"bearings"' in head[:4096]
    for line in head.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            cols = {c.strip() for c in line.split(",")}
            return bool(cols & {"bearing_deg", "bearing_rad"})
    return False


def _raw_rows(text: str, source: str) -> tuple[list[str], dict[str, dict[str, Any]], str | None]:
    """The columns, each row's fields by where it is (``line N``, ``bearings[k]``), the header's line."""
    head = text.lstrip("\ufeff \t\r\n")
    if head.startswith("{"):
        items = json.loads(text)["bearings"]  # already validated by the bearings parser
        cols = sorted({k for it in items for k in it})
        return cols, {f"bearings[{k}]": it for k, it in enumerate(items)}, None
    numbered = read_csv_rows(text.lstrip("\ufeff"), source)
    header = [h.strip() for h in numbered[0][1]]
    rows = {f"line {n}": dict(zip(header, (c.strip() for c in row), strict=True)) for n, row in numbered[1:]}
    return header, rows, f"line {numbered[0][0]}"


def _value(raw: Any, name: str, source: str, where: str) -> float | None:
    if raw is None or (isinstance(raw, str) and not raw.strip()):
        return None
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        raise InputError(f"{name} {raw!r} is not a number", source, where)
    try:
        v = float(raw)
    except ValueError:
        raise InputError(f"{name} {raw!r} is not a number", source, where) from None
    if not math.isfinite(v):
        raise InputError(f"{name} {raw!r} is not a finite number", source, where)
    return v


def _per_scan(
    obs: BearingScans, rows: dict[str, dict[str, Any]], names: Sequence[str], source: str
) -> np.ndarray:
    """``(B, len(names))`` the scan-constant values of ``names``; NaN where a scan gives none."""
    out = np.full((len(obs), len(names)), np.nan)
    for b in range(len(obs)):
        wheres = [str(w) for w in obs.where[b][obs.mask[b]]]
        for j, name in enumerate(names):
            first = None
            for w in wheres:
                v = _value(rows[w].get(name), name, source, w)
                if v is None:
                    continue
                if first is None:
                    first = (v, w)
                elif v != first[0]:
                    raise InputError(
                        f"{name} {v!r} differs from {first[0]!r} at {first[1]}: it is one value per scan",
                        source,
                        w,
                    )
            if first is not None:
                out[b, j] = first[0]
    return out


def _require(values: np.ndarray, names: Sequence[str], obs: BearingScans, source: str) -> None:
    missing = np.argwhere(np.isnan(values))
    if len(missing):
        b, j = (int(v) for v in missing[0])
        scan = "the file" if obs.scan_ids is None else f"scan {obs.scan_ids[b]!r}"
        raise InputError(f"{names[j]} is not given for {scan}", source, str(obs.where[b][0]))


def parse_bearing_log(
    text: str,
    source: str,
    landmark_ids: Sequence[str],
    anonymous: bool = False,
    classes: Mapping[str, Sequence[int]] | None = None,
) -> BearingLog:
    """Parse a bearings file with odometry poses (see the module notes; ``classes``: name → map rows).

    Raises
    ------
    InputError
        For anything :func:`~localizer.io.bearingsfile.parse_bearings` refuses, a file
        without the odometry columns, a scan without an odometry pose, a partial truth, or
        a pose value that changes within a scan.

    Examples
    --------
    >>> text = "scan,landmark,bearing_rad,odom_x,odom_y,odom_theta\\n0,A,0.5,0,0,0\\n1,A,0.4,1,0,0\\n"
    >>> log = parse_bearing_log(text, "b.csv", ["A"])
    >>> log.odometry.tolist(), log.t.tolist(), log.truth is None
    ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [0.0, 1.0], True)
    """
    obs = parse_bearings(text, source, landmark_ids, anonymous, classes)
    cols, rows, header_at = _raw_rows(text, source)
    absent = [c for c in ODOMETRY if c not in cols]
    if absent:
        raise InputError(
            "a bearings file to track needs the odometry pose of each scan: "
            f"column {', '.join(absent)} is missing",
            source,
            header_at,
        )
    odometry = _per_scan(obs, rows, ODOMETRY, source)
    _require(odometry, ODOMETRY, obs, source)
    truth = None
    if any(c in cols for c in TRUTH):
        truth = _per_scan(obs, rows, TRUTH, source)
        _require(truth, TRUTH, obs, source)
    t = _per_scan(obs, rows, ("t",), source)[:, 0]
    if "t" in cols:
        _require(t[:, None], ("t",), obs, source)
    else:
        t = np.arange(len(obs), dtype=float)
    return BearingLog(obs, t, odometry, truth)
