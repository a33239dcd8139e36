"""Options defined once, each with the parser of its kind of value.

Every option hands its command a typed value (metres, radians, a bound model,
a pose, a domain), parsed by :mod:`localize_cli.values`; ``--help`` shows what
each one takes (``METRES``, ``ANGLE``, ``N``, ``PATH``). A bad value is the
same one-line message as any other bad input: the parser's
:class:`~localizer.errors.InputError` travels past click's own value errors as
:class:`OptionValueError`, and the application reports it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import typer
from localize_cli import values

from localizer.core.limits import MAX_RANGE
from localizer.errors import InputError
from localizer.tracking.defaults import TRACK_EPS, TRACK_EPS_THETA, TRACK_MAX_READINGS

#: Output formats of a summary on stdout.
FORMATS = ("json", "text")
#: Observation models of a range reading (METHOD.md §1.3).
MODELS = ("sector", "cone")


class OptionValueError(Exception):
    """An option's value was refused; ``error`` says why, naming the option.

    Not a ``ValueError``: click turns those into its own, less precise message.
    """

    def __init__(self, error: InputError):
        super().__init__(str(error))
        self.error = error


def parser(parse: Callable[[str, str], Any], flag: str) -> Callable[[Any], Any]:
    """A typer ``parser`` that reads a value with ``parse(text, flag)``."""

    def convert(value: Any) -> Any:
        if not isinstance(value, str):  # a default given as a value, or already converted
            return value
        try:
            return parse(value, flag)
        except InputError as exc:
            raise OptionValueError(exc) from None

    return convert


def option(
    default: Any, *names: str, parse: Callable[[str, str], Any], metavar: str, help: str, **kw: Any
) -> Any:
    """A ``typer.Option`` whose value is parsed by ``parse`` (messages name the first long name)."""
    flag = next(n for n in names if n.startswith("--"))
    return typer.Option(default, *names, parser=parser(parse, flag), metavar=metavar, help=help, **kw)


# --- parsers for one kind of value each -------------------------------------------------------


def choice(allowed: tuple[str, ...]) -> Callable[[str, str], str]:
    """A parser accepting one of ``allowed``."""

    def parse(text: str, what: str) -> str:
        if text not in allowed:
            raise InputError(f"{text!r} is not {', '.join(allowed[:-1])} or {allowed[-1]}", what)
        return text

    return parse


def positive_length(text: str, what: str) -> float:
    """A length strictly above zero."""
    return values.parse_length(text, what, positive=True)


def length(text: str, what: str) -> float:
    """A length, zero or more."""
    return values.parse_length(text, what)


def positive_angle(text: str, what: str) -> float:
    """An angle strictly above zero."""
    value = values.parse_angle(text, what)
    if value <= 0:
        raise InputError(f"{text!r} must be positive", what)
    return value


def nonnegative_angle(text: str, what: str) -> float:
    """An angle, zero or more."""
    value = values.parse_angle(text, what)
    if value < 0:
        raise InputError(f"{text!r} must not be negative", what)
    return value


def aperture(text: str, what: str) -> float:
    """A full beam aperture, in [0, 180) degrees."""
    value = values.parse_angle(text, what)
    if not 0 <= value < math.pi:
        raise InputError(f"{text!r} must be in [0, 180) degrees", what)
    return value


def bearing_sigma(text: str, what: str) -> float:
    """A bearing noise: an angle above zero and below half a turn."""
    value = values.parse_angle(text, what)
    if not 0 < value < math.pi:
        raise InputError(f"{text!r} must be positive and below 180deg", what)
    return value


def count(text: str, what: str) -> int:
    """A whole number, zero or more."""
    return values.parse_count(text, what)


def at_least_one(text: str, what: str) -> int:
    """A whole number, one or more."""
    return values.parse_count(text, what, minimum=1)


def count_or_all(text: str, what: str) -> int | None:
    """A whole number, one or more, or ``all`` (``None``)."""
    return None if text.strip().lower() == "all" else values.parse_count(text, what, minimum=1)


def range_max(text: str, what: str) -> float:
    """A maximum range, positive and within the largest reading accepted."""
    value = values.parse_positive(text, what)
    if value > MAX_RANGE:
        raise InputError(f"{text!r} is out of range (at most {MAX_RANGE:g} m)", what)
    return value


def fraction(text: str, what: str) -> float:
    """A share, zero or more (1 is all of it)."""
    value = values.parse_number(text, what)
    if value < 0:
        raise InputError(f"{text!r} must not be negative", what)
    return value


def seconds(text: str, what: str) -> float:
    """A positive duration; ``s`` may follow the number."""
    return values.parse_positive(text.removesuffix("s"), what)


# --- the options shared by several commands ---------------------------------------------------

RangeError = option(
    "2%",
    "--range-error",
    parse=values.parse_range_error,
    metavar="BOUND",
    help="Range error bound where the scan gives none (all beams with --override-bounds): 2% (of the "
    "reading), 0.05 or 5cm (a bare number is metres: 5 is 5 m) or 0.03+1%.",
)
BeamWidth = option(
    "20deg",
    "--beam-width",
    parse=aperture,
    metavar="ANGLE",
    help="Full beam aperture where the scan gives none (all beams with --override-bounds).",
)
OverrideBounds = typer.Option(
    False,
    "--override-bounds",
    help="Apply --range-error and --beam-width to every beam, even where the scan file gives its own.",
)
AngleError = option(
    "0deg",
    "--angle-error",
    parse=nonnegative_angle,
    metavar="ANGLE",
    help="Extra uncertainty on each beam direction.",
)
Model = option(
    "sector",
    "--model",
    parse=choice(MODELS),
    metavar="sector|cone",
    help="Observation model: sector or cone (first echo).",
)
Format = option(
    "json",
    "--format",
    parse=choice(FORMATS),
    metavar="json|text",
    help="Summary format on stdout: json or text.",
)
Output = typer.Option("-", "--output", "-o", metavar="PATH", help="Where to write the result; - is stdout.")


def svg_path(text: str, what: str) -> str:
    """A plot destination: an SVG file (the plots are SVG text; another suffix would mislabel it)."""
    suffix = text.rsplit(".", 1)[-1].lower() if "." in text.rsplit("/", 1)[-1] else ""
    if suffix != "svg":
        raise InputError(f"{text!r}: plots are written as SVG; name the file *.svg", what)
    return text


Plot = option(None, "--plot", parse=svg_path, metavar="PATH.svg", help="Write an SVG plot to this file.")
Truth = option(
    None,
    "--truth",
    parse=values.parse_pose,
    metavar="X,Y,THETA",
    help="A known pose: the summary says whether the result covers it (truth.in_outer_approximation), "
    "and the plot draws it (THETA rad, or 30deg).",
)
Seed = typer.Option(0, "--seed", metavar="N", help="Random seed (outputs are reproducible for a given seed).")

Outliers = option(
    "0",
    "--outliers",
    parse=values.parse_allowance,
    metavar="N|P%",
    help="Readings allowed to be wrong: a number, or a share of the readings used (rounded down).",
)
SearchDomain = option(
    None,
    "--domain",
    parse=values.parse_domain,
    metavar="X0:X1,Y0:Y1[,T0:T1deg]",
    help="Search box (default: map bounds, full turn); the heading range needs a unit.",
)
Eps = option(
    "0.02",
    "--eps",
    parse=positive_length,
    metavar="METRES",
    help="Precision in x and y (m, cm, mm).",
)
EpsTheta = option("1deg", "--eps-theta", parse=positive_angle, metavar="ANGLE", help="Precision in heading.")
RangeMax = option(
    None,
    "--range-max",
    parse=range_max,
    metavar="METRES",
    help="Maximum range: readings with no return then say the beam is free (cone).",
)
ScanIndex = option(
    None,
    "--scan-index",
    parse=count,
    metavar="N",
    help="Which laser record of a CARMEN log, or scan of a ROS bag (0-based).",
)
ScanTime = option(
    None,
    "--scan-time",
    parse=values.parse_number,
    metavar="SECONDS",
    help="The CARMEN laser record (or bag scan) nearest this time (s).",
)
TimeLimit = option(
    None,
    "--time-limit",
    parse=seconds,
    metavar="SECONDS",
    help="Stop after S seconds (result flagged incomplete).",
)
Jobs = option(
    None,
    "--jobs",
    parse=at_least_one,
    metavar="N",
    help="Cores to use [all]: threads of the compiled core for one scan, worker processes for a batch; "
    "the result does not depend on it.",
)
MaxBoxes = option(
    "5000000",
    "--max-boxes",
    parse=at_least_one,
    metavar="N",
    help="Stop after N boxes (result flagged incomplete).",
)
Boxes = typer.Option(
    None, "--boxes", metavar="PATH", help="Write the paving (CSV, or JSON if the name ends in .json)."
)
BearingSigma = option(
    None,
    "--sigma",
    parse=bearing_sigma,
    metavar="ANGLE",
    help="Bearing noise (std), e.g. 1deg, where the file gives none; default: estimated.",
)

# --- simulate ---------------------------------------------------------------------------------

Pose = option(
    ..., "--pose", parse=values.parse_pose, metavar="X,Y,THETA", help="Robot pose (THETA rad, or 30deg)."
)
RingRadius = option("0", "--ring-radius", parse=length, metavar="METRES", help="Radius of the sensor ring.")
SimulatedRangeMax = option(
    "10", "--range-max", parse=range_max, metavar="METRES", help="Readings beyond this are no return."
)
# The name this option had before it matched sivia's --range-max.
SimulatedRangeMaxAlias = option(None, "--max-range", parse=range_max, metavar="METRES", help="", hidden=True)
Noise = option(
    "1", "--noise", parse=fraction, metavar="SHARE", help="Fraction of the error bound used by the noise."
)
CorruptedReadings = option("0", "--outliers", parse=count, metavar="N", help="Number of readings to corrupt.")
OutlierKind = option(
    "mixed",
    "--outlier-kind",
    parse=choice(("max", "short", "mixed")),
    metavar="max|short|mixed",
    help="What a corrupted reading reads: the maximum range, something short, or either.",
)
SimulatedSigma = option(
    "1deg",
    "--sigma",
    parse=values.parse_angle,
    metavar="ANGLE",
    help="Bearing noise (standard deviation), with --bearings.",
)
FieldOfView = option(
    "360deg",
    "--fov",
    parse=values.parse_angle,
    metavar="ANGLE",
    help="Camera field of view, with --bearings.",
)

# --- map import and show ----------------------------------------------------------------------

GridTolerance = option(
    None,
    "--tolerance",
    parse=length,
    metavar="METRES",
    help="ROS grids: how far facets may stray from the cell boundary [one cell].",
)
GridMinCells = option(
    "1",
    "--min-cells",
    parse=at_least_one,
    metavar="N",
    help="ROS grids: leave out occupied regions of fewer cells.",
)
GridInset = option(
    "0",
    "--inset",
    parse=length,
    metavar="METRES",
    help="ROS grids: move facets this far into the occupied cells (half a cell: onto their centres).",
)

# --- track ------------------------------------------------------------------------------------

OdometryError = option(
    "0.05+10%",
    "--odometry-error",
    parse=values.parse_range_error,
    metavar="BOUND",
    help="Bound on each translation component of an increment: metres + share of the distance.",
)
OdometryErrorTheta = option(
    "2deg+10%",
    "--odometry-error-theta",
    parse=values.parse_heading_error,
    metavar="ANGLE+P%[+ANGLE/m]",
    help="Heading bound of an increment: angle + share of the rotation (+ angle per metre).",
)
InitPose = option(
    None,
    "--init",
    parse=values.parse_pose,
    metavar="X,Y,THETA",
    help="Known start pose (default: global localization on the first scan).",
)
InitRadius = option(
    "0.5", "--init-radius", parse=length, metavar="METRES", help="Start region half-size in x and y."
)
InitThetaRadius = option(
    "10deg",
    "--init-theta-radius",
    parse=nonnegative_angle,
    metavar="ANGLE",
    help="Start region half-width in heading.",
)
BadScans = option(
    "2",
    "--bad-scans",
    parse=count,
    metavar="K",
    help="Consecutive scans allowed to contradict the prediction.",
)
TruthFromLog = typer.Option(
    False, "--truth-from-log", help="Check each set against the pose logged with the scan (corrected logs)."
)
Scans = option(
    None,
    "--scans",
    parse=values.parse_scan_selection,
    metavar="START:STOP[:STEP]",
    help="Which laser records (0-based, STOP excluded).",
)
ScanTimeLimit = option(
    None,
    "--time-limit",
    parse=seconds,
    metavar="SECONDS",
    help="Solver time limit per scan; the sets stay guaranteed (flagged incomplete).",
)
MaxCells = option(
    "20000",
    "--max-cells",
    parse=at_least_one,
    metavar="N",
    help="Bound on the predicted cells (the grid coarsens past it).",
)
# A tracker's precision and readings (localizer.tracking.defaults): coarser than one localization's.
TrackEps = option(
    f"{TRACK_EPS:g}",
    "--eps",
    parse=positive_length,
    metavar="METRES",
    help="Precision of each correction in x and y (m, cm, mm); the set is carried on cells of 4 eps.",
)
TrackEpsTheta = option(
    f"{math.degrees(TRACK_EPS_THETA):g}deg",
    "--eps-theta",
    parse=positive_angle,
    metavar="ANGLE",
    help="Precision of each correction in heading.",
)
MaxReadings = option(
    str(TRACK_MAX_READINGS),
    "--max-readings",
    parse=count_or_all,
    metavar="N|all",
    help="Readings of a scan used per correction, evenly spaced (fewer: faster, still guaranteed).",
)
Summary = typer.Option(None, "--summary", metavar="PATH", help="Write the run totals (JSON) to this file.")
MapTopic = typer.Option(
    None, "--topic", metavar="TOPIC", help="ROS bag: the nav_msgs/OccupancyGrid topic [/map]."
)
OdomTopic = typer.Option(
    "/odom", "--odom-topic", metavar="TOPIC", help="ROS bag: the nav_msgs/Odometry topic of the increments."
)

# --- sivia over a whole log (batches) ---------------------------------------------------------

AllScans = typer.Option(False, "--all-scans", help="Localize every scan of the log or bag (JSON Lines).")
DaskAddress = typer.Option(
    None,
    "--dask",
    metavar="ADDRESS",
    help="Run a batch on this Dask scheduler (tcp://host:8786); needs localize[dask].",
)
Resume = typer.Option(
    False, "--resume", help="Skip the scans already in the output file, and append the others."
)

# --- bearings: guaranteed sets ----------------------------------------------------------------

Guaranteed = typer.Option(
    False, "--guaranteed", help="Every pose consistent with the bearings within --bearing-error (a paving)."
)
BearingError = option(
    None,
    "--bearing-error",
    parse=bearing_sigma,
    metavar="ANGLE",
    help="Bound on each bearing's error, e.g. 2deg (with --guaranteed).",
)
Anonymous = typer.Option(
    False, "--anonymous", help="Unknown association: any landmark may explain a bearing (with --guaranteed)."
)
