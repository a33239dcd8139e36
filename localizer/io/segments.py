"""Line-segment maps as CSV: ``x1,y1,x2,y2`` per row, walls seen from both sides.

This is the format of segment maps extracted from occupancy grids (e.g. the
Radish ``*_segments.csv`` files): a header naming at least ``x1, y1, x2, y2``,
then one segment per row. Other columns (``n_points``, ``rms_m``, ...) are
allowed and ignored; blank lines and lines starting with ``#`` are skipped.
Each segment becomes two facets, one reflecting on each side.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from localizer.core.limits import MAX_COORD
from localizer.core.map import Map, facets_from_segments
from localizer.errors import InputError

SEGMENT_COLUMNS = ("x1", "y1", "x2", "y2")


def _data_lines(text: str) -> list[tuple[int, str]]:
    """``(line number, line)`` of the lines that carry content (1-based numbers)."""
    return [
        (k + 1, line)
        for k, line in enumerate(text.splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]


def _header(line: str) -> list[str]:
    return [h.strip().lower() for h in next(csv.reader([line.lstrip("\ufeff")]), [])]


def looks_like_segments_csv(text: str) -> bool:
    """Whether ``text`` starts with a header naming ``x1, y1, x2, y2``.

    Examples
    --------
    >>> looks_like_segments_csv("# walls\\nx1,y1,x2,y2,rms_m\\n0,0,1,0,0.01\\n")
    True
    >>> looks_like_segments_csv("facets:\\n  - [0, 0, 1, 0]\\n")
    False
    """
    lines = _data_lines(text[:4096])
    return bool(lines) and set(SEGMENT_COLUMNS) <= set(_header(lines[0][1]))


def _number(cell: str, source: str, item: str, column: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise InputError(f"{column} {cell.strip()!r} is not a number", source, item) from None
    if not math.isfinite(value):
        raise InputError(f"{column} {cell.strip()!r} is not a finite number", source, item)
    if abs(value) > MAX_COORD:
        raise InputError(f"{column} {cell.strip()!r} is too large for a coordinate in metres", source, item)
    return value


def map_from_segments_csv(text: str, source: str = "<segments>", name: str = "segments") -> Map:
    """Build a :class:`Map` of two-sided walls from a segment CSV.

    Parameters
    ----------
    text
        The CSV content.
    source
        File name for error messages.
    name
        Name of the map.

    Returns
    -------
    Map
        Two facets per segment (``A → B`` then ``B → A``), labelled by line.

    Raises
    ------
    InputError
        For a missing header column, a row with too few fields, a value that is
        not a finite number, a zero-length segment, or no segments at all.

    Examples
    --------
    >>> m = map_from_segments_csv("x1,y1,x2,y2,n_points\\n0,0,2,0,40\\n", "w.csv", "w")
    >>> m.facets.tolist(), m.facet_labels
    ([[0.0, 0.0, 2.0, 0.0], [2.0, 0.0, 0.0, 0.0]], ('line 2', "line 2'"))
    >>> map_from_segments_csv("x1,y1,x2,y2\\n0,0,0,0\\n", "w.csv")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: w.csv: line 2: segment has zero length
    """
    lines = _data_lines(text)
    if not lines:
        raise InputError("file is empty", source)
    header_line, header_text = lines[0]
    header = _header(header_text)
    missing = [c for c in SEGMENT_COLUMNS if c not in header]
    if missing:
        raise InputError(
            f"a segment CSV needs columns x1,y1,x2,y2 (missing {', '.join(missing)})",
            source,
            f"line {header_line}",
        )
    if len(set(header)) != len(header):
        raise InputError("a column name is repeated", source, f"line {header_line}")
    cols = [header.index(c) for c in SEGMENT_COLUMNS]
    need = max(cols) + 1
    segments: list[tuple[float, float, float, float]] = []
    labels: list[str] = []
    numbers = [n for n, _ in lines[1:]]
    reader = csv.reader(line for _, line in lines[1:])
    rows: list[tuple[int, list[str]]] = []
    first = 0  # where the next record starts, as an index into `numbers`
    try:
        for row in reader:
            if reader.line_num - first > 1:  # numbers do not hold line breaks
                raise InputError("a quoted field runs over several lines", source, f"line {numbers[first]}")
            rows.append((numbers[first], row))
            first = reader.line_num
    except csv.Error as exc:
        at = numbers[min(first, len(numbers) - 1)]
        raise InputError(f"not valid CSV ({exc})", source, f"line {at}") from None
    for lineno, row in rows:
        item = f"line {lineno}"
        if len(row) < need:
            raise InputError(f"{len(row)} fields, need at least {need}", source, item)
        x1, y1, x2, y2 = (_number(row[c], source, item, SEGMENT_COLUMNS[k]) for k, c in enumerate(cols))
        if x1 == x2 and y1 == y2:
            raise InputError("segment has zero length", source, item)
        segments.append((x1, y1, x2, y2))
        labels += [item, f"{item}'"]
    if not segments:
        raise InputError("no segments (only a header)", source)
    return Map(
        name=name,
        facets=facets_from_segments(np.array(segments, dtype=float)),
        facet_labels=tuple(labels),
    )
