"""``localize sivia``: every pose consistent with range readings, guaranteed."""

from __future__ import annotations

import logging
import sys
from typing import TYPE_CHECKING

import typer
from localize_cli import options, ros, values
from localize_cli.errors import state
from localize_cli.given import refuse_batch_options, refuse_single_scan_options, unused_bound_options
from localize_cli.values import Pose

from localizer.core.bounds import Domain, OutlierAllowance, RangeErrorModel
from localizer.core.selection import ScanSelection
from localizer.errors import InconsistentDataError, InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.ranges.hypotheses import HypothesisProgress
    from localizer.ranges.options import Progress
    pass

log = logging.getLogger("localizer")
# Readings dropped as invalid are listed one by one up to this many (all are counted).
_WARNINGS_SHOWN = 10


class _ProgressPrinter:
    """Progress lines on stderr, every couple of seconds once a run is long."""

    def __init__(self, enabled: bool, every_s: float = 2.0):
        self.enabled = enabled
        self.every_s = every_s
        self.next_s = every_s

    def __call__(self, p: Progress | HypothesisProgress) -> None:
        from localizer.ranges.hypotheses import HypothesisProgress

        if self.enabled and p.elapsed_s >= self.next_s:
            self.next_s = p.elapsed_s + self.every_s
            if isinstance(p, HypothesisProgress):
                sys.stderr.write(
                    f"localize: {p.elapsed_s:6.1f} s  hypotheses: {p.refined} of {p.total} refined\n"
                )
                return
            sys.stderr.write(
                f"localize: {p.elapsed_s:6.1f} s  {p.boxes_processed} boxes processed, "
                f"{p.frontier} to go, {p.inside} inside, {p.boundary} boundary\n"
            )


def sivia_command(
    ctx: typer.Context,
    map_file: str = typer.Argument(
        ..., metavar="MAP", help="Map YAML, segment CSV or ROS map_server YAML; - for stdin."
    ),
    scan_file: str = typer.Argument(
        ..., metavar="SCAN", help="Scan CSV or JSON, or a CARMEN log; - for stdin."
    ),
    range_error: RangeErrorModel = options.RangeError,
    beam_width: float = options.BeamWidth,
    override_bounds: bool = options.OverrideBounds,
    angle_error: float = options.AngleError,
    outliers: OutlierAllowance = options.Outliers,
    domain: Domain | None = options.SearchDomain,
    eps: float = options.Eps,
    eps_theta: float = options.EpsTheta,
    model: str = options.Model,
    range_max: float | None = options.RangeMax,
    scan_index: int | None = options.ScanIndex,
    scan_time: float | None = options.ScanTime,
    topic: str | None = ros.Topic,
    base_frame: str = ros.BaseFrame,
    time_limit: float | None = options.TimeLimit,
    max_boxes: int = options.MaxBoxes,
    jobs: int | None = options.Jobs,
    output_format: str = options.Format,
    output: str = options.Output,
    boxes: str | None = options.Boxes,
    plot: str | None = options.Plot,
    true_pose: Pose | None = options.Truth,
    initialpose: str | None = ros.InitialPose,
    hypotheses_poses: str | None = ros.HypothesesPoses,
    timings: bool = typer.Option(True, "--timings/--no-timings", help="Include wall times in the summary."),
    all_scans: bool = options.AllScans,
    scans: ScanSelection | None = options.Scans,
    dask: str | None = options.DaskAddress,
    resume: bool = options.Resume,
    summary_file: str | None = options.Summary,
    truth_from_log: bool = options.TruthFromLog,
) -> None:
    """Pave every pose consistent with the scan; one hypothesis per connected part."""
    import numpy as np

    from localizer.core.angles import wrap_turn_float
    from localizer.core.scan import BeamDefaults
    from localizer.io.load import load_map
    from localizer.io.outputs import OutputBatch, check_destinations
    from localizer.ranges.batch import used_mask
    from localizer.ranges.budget import TooManyTestsError
    from localizer.ranges.options import SiviaOptions
    from localizer.ranges.pipeline import localize_ranges
    from localizer.ranges.report import (
        boxes_csv_chunks,
        boxes_json_chunks,
        cut_warning,
        summary,
        summary_json,
        summary_text,
    )

    if map_file == "-" and scan_file == "-":
        raise InputError("only one of MAP and SCAN can be read from stdin", "-")
    defaults = BeamDefaults(range_error, beam_width, angle_error, override=override_bounds)
    inputs = {
        "map_file": map_file,
        "scan_file": scan_file,
        "model": model,
        "range_error_default": values.format_range_error(range_error),
        "beam_width_default": values.format_angle(beam_width),
        "angle_error": values.format_angle(angle_error),
        "override_bounds": override_bounds,
    }
    if all_scans or scans is not None:
        refuse_single_scan_options(
            {
                "--scan-index": scan_index is not None,
                "--scan-time": scan_time is not None,
                "--format": output_format != "json",
                "--boxes": boxes is not None,
                "--plot": plot is not None,
                "--truth": true_pose is not None,
                "--initialpose": initialpose is not None,
                "--hypotheses-poses": hypotheses_poses is not None,
            }
        )
        from localize_cli.batch import BatchRequest, run_batch

        # Cores go to worker processes, one thread each.
        opts = SiviaOptions(
            eps=eps,
            eps_theta=eps_theta,
            max_boxes=max_boxes,
            time_limit=time_limit,
            model=model,
            range_max=range_max,
            jobs=1,
        )
        request = BatchRequest(
            map_file,
            scan_file,
            scans or ScanSelection(),
            defaults,
            outliers,
            domain,
            opts,
            inputs,
            topic,
            base_frame,
            output,
            summary_file,
            jobs,
            dask,
            resume,
            truth_from_log,
            timings,
        )
        return run_batch(request)
    refuse_batch_options(
        {
            "--dask": dask is not None,
            "--resume": resume,
            "--summary": summary_file is not None,
            "--truth-from-log": truth_from_log,
        }
    )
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
    m_notes = list(m.warnings)
    scan, bag_scan = ros.read_scan_input(scan_file, defaults, scan_index, scan_time, topic, base_frame)
    for w in scan.warnings[:_WARNINGS_SHOWN]:
        log.warning(w)
    if len(scan.warnings) > _WARNINGS_SHOWN:
        log.warning("... and %d more readings dropped", len(scan.warnings) - _WARNINGS_SHOWN)
    notes = [*m_notes, *scan.notes, *unused_bound_options(ctx, scan)]
    for note in notes:
        log.warning(note)
    opts = SiviaOptions(
        eps=eps,
        eps_theta=eps_theta,
        outliers=outliers.of(int(used_mask(scan, model, range_max).sum())),
        max_boxes=max_boxes,
        time_limit=time_limit,
        model=model,
        range_max=range_max,
        jobs=jobs,
    )
    try:
        result = localize_ranges(m, scan, domain, opts, _ProgressPrinter(not state.get("quiet", False)))
    except TooManyTestsError as exc:
        raise exc.located("<stdin>" if scan_file == "-" else scan_file) from None
    if not result.paving.complete:
        log.warning(
            "stopped early (%s): the paving is a valid outer approximation, not refined to --eps",
            result.paving.stats.stop_reason,
        )
    if result.hypotheses_cut:
        log.warning(cut_warning(result.hypotheses_cut, len(result.hypotheses)))
    doc = summary(result, m, scan, {**inputs, **ros.bag_inputs(bag_scan)}, timings=timings, notes=notes)
    if true_pose is not None:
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
        out.add(output, summary_json(doc) if output_format == "json" else summary_text(doc))
    if not result.hypotheses:
        raise InconsistentDataError(
            "no pose is consistent with the readings: allow more --outliers or widen the error bounds, "
            "and check the facet orientation (a facet reflects on the left of A→B; `localize map show` "
            "warns about facets facing no free space)"
        )
