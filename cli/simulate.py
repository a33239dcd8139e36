"""``localize simulate``: the measurements a robot would get at a pose."""

from __future__ import annotations

import logging
import re
from typing import TYPE_CHECKING

import typer
from localize_cli import options
from localize_cli.given import given
from localize_cli.values import Pose, parse_count

from localizer.core.bounds import RangeErrorModel
from localizer.core.limits import MAX_BEAMS, MAX_MOUNT
from localizer.errors import InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    pass

log = logging.getLogger("localizer")


def simulate_command(
    ctx: typer.Context,
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML (- for stdin)."),
    pose: Pose = options.Pose,
    sensors: str = typer.Option("24", "--sensors", help="Number of sensors in a ring, or a layout CSV file."),
    ring_radius: float = options.RingRadius,
    range_error: RangeErrorModel = options.RangeError,
    beam_width: float = options.BeamWidth,
    range_max: float = options.SimulatedRangeMax,
    range_max_alias: float | None = options.SimulatedRangeMaxAlias,
    model: str = options.Model,
    noise: float = options.Noise,
    outliers: int = options.CorruptedReadings,
    outlier_kind: str = options.OutlierKind,
    bearings: bool = typer.Option(False, "--bearings", help="Write landmark bearings instead of ranges."),
    as_classes: bool = typer.Option(
        False, "--as-classes", help="With --bearings: name each landmark's class where the map gives one."
    ),
    sigma: float = options.SimulatedSigma,
    fov: float = options.FieldOfView,
    seed: int = options.Seed,
    output: str = options.Output,
) -> None:
    """Write the scan (CSV) a robot at --pose would get; it feeds `localize sivia` unchanged."""
    import numpy as np

    from localizer.core.scan import BeamDefaults
    from localizer.io.bearingsfile import bearings_to_csv
    from localizer.io.load import load_map, load_sensor_layout
    from localizer.io.outputs import check_destination, write_text_atomic
    from localizer.io.scanfile import scan_to_csv
    from localizer.simulate.ranges import layout_from_scan, simulate_scan, sonar_ring

    x, y, theta = pose
    if seed < 0:
        raise InputError(f"{seed} must not be negative", "--seed")
    n_out = outliers
    check_destination(output, "--output")
    m = load_map(map_file)
    for w in m.warnings:
        log.warning(w)
    if not bearings:
        for name, flag in (("sigma", "--sigma"), ("fov", "--fov"), ("as_classes", "--as-classes")):
            if given(ctx, name):
                log.warning("%s is not used: it applies with --bearings only", flag)
    rng = np.random.default_rng(seed)
    if bearings:
        from localizer.simulate.bearings import as_classes as class_labels
        from localizer.simulate.bearings import simulate_bearings

        sim = simulate_bearings(m, (x, y, theta), sigma, n_out, rng, fov=fov)
        labels = class_labels(m, sim.landmark_ids) if as_classes else sim.landmark_ids
        text = bearings_to_csv(labels, sim.bearings, sim.sigma)
        write_text_atomic(output, text)
        return
    if not len(m.facets):
        raise InputError("map has no facets to measure", map_file)
    width = beam_width
    if re.fullmatch(r"\s*[0-9]+\s*", sensors):
        count = parse_count(sensors, "--sensors", minimum=1)
        if count > MAX_BEAMS:
            raise InputError(f"{count} sensors: at most {MAX_BEAMS}", "--sensors")
        radius = ring_radius
        if radius > MAX_MOUNT:
            raise InputError(f"{ring_radius!r} m is not the radius of a robot", "--ring-radius")
        layout = sonar_ring(count, radius, width)
    else:
        layout_scan = load_sensor_layout(sensors, BeamDefaults(beam_width=width))
        if given(ctx, "beam_width") and layout_scan.file_beam_widths:
            log.warning(
                "--beam-width applies to %d of %d sensors: the others have a beam_width column in %s",
                len(layout_scan) - layout_scan.file_beam_widths,
                len(layout_scan),
                sensors,
            )
        layout = layout_from_scan(layout_scan)
    scan, corrupted = simulate_scan(
        m.facets,
        layout,
        (x, y, theta),
        range_error,
        rng,
        max_range=range_max if range_max_alias is None else range_max_alias,
        model=model,
        noise=noise,
        outliers=n_out,
        outlier_kind=outlier_kind,
    )
    for note in scan.notes:
        log.warning(note)
    log.info("simulated %d readings, %d corrupted", len(scan), int(corrupted.sum()))
    write_text_atomic(output, scan_to_csv(scan))
