"""``localize simulate``: the measurements a robot would get at a pose."""

from __future__ import annotations

import logging
import math
import re

import numpy as np
import typer
from localize_cli import options
from localize_cli.values import parse_angle, parse_count, parse_pose, parse_positive, parse_range_error

from localizer.core.limits import MAX_BEAMS, MAX_RANGE
from localizer.errors import InputError
from localizer.io.load import load_map, load_scan
from localizer.io.outputs import check_destination, write_text_atomic
from localizer.io.scanfile import scan_to_csv
from localizer.simulate.ranges import layout_from_scan, simulate_scan, sonar_ring

log = logging.getLogger("localizer")


def simulate_command(
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML (- for stdin)."),
    pose: str = typer.Option(..., "--pose", help="Robot pose X,Y,THETA (THETA rad, or 30deg)."),
    sensors: str = typer.Option("24", "--sensors", help="Number of sensors in a ring, or a layout CSV file."),
    ring_radius: str = typer.Option("0", "--ring-radius", help="Radius of the sensor ring (m)."),
    range_error: str = options.RangeError,
    beam_width: str = options.BeamWidth,
    max_range: str = typer.Option("10", "--max-range", help="Readings beyond this are no return (m)."),
    model: str = typer.Option("sector", "--model", help="sector (central ray) or cone (first echo)."),
    noise: str = typer.Option("1", "--noise", help="Fraction of the error bound used by the noise."),
    outliers: str = typer.Option("0", "--outliers", help="Number of readings to corrupt."),
    outlier_kind: str = typer.Option("mixed", "--outlier-kind", help="max, short or mixed."),
    bearings: bool = typer.Option(False, "--bearings", help="Write landmark bearings instead of ranges."),
    sigma: str = typer.Option("1deg", "--sigma", help="Bearing noise (standard deviation), with --bearings."),
    fov: str = typer.Option("360deg", "--fov", help="Camera field of view, with --bearings."),
    seed: int = options.Seed,
    output: str = options.Output,
) -> None:
    """Write the scan (CSV) a robot at --pose would get; it feeds `localize sivia` unchanged."""
    x, y, theta = parse_pose(pose)
    if seed < 0:
        raise InputError(f"{seed} must not be negative", "--seed")
    n_out = parse_count(outliers, "--outliers")
    check_destination(output, "--output")
    m = load_map(map_file)
    rng = np.random.default_rng(seed)
    if bearings:
        from localizer.simulate.bearings import simulate_bearings

        text = simulate_bearings(
            m, (x, y, theta), parse_angle(sigma, "--sigma"), n_out, rng, fov=parse_angle(fov, "--fov")
        )
        write_text_atomic(output, text)
        return
    if model not in ("sector", "cone"):
        raise InputError(f"{model!r} is not sector or cone", "--model")
    if outlier_kind not in ("max", "short", "mixed"):
        raise InputError(f"{outlier_kind!r} is not max, short or mixed", "--outlier-kind")
    if not len(m.facets):
        raise InputError("map has no facets to measure", map_file)
    width = parse_angle(beam_width, "--beam-width")
    if not 0 <= width < math.pi:
        raise InputError(f"{beam_width!r} must be in [0, 180) degrees", "--beam-width")
    if re.fullmatch(r"\s*[0-9]+\s*", sensors):
        count = parse_count(sensors, "--sensors", minimum=1)
        if count > MAX_BEAMS:
            raise InputError(f"{count} sensors: at most {MAX_BEAMS}", "--sensors")
        radius = parse_number_m(ring_radius, "--ring-radius")
        if radius > 1e3:
            raise InputError(f"{ring_radius!r} m is not the radius of a robot", "--ring-radius")
        layout = sonar_ring(count, radius, width)
    else:
        from localizer.core.scan import BeamDefaults

        layout = layout_from_scan(load_scan(sensors, BeamDefaults(beam_width=width)))
    scan, corrupted = simulate_scan(
        m.facets,
        layout,
        (x, y, theta),
        parse_range_error(range_error),
        rng,
        max_range=_max_range(max_range),
        model=model,
        noise=float(parse_number_m(noise, "--noise")),
        outliers=n_out,
        outlier_kind=outlier_kind,
    )
    log.info("simulated %d readings, %d corrupted", len(scan), int(corrupted.sum()))
    write_text_atomic(output, scan_to_csv(scan))


def _max_range(text: str) -> float:
    value = parse_positive(text, "--max-range")
    if value > MAX_RANGE:
        raise InputError(f"{text!r} is out of range (at most {MAX_RANGE:g} m)", "--max-range")
    return value


def parse_number_m(text: str, what: str) -> float:
    """A non-negative number (metres or a fraction)."""
    from localize_cli.values import parse_number

    value = parse_number(str(text).removesuffix("m"), what)
    if value < 0:
        raise InputError(f"{text!r} must not be negative", what)
    return value
