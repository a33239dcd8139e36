"""``localize map import|show``: bring maps in from ROS grids and segment lists, and look at them."""

from __future__ import annotations

import logging
import sys
from typing import TYPE_CHECKING

import typer
from localize_cli import options
from localize_cli.errors import LocalizeCommand, SubcommandGroup, handles_errors, state

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.core.map import Map
    from localizer.io.rosgrid import ImportReport


log = logging.getLogger("localizer")

map_app = typer.Typer(
    name="map",
    cls=SubcommandGroup,
    help="Maps: turn a ROS occupancy grid or a segment list into facets; summarise and plot a map.",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def map_yaml(m: Map, comments: list[str]) -> str:
    """The map YAML of ``m`` (explicit facets), under ``#`` comment lines."""
    from localizer.io.mapfile import map_to_dict

    head = "".join(f"# {c}\n" for c in comments)
    import yaml

    body = yaml.safe_dump(map_to_dict(m), sort_keys=False, default_flow_style=None, width=1000)
    return head + body


def _comments(source: str, report: ImportReport | None, m: Map) -> list[str]:
    if report is None:
        return [f"Map {m.name!r} from {source}: {len(m.facets)} facets, reflecting on the left of A->B."]
    ox, oy, yaw = report.origin
    return [
        f"Facets traced from the ROS map {source} ({report.width}x{report.height} cells of "
        f"{report.resolution:g} m, origin [{ox:g}, {oy:g}, {yaw:g}]).",
        "Each facet reflects on the left of A->B, towards free (or unknown) cells.",
        f"{report.facets} facets from {report.regions} occupied regions ({report.occupied_cells} cells"
        + (f"; {report.regions_dropped} under the size limit left out" if report.regions_dropped else "")
        + f"); tolerance {report.tolerance:g} m"
        + (f"; moved {report.inset:g} m into the occupied cells." if report.inset else "."),
        f"Distance from the cell boundary to the traced facets: max {report.max_error:.4f} m, "
        f"RMS {report.rms_error:.4f} m.",
    ]


@handles_errors
def import_command(
    map_file: str = typer.Argument(
        ..., metavar="MAP", help="ROS map_server YAML (or a segment CSV, or a map YAML); - for stdin."
    ),
    output: str = options.Output,
    tolerance: float | None = options.GridTolerance,
    min_cells: int = options.GridMinCells,
    inset: float = options.GridInset,
    topic: str | None = options.MapTopic,
    report_file: str = typer.Option(None, "--report", help="Also write the import report as JSON here."),
) -> None:
    """Turn a ROS occupancy grid (or a segment CSV) into a map YAML of facets; the report goes to stderr."""
    from localizer.io.jsontext import to_json
    from localizer.io.load import GridImport, load_map_report
    from localizer.io.outputs import OutputBatch, check_destinations

    grid = GridImport(tolerance, min_cells, inset, topic)
    # Both destinations are checked first, and both files written together at the end.
    check_destinations({"--output": output, "--report": report_file})
    m, report, kind = load_map_report(map_file, grid=grid)
    with OutputBatch() as out:
        out.add(output, map_yaml(m, _comments(map_file, report, m)))
        if report_file is not None:
            doc = report.to_dict() if report is not None else {"source": map_file, "facets": len(m.facets)}
            out.add(report_file, to_json(doc))
    if not state.get("quiet", False):
        line = report.summary() if report is not None else f"{map_file}: {len(m.facets)} facets ({kind})"
        sys.stderr.write(f"localize: {line}\n")


@handles_errors
def show_command(
    map_file: str = typer.Argument(
        ..., metavar="MAP", help="Map YAML, segment CSV or ROS map_server YAML; - for stdin."
    ),
    plot: str = options.Plot,
    normals: bool = typer.Option(
        False, "--normals", help="Plot a tick on the reflecting side of each facet."
    ),
    tolerance: float | None = options.GridTolerance,
    min_cells: int = options.GridMinCells,
    inset: float = options.GridInset,
    topic: str | None = options.MapTopic,
) -> None:
    """Print a JSON summary of a map (name, facets, landmarks, bounds); --plot draws it."""
    from localizer.io.jsontext import to_json
    from localizer.io.load import GridImport, load_map_report
    from localizer.io.outputs import OutputBatch, check_destinations

    grid = GridImport(tolerance, min_cells, inset, topic)
    check_destinations({"--plot": plot})
    m, report, kind = load_map_report(map_file, grid=grid)
    for w in m.warnings:
        log.warning(w)
    xmin, xmax, ymin, ymax = m.bounds
    doc = {
        "name": m.name,
        "source": map_file,
        "format": kind,
        "facets": len(m.facets),
        "landmarks": len(m.landmark_ids),
        "bounds": {
            "xmin": round(xmin, 6),
            "xmax": round(xmax, 6),
            "ymin": round(ymin, 6),
            "ymax": round(ymax, 6),
        },
    }
    if m.landmark_classes:
        from localizer.io.landmarkclasses import class_counts

        doc["landmark_classes"] = class_counts(m.landmark_classes)
        doc["landmarks_without_class"] = sum(1 for c in m.landmark_classes if not c)
    if report is not None:
        doc["import"] = report.to_dict()
    if m.warnings:
        doc["warnings"] = list(m.warnings)
    with OutputBatch() as out:
        if plot is not None:
            from localizer.plot.map import map_svg

            out.add(plot, map_svg(m, normals=normals))
        out.add("-", to_json(doc))


map_app.command("import", cls=LocalizeCommand)(import_command)
map_app.command("show", cls=LocalizeCommand)(show_command)
