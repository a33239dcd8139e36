"""Bearings files (CSV or JSON of SPEC.md): parsing and validation.

A bearings file has one observation per row: ``landmark`` (an id of the map, or
a landmark class of the map: any landmark of that class may explain the row),
``bearing_deg`` or ``bearing_rad`` (robot frame, counter-clockwise), optional
``sigma_deg``/``sigma_rad``, optional ``range`` (m) and ``range_error`` (m) to
the same landmark, and optional ``scan``. With unknown association
(``anonymous``) the ``landmark`` column may be absent and its values need not
be map ids: they are kept as labels only. Rows sharing a ``scan`` id
form one scan; all scans of a file are solved as one batch. In CSV, blank
lines and lines starting with ``#`` are skipped.

JSON is ``{"bearings": [{"landmark": "L1", "bearing_deg": 12.5, ...}, ...]}``
with the same fields.

Every malformed input raises :class:`~localizer.errors.InputError` naming the
file, the line (CSV) or item (JSON) and what is wrong.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from localizer.core.map import Map
from localizer.errors import InputError
from localizer.io.scanfile import check_csv_header, read_csv_rows
from localizer.io.text import read_text

#: Per-scan time and poses, read by :mod:`localizer.io.bearinglog` for tracking (ignored here).
POSE_COLUMNS = ("t", "odom_x", "odom_y", "odom_theta", "truth_x", "truth_y", "truth_theta")
COLUMNS = (
    "landmark",
    "bearing_deg",
    "bearing_rad",
    "sigma_deg",
    "sigma_rad",
    "range",
    "range_error",
    "scan",
    *POSE_COLUMNS,
)
_MAX_DEG = 1e6
_MAX_RANGE = 1e6


@dataclass(frozen=True)
class BearingScans:
    """Observations grouped into scans, padded to a common length.

    Attributes
    ----------
    source
        File name for messages (``"<stdin>"`` for standard input).
    scan_ids
        Scan ids in order of first appearance; ``None`` when the input has no ``scan``.
    landmark_ids
        Per scan, the landmark id of each observation, in input order.
    landmark_index
        ``(B, N)`` row of each observation's landmark in the map (``-1`` for padding).
    bearings
        ``(B, N)`` bearings (rad).
    sigmas
        ``(B, N)`` standard deviations (rad); NaN where not given.
    mask
        ``(B, N)`` which entries hold an observation.
    where
        ``(B, N)`` where each observation came from: ``"line 4"`` or ``"bearings[3]"``.
    ranges, range_errors
        ``(B, N)`` range to the landmark and its bound (m); NaN where not given.
    classes
        ``(B, N)`` object array: for a row naming a landmark class, the map rows of its
        landmarks (a tuple); ``None`` elsewhere. ``None`` when no row names a class.
    """

    source: str
    scan_ids: tuple[str, ...] | None
    landmark_ids: tuple[tuple[str, ...], ...]
    landmark_index: np.ndarray
    bearings: np.ndarray
    sigmas: np.ndarray
    mask: np.ndarray
    where: np.ndarray
    ranges: np.ndarray | None = None
    range_errors: np.ndarray | None = None
    classes: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.bearings)

    def landmark_positions(self, m: Map) -> np.ndarray:
        """``(B, N, 2)`` positions of the observed landmarks in ``m`` (0 for padding)."""
        xy = m.landmarks[np.maximum(self.landmark_index, 0)]
        return np.where(self.mask[..., None], xy, 0.0)

    def candidate_sets(self, i: int) -> list[tuple[int, ...]]:
        """Per observation of scan ``i`` (padding left out), the map rows of the landmarks that may
        explain it.

        Examples
        --------
        >>> obs = parse_bearings("landmark,bearing_deg\\nA,1\\npole,2\\n", "b.csv", ["A", "B", "C"],
        ...                      classes={"pole": (1, 2)})
        >>> obs.candidate_sets(0)
        [(0,), (1, 2)]
        """
        out = []
        for j in np.flatnonzero(self.mask[i]):
            members = None if self.classes is None else self.classes[i, j]
            out.append(tuple(members) if members is not None else (int(self.landmark_index[i, j]),))
        return out

    def with_default_sigma(self, sigma: float | None) -> BearingScans:
        """Fill missing ``σ`` with ``sigma``; without one, a scan must give all or none.

        Raises
        ------
        InputError
            For a scan that gives ``σ`` for some bearings but not others, when
            ``sigma`` is ``None``: there is no honest way to weigh them together.
        """
        given = np.isfinite(self.sigmas) & self.mask
        if sigma is not None:
            return replace(self, sigmas=np.where(self.mask & ~given, sigma, self.sigmas))
        partial = given.any(axis=1) & ~(given | ~self.mask).all(axis=1)
        if partial.any():
            i = int(np.flatnonzero(partial)[0])
            j = int(np.flatnonzero(self.mask[i] & ~given[i])[0])
            raise InputError(
                "sigma is missing here but given for other bearings of the scan (fill it in or give --sigma)",
                self.source,
                str(self.where[i, j]),
            )
        return self


def _number(text: Any, source: str, item: str, name: str) -> float | None:
    """A finite number, ``None`` when empty/absent."""
    if text is None or (isinstance(text, str) and not text.strip()):
        return None
    if isinstance(text, bool) or not isinstance(text, (int, float, str)):
        raise InputError(f"{name} {text!r} is not a number", source, item)
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{name} {text!r} is not a number", source, item) from None
    except OverflowError:  # a JSON integer of hundreds of digits
        raise InputError(f"{name} {str(text)[:20]}... is too large", source, item) from None
    if not math.isfinite(value):
        raise InputError(f"{name} {text!r} is not a finite number", source, item)
    return value


def _landmark_id(value: Any, source: str, item: str) -> str:
    if isinstance(value, bool) or value is None:
        raise InputError("landmark is missing" if value is None else "landmark must be a name", source, item)
    if isinstance(value, float):
        if not value.is_integer():
            raise InputError(f"landmark {value!r} is not a name or a whole number", source, item)
        value = int(value)
    if isinstance(value, (dict, list)):
        raise InputError("landmark must be a name", source, item)
    text = str(value).strip()
    if not text:
        raise InputError("landmark is empty", source, item)
    return text


_Row = tuple[str | None, str, int, float, float, float, float, "tuple[int, ...] | None"]


def _observation(
    raw: dict[str, Any],
    source: str,
    item: str,
    known: dict[str, int],
    anonymous: bool = False,
    classes: Mapping[str, Sequence[int]] | None = None,
) -> _Row:
    """Validate one row/item: ``(scan, landmark, map index, bearing rad, sigma rad or NaN, range, bound,
    class members)``.

    ``anonymous``: the landmark is a free label (``"?"`` when absent), index ``-1``. A landmark
    naming a class of ``classes`` has the class's members, and index ``-1`` unless the class has one.
    """
    classes = classes or {}
    if anonymous:
        lid = "?" if raw.get("landmark") in (None, "") else _landmark_id(raw.get("landmark"), source, item)
    else:
        lid = _landmark_id(raw.get("landmark"), source, item)
    members = None if anonymous or lid in known or lid not in classes else tuple(classes[lid])
    if not anonymous and lid not in known and members is None:
        shown = ", ".join(list(known)[:10]) + (", ..." if len(known) > 10 else "")
        if classes:
            shown += "; classes " + ", ".join(list(classes)[:10]) + (", ..." if len(classes) > 10 else "")
        raise InputError(f"unknown landmark {lid!r} (the map has {shown})", source, item)
    deg = _number(raw.get("bearing_deg"), source, item, "bearing_deg")
    rad = _number(raw.get("bearing_rad"), source, item, "bearing_rad")
    if (deg is None) == (rad is None):
        raise InputError("give exactly one of bearing_deg and bearing_rad", source, item)
    bearing = math.radians(deg) if deg is not None else rad
    assert bearing is not None
    if abs(bearing) > math.radians(_MAX_DEG):
        raise InputError("bearing is out of range", source, item)
    sdeg = _number(raw.get("sigma_deg"), source, item, "sigma_deg")
    srad = _number(raw.get("sigma_rad"), source, item, "sigma_rad")
    if sdeg is not None and srad is not None:
        raise InputError("give at most one of sigma_deg and sigma_rad", source, item)
    sigma = math.radians(sdeg) if sdeg is not None else srad
    if sigma is not None and not 0 < sigma < math.pi:
        raise InputError("sigma must be positive and below 180 degrees", source, item)
    # No sensor is that good, and 1/σ² would overflow in the solver.
    if sigma is not None and sigma < 1e-9:
        raise InputError("sigma below 1e-9 rad is not a usable bound", source, item)
    scan = None
    if "scan" in raw:
        value = raw["scan"]
        if isinstance(value, (dict, list, bool)) or value is None or not str(value).strip():
            raise InputError("scan id is empty or not a name", source, item)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        scan = str(value).strip()
    rng = _number(raw.get("range"), source, item, "range")
    if rng is not None and not 0 < rng <= _MAX_RANGE:
        raise InputError(f"range must be positive and at most {_MAX_RANGE:g} m", source, item)
    rerr = _number(raw.get("range_error"), source, item, "range_error")
    if rerr is not None and rerr < 0:
        raise InputError("range_error must not be negative", source, item)
    if rerr is not None and rng is None:
        raise InputError("range_error is given without a range", source, item)
    if members is not None:
        index = members[0] if len(members) == 1 else -1
    else:
        index = known.get(lid, -1) if anonymous else known[lid]
    return (
        scan,
        lid,
        index,
        float(bearing),
        math.nan if sigma is None else float(sigma),
        math.nan if rng is None else float(rng),
        math.nan if rerr is None else float(rerr),
        members,
    )


def _group(
    rows: list[_Row],
    wheres: list[str],
    source: str,
    has_scan: bool,
    anonymous: bool = False,
) -> BearingScans:
    """Group validated observations into padded scan arrays; reject repeated landmarks."""
    order: dict[str | None, int] = {}
    members: list[list[int]] = []
    for k, (scan, *_rest) in enumerate(rows):
        if scan not in order:
            order[scan] = len(order)
            members.append([])
        members[order[scan]].append(k)
    nb, width = len(members), max(len(g) for g in members)
    index = np.full((nb, width), -1, dtype=int)
    bearings = np.zeros((nb, width))
    sigmas = np.full((nb, width), np.nan)
    mask = np.zeros((nb, width), dtype=bool)
    where = np.full((nb, width), "", dtype=object)
    ranges = np.full((nb, width), np.nan)
    range_errors = np.full((nb, width), np.nan)
    classes = np.full((nb, width), None, dtype=object)
    ids: list[tuple[str, ...]] = []
    for b, group in enumerate(members):
        seen: dict[int, str] = {}
        for j, k in enumerate(group):
            scan, lid, idx, bearing, sigma, ranges[b, j], range_errors[b, j], classes[b, j] = rows[k]
            # A landmark is seen once a scan, whether named by its id or by a class of one;
            # several rows may name a class of several landmarks that look alike.
            if not anonymous and idx >= 0:
                if idx in seen:
                    in_scan = f" of scan {scan!r}" if has_scan else ""
                    raise InputError(
                        f"landmark {lid!r} appears twice{in_scan} (first at {seen[idx]})", source, wheres[k]
                    )
                seen[idx] = wheres[k]
            index[b, j], bearings[b, j], sigmas[b, j], mask[b, j], where[b, j] = (
                idx,
                bearing,
                sigma,
                True,
                wheres[k],
            )
        ids.append(tuple(rows[k][1] for k in group))
    scan_ids = tuple(str(s) for s in order) if has_scan else None
    has_class = any(c is not None for c in classes.ravel())
    return BearingScans(
        source,
        scan_ids,
        tuple(ids),
        index,
        bearings,
        sigmas,
        mask,
        where,
        ranges,
        range_errors,
        classes if has_class else None,
    )


def parse_bearings_csv(
    text: str,
    source: str,
    landmark_ids: Sequence[str],
    anonymous: bool = False,
    classes: Mapping[str, Sequence[int]] | None = None,
) -> BearingScans:
    """Parse the CSV bearings of SPEC.md against the map's landmark ids (and ``classes``: name → rows).

    Examples
    --------
    >>> obs = parse_bearings_csv("landmark,bearing_deg\\nA,90\\nB,-45\\nC,180\\n", "b.csv", ["A", "B", "C"])
    >>> obs.scan_ids, obs.landmark_ids, np.degrees(obs.bearings).round(6).tolist()
    (None, (('A', 'B', 'C'),), [[90.0, -45.0, 180.0]])
    >>> parse_bearings_csv("landmark,bearing_deg\\nA,90\\nZ,10\\n", "b.csv", ["A", "B"])
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: b.csv: line 3: unknown landmark 'Z' (the map has A, B)
    """
    # Blank lines and ``#`` comment lines are skipped; line numbers stay physical.
    numbered = read_csv_rows(text.lstrip("\ufeff"), source)
    if not numbered:
        raise InputError("file is empty", source)
    header_line, header_row = numbered[0]
    header = [h.strip() for h in header_row]
    where = f"line {header_line}"
    # Without association the landmark column is optional: check it as if present.
    checked = header if not anonymous or "landmark" in header else ["landmark", *header]
    check_csv_header(checked, COLUMNS, "landmark", ("bearing_deg", "bearing_rad"), source, where)
    known = {lid: k for k, lid in enumerate(landmark_ids)}
    rows, wheres = [], []
    for lineno, row in numbered[1:]:
        item = f"line {lineno}"
        if len(row) != len(header):
            raise InputError(f"{len(row)} fields, header has {len(header)}", source, item)
        raw = {h: c.strip() for h, c in zip(header, row, strict=True)}
        rows.append(_observation(raw, source, item, known, anonymous, classes))
        wheres.append(item)
    if not rows:
        raise InputError("no bearings (only a header)", source)
    return _group(rows, wheres, source, "scan" in header, anonymous)


def parse_bearings_json(
    text: str,
    source: str,
    landmark_ids: Sequence[str],
    anonymous: bool = False,
    classes: Mapping[str, Sequence[int]] | None = None,
) -> BearingScans:
    """Parse ``{"bearings": [...]}`` against the map's landmark ids (and ``classes``: name → rows).

    Examples
    --------
    >>> obs = parse_bearings_json('{"bearings": [{"landmark": "A", "bearing_rad": 0.5, "scan": 7}]}',
    ...                           "b.json", ["A"])
    >>> obs.scan_ids, obs.bearings.tolist()
    (('7',), [[0.5]])
    """
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg}", source, f"line {exc.lineno}") from None
    if not isinstance(doc, dict) or "bearings" not in doc:
        raise InputError('expected {"bearings": [...]}', source)
    extra = set(doc) - {"bearings"}
    if extra:
        raise InputError(f"unknown key {sorted(extra)[0]!r}", source)
    items = doc["bearings"]
    if not isinstance(items, list) or not items:
        raise InputError("'bearings' must be a non-empty list", source, "bearings")
    known = {lid: k for k, lid in enumerate(landmark_ids)}
    rows, wheres = [], []
    has_scan = any(isinstance(it, dict) and "scan" in it for it in items)
    for k, it in enumerate(items):
        item = f"bearings[{k}]"
        if not isinstance(it, dict):
            raise InputError("a bearing must be an object", source, item)
        unknown = set(it) - set(COLUMNS)
        if unknown:
            raise InputError(
                f"unknown field {sorted(unknown)[0]!r} (known: {', '.join(COLUMNS)})", source, item
            )
        if has_scan and "scan" not in it:
            raise InputError("scan is missing (other bearings have one)", source, item)
        for key in ("bearing_deg", "bearing_rad", "sigma_deg", "sigma_rad", "range", "range_error"):
            if isinstance(it.get(key), str):
                raise InputError(f"{key} must be a number, not a string", source, item)
        rows.append(_observation(it, source, item, known, anonymous, classes))
        wheres.append(item)
    return _group(rows, wheres, source, has_scan, anonymous)


def parse_bearings(
    text: str,
    source: str,
    landmark_ids: Sequence[str],
    anonymous: bool = False,
    classes: Mapping[str, Sequence[int]] | None = None,
) -> BearingScans:
    """Parse bearings: JSON when the text starts with ``{``, CSV otherwise (``classes``: name → map rows)."""
    if not text.strip():
        raise InputError("file is empty", source)
    if not landmark_ids:
        raise InputError("the map has no landmarks to take bearings to", source)
    head = text.lstrip("\ufeff \t\r\n")
    if head.startswith("["):
        raise InputError('a JSON bearings file must be an object: {"bearings": [...]}', source)
    if head.startswith("{"):
        return parse_bearings_json(text, source, landmark_ids, anonymous, classes)
    return parse_bearings_csv(text, source, landmark_ids, anonymous, classes)


def load_bearings(
    path: str,
    landmark_ids: Sequence[str],
    stdin_text: str | None = None,
    anonymous: bool = False,
    classes: Mapping[str, Sequence[int]] | None = None,
) -> BearingScans:
    """Read a bearings file (``-`` for standard input); ``anonymous``: landmarks are labels only."""
    text, source = read_text(path, stdin_text)
    return parse_bearings(text, source, landmark_ids, anonymous, classes)


def bearings_to_csv(landmark_ids: Sequence[str], bearings: np.ndarray, sigma: float) -> str:
    """A bearings CSV (``landmark,bearing_deg,sigma_deg``); an empty ``sigma_deg`` for exact bearings.

    Examples
    --------
    >>> print(bearings_to_csv(("a", "b"), np.radians([0.0, 90.0]), 0.0), end="")
    landmark,bearing_deg,sigma_deg
    a,0.0,
    b,90.0,
    """
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["landmark", "bearing_deg", "sigma_deg"])
    sigma_text = repr(math.degrees(sigma)) if sigma > 0 else ""
    for lid, b in zip(landmark_ids, bearings, strict=True):
        w.writerow([lid, repr(math.degrees(float(b))), sigma_text])
    return out.getvalue()
