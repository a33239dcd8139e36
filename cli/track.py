"""``localize track MAP LOG``: guaranteed tracking through motion (set observer)."""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from typing import TYPE_CHECKING

import typer
from localize_cli import options, ros
from localize_cli.errors import state
from localize_cli.values import HeadingBound, Pose

from localizer.core.bounds import Domain, OutlierAllowance, RangeErrorModel
from localizer.core.selection import ScanSelection
from localizer.errors import InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.core.map import Map
    from localizer.io.load import TrackLog
    from localizer.tracking.source import TrackStep

log = logging.getLogger("localizer")

BearingError = options.option(
    None,
    "--bearing-error",
    parse=options.bearing_sigma,
    metavar="ANGLE",
    help="Bound on each bearing's error, e.g. 2deg (a bearings file as LOG; required there).",
)
Anonymous = typer.Option(
    False, "--anonymous", help="Unknown association: any landmark may explain a bearing (a bearings file)."
)


def _bearing_steps(
    found: TrackLog,
    m: Map,
    map_file: str,
    bearing_error: float | None,
    anonymous: bool,
    range_error: RangeErrorModel,
    selection: ScanSelection | None,
) -> list[TrackStep]:
    """The steps of a bearings log, after the checks that name the command's inputs."""
    from localizer.io.bearinglog import parse_bearing_log
    from localizer.tracking.bearingsource import bearing_steps

    if not m.landmark_ids:
        raise InputError("map has no landmarks to take bearings to", map_file)
    if bearing_error is None:
        raise InputError(
            "a bearings file needs the bound on each bearing's error, e.g. --bearing-error 2deg",
            "--bearing-error",
        )
    bearing_log = parse_bearing_log(found.text, found.source, m.landmark_ids, anonymous, m.class_members())
    return bearing_steps(bearing_log, m, bearing_error, anonymous, range_error, selection)


class _Progress:
    """``scan k of n``, rate and ETA on stderr, about once a second."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = total, enabled
        self.start = time.perf_counter()
        self.last = -math.inf

    def __call__(self, done: int, status: str) -> None:
        now = time.perf_counter()
        if not self.enabled or (now - self.last < 1.0 and done < self.total):
            return
        self.last = now
        rate = done / max(now - self.start, 1e-9)
        eta = (self.total - done) / rate if rate > 0 else math.inf
        sys.stderr.write(
            f"localize: scan {done} of {self.total}  {rate:.2f} scans/s  ETA {eta:.0f} s  ({status})\n"
        )


def track_command(
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML, segment CSV or ROS map_server YAML."),
    log_file: str = typer.Argument(
        ...,
        metavar="LOG",
        help="CARMEN log (.log, .log.gz) with ODOM and laser records, a ROS bag (LaserScan, Odometry), "
        "or a bearings file (CSV or JSON) with odom_x, odom_y, odom_theta per scan.",
    ),
    topic: str | None = ros.Topic,
    odom_topic: str = options.OdomTopic,
    base_frame: str = ros.BaseFrame,
    odometry_error: RangeErrorModel = options.OdometryError,
    odometry_error_theta: HeadingBound = options.OdometryErrorTheta,
    outliers: OutlierAllowance = options.Outliers,
    range_error: RangeErrorModel = options.RangeError,
    bearing_error: float | None = BearingError,
    anonymous: bool = Anonymous,
    beam_width: float = options.BeamWidth,
    angle_error: float = options.AngleError,
    override_bounds: bool = options.OverrideBounds,
    model: str = options.Model,
    range_max: float | None = options.RangeMax,
    eps: float = options.TrackEps,
    eps_theta: float = options.TrackEpsTheta,
    max_readings: int | None = options.MaxReadings,
    domain: Domain | None = options.SearchDomain,
    init: Pose | None = options.InitPose,
    init_radius: float = options.InitRadius,
    init_theta_radius: float = options.InitThetaRadius,
    bad_scans: int = options.BadScans,
    no_relocalize: bool = typer.Option(
        False, "--no-relocalize", help="Stop when lost instead of re-initializing."
    ),
    smooth: bool = typer.Option(
        False, "--smooth", help="Backward smoothing pass after the last scan (in the summary)."
    ),
    truth_from_log: bool = options.TruthFromLog,
    scans: ScanSelection | None = options.Scans,
    time_limit: float | None = options.ScanTimeLimit,
    max_cells: int = options.MaxCells,
    jobs: int | None = options.Jobs,
    summary: str | None = options.Summary,
    plot: str | None = options.Plot,
    output: str = options.Output,
    timings: bool = typer.Option(True, "--timings/--no-timings", help="Include wall times."),
) -> None:
    """Track the robot through a log: one guaranteed pose set per scan (JSON Lines)."""
    from localizer.core.scan import BeamDefaults
    from localizer.io.jsontext import clean_json, to_json
    from localizer.io.load import load_map, read_track_log
    from localizer.io.outputs import OutputBatch, check_destinations
    from localizer.ranges.options import SiviaOptions
    from localizer.tracking.observer import LOST, InitialRegion, Observer, TrackOptions
    from localizer.tracking.odometry import OdometryErrorModel
    from localizer.tracking.report import record_json, totals
    from localizer.tracking.source import bag_steps, carmen_steps

    defaults = BeamDefaults(range_error, beam_width, angle_error, override=override_bounds)
    a, b, c = odometry_error_theta
    sopt = SiviaOptions(
        eps=eps, eps_theta=eps_theta, model=model, range_max=range_max, time_limit=time_limit, jobs=jobs
    )
    region = None if init is None else InitialRegion(init, init_radius, init_theta_radius)
    topt = TrackOptions(
        sivia=sopt,
        odometry=OdometryErrorModel(odometry_error.absolute, odometry_error.relative, a, b, c),
        outliers=outliers,
        domain=domain,
        init=region,
        bad_scans=bad_scans,
        relocalize=not no_relocalize,
        max_cells=max_cells,
        max_readings=max_readings,
    )
    selection = scans
    check_destinations({"--output": output, "--summary": summary, "--plot": plot})
    m = load_map(map_file)
    found = read_track_log(log_file)
    if found.kind != "bearings":
        for flag, given in (("--bearing-error", bearing_error is not None), ("--anonymous", anonymous)):
            if given:
                raise InputError(f"{flag} needs a bearings file as LOG", flag)
    if found.kind == "ros-bag":
        steps, notes = bag_steps(
            log_file, defaults, selection, topic=topic, odom_topic=odom_topic, base_frame=base_frame
        )
        for note in notes:
            log.warning(note)
        if truth_from_log:
            log.warning("a ROS bag logs no reference pose: --truth-from-log has nothing to check")
    elif found.kind == "bearings":
        steps = _bearing_steps(found, m, map_file, bearing_error, anonymous, range_error, selection)
    else:
        assert found.text is not None
        steps = carmen_steps(found.text, found.source, defaults, selection)
    del found
    obs = Observer(m, topt)
    progress = _Progress(len(steps), not state.get("quiet", False))
    records = []
    # Lines go to stdout as they come; to a file, all at once at the end (no partial file).
    lines: list[str] = []
    for k, step in enumerate(steps):
        rec = obs.update(step)
        records.append(rec)
        line = json.dumps(clean_json(record_json(rec, truth_from_log, timings)), separators=(",", ":")) + "\n"
        if output == "-":
            sys.stdout.write(line)
            sys.stdout.flush()
        else:
            lines.append(line)
        progress(k + 1, rec.status)
        if obs.stopped:
            log.warning("lost at scan %d and --no-relocalize: stopping", step.index)
            break
    smoothing = None
    if smooth and records:
        from localizer.tracking.smooth import smooth as run_smoothing

        smoothing = run_smoothing(records, topt.odometry, obs.grid, topt.max_cells)
    duration = steps[-1].t - steps[0].t if len(steps) > 1 else None
    with OutputBatch() as out:
        if output != "-":
            out.add(output, "".join(lines))
        if summary is not None:
            out.add(summary, to_json(totals(records, truth_from_log, smoothing, duration)))
        if plot is not None:
            from localizer.plot.track import track_svg

            out.add(plot, track_svg(m, records, smoothing))
    if records and records[-1].status == LOST:
        raise typer.Exit(1)
