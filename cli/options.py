"""Options shared by several subcommands, defined once.

Unit-bearing values are taken as text and parsed by :mod:`localizer.core.bounds`,
so that a bad value gets the same one-line message as any other bad input.
"""

from __future__ import annotations

import typer
from localize_cli.values import parse_angle, parse_range_error

from localizer.core.scan import BeamDefaults

RangeError = typer.Option(
    "2%", "--range-error", help="Range error bound where the scan gives none: 2%, 0.05 (m) or 0.03+1%."
)
BeamWidth = typer.Option("20deg", "--beam-width", help="Full beam aperture where the scan gives none.")
AngleError = typer.Option("0deg", "--angle-error", help="Extra uncertainty on each beam direction.")
Format = typer.Option("json", "--format", help="Summary format on stdout: json or text.")
Output = typer.Option("-", "--output", "-o", help="Where to write the result; - is stdout.")
Plot = typer.Option(None, "--plot", help="Write an SVG plot to this file.")
Truth = typer.Option(None, "--truth", help="True pose X,Y,THETA to draw on the plot (THETA rad, or 30deg).")
Seed = typer.Option(0, "--seed", help="Random seed (outputs are reproducible for a given seed).")


def beam_defaults(range_error: str, beam_width: str, angle_error: str) -> BeamDefaults:
    """Build the per-beam defaults from the shared option values."""
    width = parse_angle(beam_width, "--beam-width")
    if not 0 <= width < 3.14159:
        from localizer.errors import InputError

        raise InputError(f"{beam_width!r} must be in [0, 180) degrees", "--beam-width")
    angle = parse_angle(angle_error, "--angle-error")
    if angle < 0:
        from localizer.errors import InputError

        raise InputError(f"{angle_error!r} must not be negative", "--angle-error")
    return BeamDefaults(parse_range_error(range_error), width, angle)


def check_format(value: str) -> str:
    """Validate ``--format``."""
    if value not in ("json", "text"):
        from localizer.errors import InputError

        raise InputError(f"{value!r} is not json or text", "--format")
    return value
