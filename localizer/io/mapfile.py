"""Polygonal maps: reading, validating and normalising the YAML of SPEC.md.

A map is reduced to what the solvers need: an array of oriented facets
``(ax, ay, bx, by)`` that reflect on the left of ``A → B``, and point landmarks.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from localizer.core.limits import MAX_COORD
from localizer.core.map import MIN_FACET_LENGTH, Map
from localizer.errors import InputError, short
from localizer.geometry import rings
from localizer.io.landmarkclasses import check_class_names, landmark_class

_KNOWN_KEYS = {"name", "units", "free_space", "facets", "walls", "landmarks"}


def _point(value: Any, source: str, item: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InputError("a point must be [x, y]", source, item)
    return (_coord(value[0], source, item), _coord(value[1], source, item))


def _coord(value: Any, source: str, item: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{short(value)} is not a number", source, item)
    try:
        v = float(value)
    except OverflowError:  # an integer beyond the float range
        raise InputError(f"{short(value)} is too large for a coordinate in metres", source, item) from None
    if not math.isfinite(v):
        raise InputError(f"{short(value)} is not a finite number", source, item)
    if abs(v) > MAX_COORD:
        raise InputError(f"{short(value)} is too large for a coordinate in metres", source, item)
    return v


def _ring(value: Any, source: str, item: str) -> tuple[list[tuple[float, float]], bool]:
    """The ring's points, checked, and whether they were checked without shapely."""
    if not isinstance(value, (list, tuple)):
        raise InputError("a ring must be a list of [x, y] points", source, item)
    # Users often repeat the first point at the end, or a vertex twice: both are dropped.
    clean = rings.without_repeats([_point(p, source, f"{item}[{k}]") for k, p in enumerate(value)])
    if len(clean) < 3:
        raise InputError("a ring needs at least 3 distinct points", source, item)
    if _collinear(clean):
        raise InputError("ring encloses no area (its points are on one line)", source, item)
    for k in range(len(clean)):
        a, b = clean[k], clean[(k + 1) % len(clean)]
        if math.hypot(b[0] - a[0], b[1] - a[1]) < MIN_FACET_LENGTH:
            raise InputError(f"edge {k} is shorter than {MIN_FACET_LENGTH:g} m", source, item)
    simple = rings.is_simple(clean)
    checked_here = simple is not None
    if not checked_here:  # too large or too close to call: shapely decides
        from shapely.geometry import LinearRing, Polygon  # here: small maps never load shapely

        simple = LinearRing(clean).is_simple
        if simple and Polygon(clean).area <= 0:
            raise InputError("ring encloses no area", source, item)
    # A simple ring through three points not on one line encloses an area.
    if not simple:
        raise InputError("ring is self-intersecting", source, item)
    return clean, checked_here


def _collinear(points: list[tuple[float, float]]) -> bool:
    """Whether all points lie on one line (to rounding), so a ring through them has no area.

    Examples
    --------
    >>> _collinear([(0, 0), (1, 0), (3, 0)]), _collinear([(0, 0), (1, 0), (1, 1)])
    (True, False)
    """
    p = np.asarray(points, dtype=float)
    d = p - p[0]
    far = d[int(np.argmax(np.hypot(d[:, 0], d[:, 1])))]
    cross = far[0] * d[:, 1] - far[1] * d[:, 0]
    scale = np.hypot(far[0], far[1]) * np.hypot(d[:, 0], d[:, 1])
    return bool(np.all(np.abs(cross) <= 1e-12 * scale))


def _oriented(points: list[tuple[float, float]], ccw: bool) -> list[tuple[float, float]]:
    turns_ccw = rings.is_ccw(points)
    if turns_ccw is None:
        from shapely.geometry import LinearRing

        turns_ccw = LinearRing(points).is_ccw
    return points if turns_ccw == ccw else points[::-1]


def _ring_facets(points: list[tuple[float, float]]) -> list[tuple[float, float, float, float]]:
    n = len(points)
    return [(*points[k], *points[(k + 1) % n]) for k in range(n)]


def _free_space(value: Any, source: str) -> tuple[list, list[str]]:
    if not isinstance(value, list):
        raise InputError("must be a list of polygons", source, "free_space")
    facets: list[tuple[float, float, float, float]] = []
    labels: list[str] = []
    for p, poly in enumerate(value):
        item = f"free_space[{p}]"
        if isinstance(poly, list):  # a bare ring is accepted as an exterior
            poly = {"exterior": poly}
        if not isinstance(poly, dict) or "exterior" not in poly:
            raise InputError("a polygon needs an 'exterior' ring", source, item)
        extra = set(poly) - {"exterior", "holes"}
        if extra:
            raise InputError(f"unknown key {short(sorted(extra, key=str)[0])}", source, item)
        exterior, checked_here = _ring(poly["exterior"], source, f"{item}.exterior")
        exterior = _oriented(exterior, ccw=True)
        holes_raw = poly.get("holes") or []
        if not isinstance(holes_raw, list):
            raise InputError("'holes' must be a list of rings", source, item)
        holes = [
            _oriented(_ring(h, source, f"{item}.holes[{k}]")[0], ccw=False) for k, h in enumerate(holes_raw)
        ]
        if holes or not checked_here:
            # A simple exterior alone is a valid polygon; with holes, shapely decides.
            from shapely.geometry import Polygon
            from shapely.validation import explain_validity

            polygon = Polygon(exterior, holes)
            if not polygon.is_valid:
                raise InputError(f"invalid polygon ({explain_validity(polygon)})", source, item)
        for k, f in enumerate(_ring_facets(exterior)):
            facets.append(f)
            labels.append(f"{item}.exterior[{k}]")
        for h, hole in enumerate(holes):
            for k, f in enumerate(_ring_facets(hole)):
                facets.append(f)
                labels.append(f"{item}.holes[{h}][{k}]")
    return facets, labels


def _explicit_facets(value: Any, source: str) -> tuple[list, list[str]]:
    if not isinstance(value, list):
        raise InputError("must be a list of [ax, ay, bx, by]", source, "facets")
    facets, labels = [], []
    for k, f in enumerate(value):
        item = f"facets[{k}]"
        if not isinstance(f, (list, tuple)) or len(f) != 4:
            raise InputError("a facet must be [ax, ay, bx, by]", source, item)
        ax, ay, bx, by = (_coord(c, source, item) for c in f)
        if ax == bx and ay == by:
            raise InputError("facet has zero length", source, item)
        if math.hypot(bx - ax, by - ay) < MIN_FACET_LENGTH:
            raise InputError(f"facet is shorter than {MIN_FACET_LENGTH:g} m", source, item)
        facets.append((ax, ay, bx, by))
        labels.append(item)
    return facets, labels


def _walls(value: Any, source: str) -> tuple[list, list[str]]:
    if not isinstance(value, list):
        raise InputError("must be a list of polylines", source, "walls")
    facets, labels = [], []
    for w, line in enumerate(value):
        item = f"walls[{w}]"
        if not isinstance(line, list) or len(line) < 2:
            raise InputError("a wall must be a polyline of at least 2 points", source, item)
        if len(line) == 4 and all(isinstance(c, (int, float)) for c in line):
            line = [line[:2], line[2:]]  # [x1, y1, x2, y2] shorthand
        pts = [_point(p, source, f"{item}[{k}]") for k, p in enumerate(line)]
        for k in range(len(pts) - 1):
            a, b = pts[k], pts[k + 1]
            if a == b:
                raise InputError("wall segment has zero length", source, f"{item}[{k}]")
            if math.hypot(b[0] - a[0], b[1] - a[1]) < MIN_FACET_LENGTH:
                msg = f"wall segment is shorter than {MIN_FACET_LENGTH:g} m"
                raise InputError(msg, source, f"{item}[{k}]")
            facets.append((*a, *b))
            facets.append((*b, *a))
            labels += [f"{item}[{k}]", f"{item}[{k}]'"]
    return facets, labels


def _landmarks(value: Any, source: str) -> tuple[list[str], list[tuple[float, float]], list[str]]:
    if not isinstance(value, list):
        raise InputError("must be a list of {id, x, y}", source, "landmarks")
    ids: list[str] = []
    pts: list[tuple[float, float]] = []
    classes: list[str] = []
    seen: set[str] = set()
    for k, lm in enumerate(value):
        item = f"landmarks[{k}]"
        if not isinstance(lm, dict) or not {"id", "x", "y"} <= set(lm):
            raise InputError("a landmark needs id, x and y", source, item)
        extra = set(lm) - {"id", "x", "y", "class"}
        if extra:
            raise InputError(f"unknown key {short(sorted(extra, key=str)[0])}", source, item)
        if isinstance(lm["id"], bool) or not isinstance(lm["id"], (str, int, float)):
            raise InputError("id must be a name or a number", source, item)
        lid = str(lm["id"]).strip()
        if not lid:
            raise InputError("id is empty", source, item)
        if lid in seen:
            raise InputError(f"duplicate landmark id {short(lid)}", source, item)
        seen.add(lid)
        ids.append(lid)
        pts.append((_coord(lm["x"], source, item), _coord(lm["y"], source, item)))
        classes.append(landmark_class(lm["class"], source, item) if "class" in lm else "")
    check_class_names(ids, classes, source)
    return ids, pts, classes


def map_from_dict(data: Any, source: str = "<map>", default_name: str = "map") -> Map:
    """Validate a parsed map document and build a :class:`Map`.

    Parameters
    ----------
    data
        The document, as loaded from YAML.
    source
        File name for error messages.
    default_name
        Name used when the document has none.

    Raises
    ------
    InputError
        Naming the offending item, for any invalid content.

    Examples
    --------
    >>> m = map_from_dict({"free_space": [[[0, 0], [0, 1], [1, 1], [1, 0]]]})
    >>> m.facets.shape, m.facets[0].tolist()  # listed clockwise, normalised to CCW
    ((4, 4), [1.0, 0.0, 1.0, 1.0])
    >>> map_from_dict({"name": "x"})
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: <map>: map has neither facets nor landmarks
    """
    if not isinstance(data, dict):
        raise InputError("a map must be a YAML mapping with free_space/facets/walls", source)
    extra = set(data) - _KNOWN_KEYS
    if extra:
        raise InputError(f"unknown section {short(sorted(extra, key=str)[0])}", source)
    units = data.get("units", "m")
    if units not in ("m", "meters", "metres"):
        raise InputError(f"units {short(units)} not supported (use m)", source, "units")
    facets: list = []
    labels: list[str] = []
    for key, reader in (("free_space", _free_space), ("facets", _explicit_facets), ("walls", _walls)):
        if data.get(key) is not None:
            f, lab = reader(data[key], source)
            facets += f
            labels += lab
    ids, pts, classes = (
        _landmarks(data["landmarks"], source) if data.get("landmarks") is not None else ([], [], [])
    )
    if not facets and not ids:
        raise InputError("map has neither facets nor landmarks", source)
    name = data.get("name", default_name)
    if isinstance(name, bool) or not isinstance(name, (str, int)):
        raise InputError(f"must be a string, not {type(name).__name__} {short(name)}", source, "name")
    return Map(
        name=str(name),
        facets=np.array(facets, dtype=float).reshape(-1, 4),
        facet_labels=tuple(labels),
        landmark_ids=tuple(ids),
        landmarks=np.array(pts, dtype=float).reshape(-1, 2),
        landmark_classes=tuple(classes) if any(classes) else (),
    )


def map_to_dict(m: Map) -> dict[str, Any]:
    """A YAML-ready document of explicit facets and landmarks for ``m``."""
    doc: dict[str, Any] = {"name": m.name, "units": "m"}
    if len(m.facets):
        doc["facets"] = [[round(float(c), 6) for c in f] for f in m.facets]
    if m.landmark_ids:
        classes = m.landmark_classes or ("",) * len(m.landmark_ids)
        doc["landmarks"] = [
            {"id": lid, "x": float(p[0]), "y": float(p[1]), **({"class": cls} if cls else {})}
            for lid, p, cls in zip(m.landmark_ids, m.landmarks, classes, strict=True)
        ]
    return doc
