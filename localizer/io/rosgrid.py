"""ROS ``map_server`` occupancy grids turned into oriented wall facets.

A ROS map is a YAML file (``image``, ``resolution``, ``origin: [x, y, yaw]``,
``negate``, ``occupied_thresh``, ``free_thresh``, optional ``mode``) beside an
image (PGM ``P5``/``P2``, 8 or 16 bit, PPM, or PNG). Cells are classified as
map_server does; the boundary between occupied cells and all other cells (free
or unknown) is traced, simplified within a tolerance and cut into facets that
reflect towards the non-occupied side.

Conventions (those of map_server):

- ``origin`` is the pose of the lower-left corner of the lower-left cell; the
  grid is rotated by its yaw about that corner.
- Image row 0 is the top of the map (largest ``y``).
- Occupancy of a pixel of value ``v`` out of ``M`` (255 for 8-bit images) is
  ``p = (M - v) / M`` (``p = v / M`` with ``negate``); a cell is occupied when
  ``p > occupied_thresh``, free when ``p < free_thresh``, unknown otherwise.
  In ``raw`` mode ``v`` is an occupancy in percent (above 100: unknown) and the
  cell is occupied when ``v / 100 > occupied_thresh``.
- Colour images are averaged over their colour channels; alpha is ignored.

This module reads the YAML and the image and classifies the cells; the
tracing is :mod:`localizer.geometry.gridtrace`.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localizer.core.limits import MAX_COORD
from localizer.core.map import Map
from localizer.errors import InputError, short
from localizer.geometry.gridtrace import grid_to_facets
from localizer.io.text import load_yaml, read_text

_REQUIRED_KEYS = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")
_MODES = ("trinary", "scale", "raw")
_WHITESPACE = b" \t\r\n\x0b\x0c"
# 10,000 x 10,000 cells (500 m at 5 cm): above building maps, and an import stays within a few GB.
MAX_CELLS = 100_000_000
# Cell sizes (m) beyond these are not a map of a building: a grid of them would
# trace facets shorter than a micron, or larger than the coordinate range.
_MIN_RESOLUTION = 1e-4
_MAX_RESOLUTION = 100.0


@dataclass(frozen=True)
class RosMapInfo:
    """The content of a map_server YAML file.

    Attributes
    ----------
    image
        Path of the image, resolved against the YAML file's folder.
    resolution
        Cell size (m).
    origin
        ``(x, y, yaw)`` of the lower-left corner of the grid (m, m, rad).
    negate
        Whether white means occupied.
    occupied_thresh, free_thresh
        Occupancy thresholds in ``[0, 1]``.
    mode
        ``trinary``, ``scale`` or ``raw``.
    """

    image: Path
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


@dataclass(frozen=True)
class ImportReport:
    """What an import did, and how far the facets stray from the grid.

    Attributes
    ----------
    source, image
        The YAML file and the image read.
    width, height
        Grid size in cells.
    resolution
        Cell size (m).
    origin
        ``(x, y, yaw)`` of the grid.
    occupied_cells, free_cells, unknown_cells
        Cell counts by class (``unknown`` includes intermediate ``scale`` values).
    regions
        Connected occupied regions turned into facets.
    regions_dropped, cells_dropped
        Regions (and their cells) smaller than ``min_cells``, left out.
    boundary_edges
        Cell edges between a kept occupied cell and a non-occupied one.
    facets
        Facets written.
    tolerance
        Simplification tolerance (m).
    inset
        How far (m) the facets were moved into the occupied cells.
    max_error, rms_error
        Largest and root-mean-square distance (m) from the boundary cell edges
        (their midpoints and ends) to the nearest facet, before any ``inset``.
    """

    source: str
    image: str
    width: int
    height: int
    resolution: float
    origin: tuple[float, float, float]
    occupied_cells: int
    free_cells: int
    unknown_cells: int
    regions: int
    regions_dropped: int
    cells_dropped: int
    boundary_edges: int
    facets: int
    tolerance: float
    inset: float
    max_error: float
    rms_error: float

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary of the report."""
        return asdict(self)

    def summary(self) -> str:
        """One line for a human."""
        dropped = f", {self.regions_dropped} small regions dropped" if self.regions_dropped else ""
        inset = f", inset {self.inset:g} m" if self.inset else ""
        return (
            f"{self.source}: {self.width}x{self.height} cells of {self.resolution:g} m, "
            f"{self.occupied_cells} occupied; {self.facets} facets from {self.regions} regions{dropped} "
            f"(tolerance {self.tolerance:g} m{inset}); grid boundary to facets: "
            f"max {self.max_error:.4f} m, RMS {self.rms_error:.4f} m"
        )


# --- the YAML ---------------------------------------------------------------------------------


def _finite(value: Any, source: str, item: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{short(value)} is not a finite number", source, item)
    try:
        v = float(value)
    except OverflowError:  # an integer beyond the float range
        v = math.inf
    if not math.isfinite(v):
        raise InputError(f"{short(value)} is not a finite number", source, item)
    return v


def parse_ros_map_yaml(doc: Any, source: str, base_dir: str | Path) -> RosMapInfo:
    """Validate a map_server YAML document.

    Parameters
    ----------
    doc
        The parsed YAML.
    source
        File name for messages.
    base_dir
        Folder against which a relative ``image`` path is resolved.

    Raises
    ------
    InputError
        Naming the key that is missing or wrong.

    Examples
    --------
    >>> doc = {"image": "m.pgm", "resolution": 0.05, "origin": [1, 2, 0],
    ...        "occupied_thresh": 0.65, "free_thresh": 0.196}
    >>> info = parse_ros_map_yaml(doc, "m.yaml", "/maps")
    >>> str(info.image), info.origin, info.negate, info.mode
    ('/maps/m.pgm', (1.0, 2.0, 0.0), False, 'trinary')
    >>> parse_ros_map_yaml({**doc, "free_thresh": 0.8}, "m.yaml", ".")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: m.yaml: free_thresh: 0.8 is above occupied_thresh 0.65
    """
    if not isinstance(doc, dict):
        raise InputError("a ROS map YAML must be a mapping with image, resolution, origin, ...", source)
    for key in _REQUIRED_KEYS:
        if key not in doc:
            raise InputError(f"key {key!r} is missing", source)
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise InputError("must be the image file name", source, "image")
    resolution = _finite(doc["resolution"], source, "resolution")
    if resolution <= 0:
        raise InputError(f"{short(doc['resolution'])} must be positive", source, "resolution")
    if not _MIN_RESOLUTION <= resolution <= _MAX_RESOLUTION:
        raise InputError(
            f"{resolution:g} m per cell is out of range ({_MIN_RESOLUTION:g} to {_MAX_RESOLUTION:g})",
            source,
            "resolution",
        )
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError("must be [x, y, yaw]", source, "origin")
    ox, oy, yaw = (_finite(v, source, "origin") for v in origin)
    if max(abs(ox), abs(oy)) > MAX_COORD:
        raise InputError("too large for a position in metres", source, "origin")
    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        thresholds[key] = _finite(doc[key], source, key)
        if not 0.0 <= thresholds[key] <= 1.0:
            raise InputError(f"{short(doc[key])} is not in [0, 1]", source, key)
    if thresholds["free_thresh"] > thresholds["occupied_thresh"]:
        raise InputError(
            f"{short(doc['free_thresh'])} is above occupied_thresh {short(doc['occupied_thresh'])}",
            source,
            "free_thresh",
        )
    negate = doc.get("negate", 0)
    if negate not in (0, 1):
        raise InputError(f"{short(negate)} is not 0 or 1", source, "negate")
    mode = doc.get("mode", "trinary")
    if mode not in _MODES:
        raise InputError(f"{short(mode)} is not one of {', '.join(_MODES)}", source, "mode")
    path = Path(image)
    if not path.is_absolute():
        path = Path(base_dir) / path
    return RosMapInfo(
        image=path,
        resolution=resolution,
        origin=(ox, oy, yaw),
        negate=bool(negate),
        occupied_thresh=thresholds["occupied_thresh"],
        free_thresh=thresholds["free_thresh"],
        mode=mode,
    )


# --- the image --------------------------------------------------------------------------------


def _skip_space_and_comments(data: bytes, pos: int) -> int:
    while pos < len(data):
        if data[pos] in _WHITESPACE:
            pos += 1
        elif data[pos] == ord("#"):
            end = data.find(b"\n", pos)
            pos = len(data) if end < 0 else end + 1
        else:
            break
    return pos


def read_pnm(data: bytes, source: str) -> tuple[np.ndarray, int]:
    """Decode a PGM (``P5``, ``P2``) or PPM (``P6``, ``P3``) image, 8 or 16 bit.

    Returns
    -------
    pixels, maxval
        ``(height, width)`` grey values, colour averaged over channels, as
        floats in ``[0, maxval]``; row 0 is the top of the image.

    Raises
    ------
    InputError
        For a bad magic number or header, truncated data, or values above ``maxval``.

    Examples
    --------
    >>> px, m = read_pnm(b"P2\\n# a comment\\n3 2\\n255\\n0 128 255\\n255 255 0\\n", "t.pgm")
    >>> px.tolist(), m
    ([[0.0, 128.0, 255.0], [255.0, 255.0, 0.0]], 255)
    >>> read_pnm(b"P5\\n4 4\\n255\\n\\x00\\x00", "t.pgm")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: t.pgm: image data truncated: 2 of 16 bytes
    """
    magic = data[:2]
    if magic not in (b"P2", b"P5", b"P3", b"P6"):
        raise InputError("not a PGM/PPM image (expected magic P5, P2, P6 or P3)", source)
    channels = 3 if magic in (b"P3", b"P6") else 1
    pos = 2
    header: list[int] = []
    for name in ("width", "height", "maxval"):
        pos = _skip_space_and_comments(data, pos)
        match = re.compile(rb"\d+").match(data, pos)
        if match is None:
            raise InputError(f"malformed or truncated header: no {name}", source)
        header.append(int(match.group()))
        pos = match.end()
    width, height, maxval = header
    if width < 1 or height < 1 or width * height > MAX_CELLS:
        raise InputError(f"unusable image size {width}x{height}", source)
    if not 1 <= maxval <= 65535:
        raise InputError(f"maxval {maxval} is not in 1..65535", source)
    count = width * height * channels
    if magic in (b"P5", b"P6"):
        if pos >= len(data) or data[pos] not in _WHITESPACE:
            raise InputError("malformed header: no whitespace before the image data", source)
        pos += 1  # exactly one whitespace byte separates header and raster
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        need = count * dtype.itemsize
        if len(data) - pos < need:
            raise InputError(f"image data truncated: {len(data) - pos} of {need} bytes", source)
        values = np.frombuffer(data, dtype=dtype, count=count, offset=pos).astype(np.int64)
    else:
        tokens = re.sub(rb"#[^\n]*", b" ", data[pos:]).split()
        if len(tokens) < count:
            raise InputError(f"image data truncated: {len(tokens)} of {count} values", source)
        try:
            values = np.array(tokens[:count]).astype(np.int64)
        except ValueError:
            raise InputError("image data holds a value that is not a whole number", source) from None
        except OverflowError:
            raise InputError(f"image holds a value above maxval {maxval}", source) from None
    if values.size and (values.max() > maxval or values.min() < 0):
        raise InputError(f"image holds a value above maxval {maxval}", source)
    pixels = values.reshape(height, width, channels).mean(axis=2)
    return pixels, maxval


def read_grid_image(path: Path, source: str) -> tuple[np.ndarray, float]:
    """Read a map image: PGM/PPM by our decoder, PNG and others by matplotlib.

    Returns
    -------
    pixels, maxval
        ``(height, width)`` grey values in ``[0, maxval]`` (colour channels
        averaged, alpha ignored); row 0 is the top of the image.
    """
    name = str(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"image file {name!r} not found", source, "image") from None
    except IsADirectoryError:
        raise InputError(f"image {name!r} is a directory", source, "image") from None
    except OSError as exc:
        raise InputError(f"image {name!r} cannot be read ({exc.strerror})", source, "image") from None
    except ValueError:  # a NUL byte in the name
        raise InputError(f"{name!r} is not a file name", source, "image") from None
    if data[:1] == b"P" and data[1:2].isdigit():
        return read_pnm(data, name)
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24:
        # The size is in the header: refuse a huge image before decoding it.
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        if width < 1 or height < 1 or width * height > MAX_CELLS:
            raise InputError(f"unusable image size {width}x{height}", name)
    import io

    import matplotlib.image

    try:
        img = np.asarray(matplotlib.image.imread(io.BytesIO(data), format=path.suffix.lstrip(".") or None))
    except Exception as exc:  # matplotlib/Pillow raise many types for a bad file
        # Drop object reprs (<_io.BytesIO object at 0x...>): the message stays the same run to run.
        detail = " ".join(re.sub(r"<[^<>]*>", "data", str(exc)).split())[:120]
        raise InputError(f"cannot decode image ({type(exc).__name__}: {detail})", name) from None
    if img.ndim == 3:
        colour = img[..., : 3 if img.shape[2] >= 3 else 1]
        img = colour.mean(axis=2)
    if img.ndim != 2 or img.size == 0:
        raise InputError(f"unexpected image shape {img.shape}", name)
    if np.issubdtype(img.dtype, np.integer):
        return img.astype(float), float(np.iinfo(img.dtype).max)
    return img.astype(float), 1.0


def classify_cells(pixels: np.ndarray, maxval: float, info: RosMapInfo) -> tuple[np.ndarray, np.ndarray]:
    """Occupied and free masks of a grid image, by the map_server rules.

    Examples
    --------
    >>> info = RosMapInfo(Path("m.pgm"), 0.05, (0.0, 0.0, 0.0), False, 0.65, 0.196)
    >>> occ, free = classify_cells(np.array([[0.0, 205, 254]]), 255, info)
    >>> occ.tolist(), free.tolist()
    ([[True, False, False]], [[False, False, True]])
    """
    if info.mode == "raw":
        # Raw images hold the occupancy in percent; scale a [0, 1] float image back to bytes.
        percent = np.round(pixels * 255.0) if maxval == 1.0 else pixels
        known = percent <= 100
        return known & (percent / 100.0 > info.occupied_thresh), known & (percent / 100.0 < info.free_thresh)
    p = pixels / maxval if info.negate else (maxval - pixels) / maxval
    return p > info.occupied_thresh, p < info.free_thresh


# --- to the world frame ----------------------------------------------------------------------


def _to_world(facets: np.ndarray, origin: tuple[float, float, float]) -> np.ndarray:
    ox, oy, yaw = origin
    c, s = math.cos(yaw), math.sin(yaw)
    pts = facets.reshape(-1, 2)
    world = np.stack([ox + c * pts[:, 0] - s * pts[:, 1], oy + s * pts[:, 0] + c * pts[:, 1]], axis=1)
    return world.reshape(-1, 4)


# --- entry points -----------------------------------------------------------------------------


def import_ros_map_document(
    doc: Any,
    source: str,
    base_dir: str | Path,
    tolerance: float | None = None,
    *,
    min_cells: int = 1,
    inset: float = 0.0,
    name: str | None = None,
) -> tuple[Map, ImportReport]:
    """Import an already parsed map_server YAML document (see :func:`import_ros_map`)."""
    info = parse_ros_map_yaml(doc, source, base_dir)
    tol = info.resolution if tolerance is None else float(tolerance)
    if not math.isfinite(tol) or tol < 0:
        raise InputError(f"{tolerance!r} must be a non-negative number of metres", "tolerance")
    if min_cells < 1:
        raise InputError(f"{min_cells!r} must be at least 1", "min_cells")
    if not (math.isfinite(inset) and 0 <= inset <= 10 * info.resolution):
        raise InputError(f"{inset!r} must be between 0 and 10 cells ({10 * info.resolution:g} m)", "inset")
    pixels, maxval = read_grid_image(info.image, source)
    return import_grid(
        pixels, maxval, info, source, str(info.image), tol, min_cells=min_cells, inset=inset, name=name
    )


def import_grid(
    pixels: np.ndarray,
    maxval: float,
    info: RosMapInfo,
    source: str,
    image: str,
    tolerance: float,
    *,
    min_cells: int = 1,
    inset: float = 0.0,
    name: str | None = None,
) -> tuple[Map, ImportReport]:
    """Facets of a grid of pixel values (row 0 at the top), classified by ``info``'s rules.

    ``image`` names where the pixels came from (a file, or a bag's map topic),
    for the report and messages; the other parameters are those of :func:`import_ros_map`.
    """
    tol = tolerance
    occupied, free = classify_cells(pixels, maxval, info)
    try:
        facets, labels, stats = grid_to_facets(occupied, info.resolution, tol, min_cells, inset)
    except InputError as exc:
        raise exc.located(image) from None
    m = Map(
        name=name or (Path(source).stem if source != "<stdin>" else "map"),
        facets=_to_world(facets, info.origin),
        facet_labels=tuple(labels),
    )
    report = ImportReport(
        source=source,
        image=image,
        width=int(occupied.shape[1]),
        height=int(occupied.shape[0]),
        resolution=info.resolution,
        origin=info.origin,
        occupied_cells=int(occupied.sum()),
        free_cells=int(free.sum()),
        unknown_cells=int(occupied.size - occupied.sum() - free.sum()),
        regions=int(stats["regions"]),
        regions_dropped=int(stats["regions_dropped"]),
        cells_dropped=int(stats["cells_dropped"]),
        boundary_edges=int(stats["boundary_edges"]),
        facets=len(m.facets),
        tolerance=tol,
        inset=float(inset),
        max_error=stats["max_error"],
        rms_error=stats["rms_error"],
    )
    return m, report


def import_ros_map(
    yaml_path: str, tolerance: float | None = None, *, min_cells: int = 1, inset: float = 0.0
) -> tuple[Map, ImportReport]:
    """Read a ROS map_server map and turn its occupied cells into facets.

    Parameters
    ----------
    yaml_path
        The map YAML (``-`` for standard input; its image is then found from
        the current folder).
    tolerance
        Simplification tolerance in metres; ``None`` for one cell.
    min_cells
        Leave out occupied regions of fewer cells (1 keeps every cell).
    inset
        Move the facets this far (m) into the occupied cells; 0 keeps them on
        the cell boundary, half a cell puts them on the boundary cells' centres.

    Returns
    -------
    map, report
        Facets in the map frame reflecting towards free (or unknown) space,
        and what was done, with the distance from the grid to the facets.

    Raises
    ------
    InputError
        For a malformed YAML file or image, or a grid without occupied cells.
    """
    text, source = read_text(yaml_path)
    if not text.strip():
        raise InputError("file is empty", source)
    base_dir = Path(source).parent if source != "<stdin>" else Path.cwd()
    doc = load_yaml(text, source)
    return import_ros_map_document(doc, source, base_dir, tolerance, min_cells=min_cells, inset=inset)


