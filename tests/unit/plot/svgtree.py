"""Reading the plots' SVG: groups by id, and the extent of what a group draws."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

SVG = "{http://www.w3.org/2000/svg}"
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def parse(text: str) -> ET.Element:
    """The root element (raises on text that is not XML)."""
    return ET.fromstring(text.encode())


def groups(root: ET.Element) -> dict[str, ET.Element]:
    """Every ``<g>`` with an id, by id."""
    return {g.get("id"): g for g in root.iter(f"{SVG}g") if g.get("id")}


def texts(elem: ET.Element) -> list[str]:
    """The text content of every ``<text>`` under ``elem``."""
    return ["".join(t.itertext()) for t in elem.iter(f"{SVG}text")]


def frame(axes: ET.Element) -> tuple[float, float, float, float]:
    """``(x0, x1, y0, y1)`` of an axes' background rectangle (its first patch), in SVG units."""
    patch = next(g for g in axes if g.tag == f"{SVG}g" and g.get("id", "").startswith("patch"))
    return extent_of_paths([patch])


def _drawn(elem: ET.Element):
    """``elem`` and its descendants, less marker definitions (drawn elsewhere, by ``<use>``)."""
    yield elem
    for child in elem:
        if child.tag != f"{SVG}defs":
            yield from _drawn(child)


def extent_of_paths(elems: list[ET.Element]) -> tuple[float, float, float, float]:
    """Bounding box of the paths' coordinates and the texts' and markers' anchors under ``elems``."""
    xs: list[float] = []
    ys: list[float] = []
    for top in elems:
        for e in _drawn(top):
            if e.tag == f"{SVG}path":
                nums = [float(v) for v in _NUMBER.findall(e.get("d", ""))]
                xs += nums[0::2]
                ys += nums[1::2]
            elif e.tag in (f"{SVG}text", f"{SVG}use") and e.get("x") is not None:
                xs.append(float(e.get("x")))
                ys.append(float(e.get("y")))
    return min(xs), max(xs), min(ys), max(ys)


def overlaps(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    """Whether two ``(x0, x1, y0, y1)`` rectangles share any area."""
    return a[0] < b[1] and b[0] < a[1] and a[2] < b[3] and b[2] < a[3]
