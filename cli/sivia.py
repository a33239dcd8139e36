"""``localize sivia``: every pose consistent with range readings, guaranteed."""

from __future__ import annotations

import logging
import sys

import typer
from localize_cli import options, ros
from localize_cli.errors import state
from localize_cli.values import (
    parse_angle,
    parse_count,
    parse_domain,
    parse_number,
    parse_pose,
    parse_positive,
)

from localizer.core.angles import wrap_turn_float
from localizer.core.limits import MAX_RANGE
from localizer.errors import InconsistentDataError, InputError
from localizer.io.load import load_map
from localizer.io.outputs import OutputBatch, check_destinations
from localizer.ranges.budget import TooManyTestsError
from localizer.ranges.options import Progress, SiviaOptions
from localizer.ranges.pipeline import localize_ranges
from localizer.ranges.report import boxes_csv_chunks, boxes_json_chunks, summary, summary_json, summary_text

log = logging.getLogger("localizer")
# Readings dropped as invalid are listed one by one up to this many (all are counted).
_WARNINGS_SHOWN = 10


class _ProgressPrinter:
    """Progress lines on stderr, every couple of seconds once a run is long."""

    def __init__(self, enabled: bool, every_s: float = 2.0):
        self.enabled = enabled
        self.every_s = every_s
        self.next_s = every_s

    def __call__(self, p: Progress) -> None:
        if self.enabled and p.elapsed_s >= self.next_s:
            self.next_s = p.elapsed_s + self.every_s
            sys.stderr.write(
                f"localize: {p.elapsed_s:6.1f} s  {p.boxes_processed} boxes processed, "
                f"{p.frontier} to go, {p.inside} inside, {p.boundary} boundary\n"
            )


def _range_max(text: str) -> float:
    value = parse_positive(text, "--range-max")
    if value > MAX_RANGE:
        raise InputError(f"{text!r} is out of range (at most {MAX_RANGE:g} m)", "--range-max")
    return value


def sivia_command(
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML."),
    scan_file: str = typer.Argument(..., metavar="SCAN", help="Scan CSV or JSON (- for stdin)."),
    range_error: str = options.RangeError,
    beam_width: str = options.BeamWidth,
    angle_error: str = options.AngleError,
    outliers: str = typer.Option("0", "--outliers", help="Number of readings allowed to be wrong."),
    domain: str = typer.Option(
        None, "--domain", help="Search box x0:x1,y0:y1[,t0:t1deg] (default: map bounds, full turn)."
    ),
    eps: str = typer.Option("0.02", "--eps", help="Precision in x and y (m)."),
    eps_theta: str = typer.Option("1deg", "--eps-theta", help="Precision in heading."),
    model: str = typer.Option("sector", "--model", help="Observation model: sector or cone (first echo)."),
    range_max: str = typer.Option(
        None,
        "--range-max",
        help="Maximum range (m): readings with no return then say the beam is free (cone).",
    ),
    scan_index: str = typer.Option(
        None, "--scan-index", help="Which laser record of a CARMEN log, or scan of a ROS bag (0-based)."
    ),
    scan_time: str = typer.Option(
        None, "--scan-time", help="The CARMEN laser record (or bag scan) nearest this time (s)."
    ),
    topic: str = ros.Topic,
    base_frame: str = ros.BaseFrame,
    time_limit: str = typer.Option(
        None, "--time-limit", help="Stop after S seconds (result flagged incomplete)."
    ),
    max_boxes: str = typer.Option(
        "5000000", "--max-boxes", help="Stop after N boxes (result flagged incomplete)."
    ),
    output_format: str = options.Format,
    output: str = options.Output,
    boxes: str = typer.Option(
        None, "--boxes", help="Write the paving (CSV, or JSON if the name ends in .json)."
    ),
    plot: str = options.Plot,
    truth: str = options.Truth,
    initialpose: str = ros.InitialPose,
    hypotheses_poses: str = ros.HypothesesPoses,
    timings: bool = typer.Option(True, "--timings/--no-timings", help="Include wall times in the summary."),
) -> None:
    """Pave every pose consistent with the scan; one hypothesis per connected part."""
    if map_file == "-" and scan_file == "-":
        raise InputError("only one of MAP and SCAN can be read from stdin", "-")
    fmt = options.check_format(output_format)
    if model not in ("sector", "cone"):
        raise InputError(f"{model!r} is not sector or cone", "--model")
    defaults = options.beam_defaults(range_error, beam_width, angle_error)
    opts = SiviaOptions(
        eps=parse_positive(eps, "--eps"),
        eps_theta=parse_angle(eps_theta, "--eps-theta"),
        outliers=parse_count(outliers, "--outliers"),
        max_boxes=parse_count(max_boxes, "--max-boxes", minimum=1),
        time_limit=None
        if time_limit is None
        else parse_positive(time_limit.removesuffix("s"), "--time-limit"),
        model=model,
        range_max=None if range_max is None else _range_max(range_max),
    )
    if opts.eps_theta <= 0:
        raise InputError(f"{eps_theta!r} must be positive", "--eps-theta")
    search = parse_domain(domain) if domain is not None else None
    true_pose = parse_pose(truth, "--truth") if truth is not None else None
    # Every destination is checked before the solve, and every output written after it.
    check_destinations(
        {
            "--output": output,
            "--boxes": boxes,
            "--plot": plot,
            "--initialpose": initialpose,
            "--hypotheses-poses": hypotheses_poses,
        }
    )
    m = load_map(map_file)
    scan, bag_scan = ros.read_scan_input(
        scan_file,
        defaults,
        None if scan_index is None else parse_count(scan_index, "--scan-index"),
        None if scan_time is None else parse_number(scan_time, "--scan-time"),
        topic,
        base_frame,
    )
    for w in scan.warnings[:_WARNINGS_SHOWN]:
        log.warning(w)
    if len(scan.warnings) > _WARNINGS_SHOWN:
        log.warning("... and %d more readings dropped", len(scan.warnings) - _WARNINGS_SHOWN)
    try:
        result = localize_ranges(m, scan, search, opts, _ProgressPrinter(not state.get("quiet", False)))
    except TooManyTestsError as exc:
        raise exc.located("<stdin>" if scan_file == "-" else scan_file) from None
    if not result.paving.complete:
        log.warning(
            "stopped early (%s): the paving is a valid outer approximation, not refined to --eps",
            result.paving.stats.stop_reason,
        )
    inputs = {
        "map_file": map_file,
        "scan_file": scan_file,
        "model": model,
        "range_error_default": range_error,
        "beam_width_default": beam_width,
        "angle_error": angle_error,
        **ros.bag_inputs(bag_scan),
    }
    doc = summary(result, m, scan, inputs, timings=timings)
    if truth is not None and true_pose is not None:
        import numpy as np

        doc["truth"] = {
            "pose": {"x": true_pose[0], "y": true_pose[1], "theta": wrap_turn_float(true_pose[2])},
            "in_outer_approximation": bool(result.paving.contains(np.array([true_pose]))[0]),
        }
    # Everything is rendered before anything is written; a failure leaves no file.
    with OutputBatch() as out:
        if boxes is not None:
            out.add(boxes, boxes_json_chunks(result) if boxes.endswith(".json") else boxes_csv_chunks(result))
        if plot is not None:
            from localizer.plot.paving import localization_svg

            out.add(plot, localization_svg(result, m, scan, true_pose))
        ros.add_pose_outputs(out, result, bag_scan, initialpose, hypotheses_poses)
        out.add(output, summary_json(doc) if fmt == "json" else summary_text(doc))
    if not result.hypotheses:
        raise InconsistentDataError(
            "no pose is consistent with the readings: allow more --outliers or widen the error bounds"
        )
