"""``localize track MAP LOG``: guaranteed tracking through motion (set observer)."""

from __future__ import annotations

import json
import logging
import math
import sys
import time

import typer
from localize_cli import options
from localize_cli.errors import state
from localize_cli.values import (
    parse_angle,
    parse_count,
    parse_domain,
    parse_pose,
    parse_positive,
    parse_range_error,
)

from localizer.errors import InputError
from localizer.io.carmen import looks_like_carmen
from localizer.io.load import load_map
from localizer.io.outputs import OutputBatch, check_destinations, clean_json, to_json
from localizer.io.text import read_gzip_text, read_text
from localizer.ranges.options import SiviaOptions
from localizer.tracking.observer import LOST, InitialRegion, Observer, TrackOptions
from localizer.tracking.odometry import OdometryErrorModel, parse_heading_error
from localizer.tracking.report import record_json, totals
from localizer.tracking.source import ScanSelection, carmen_steps

log = logging.getLogger("localizer")


def parse_scans(text: str, what: str = "--scans") -> ScanSelection:
    """``START:STOP[:STEP]`` (either end may be empty)."""
    parts = str(text).split(":")
    if len(parts) not in (2, 3):
        raise InputError(f"{text!r} is not START:STOP[:STEP]", what)
    start = parse_count(parts[0], what) if parts[0].strip() else 0
    stop = parse_count(parts[1], what) if parts[1].strip() else None
    step = parse_count(parts[2], what, minimum=1) if len(parts) == 3 and parts[2].strip() else 1
    if stop is not None and stop <= start:
        raise InputError(f"{text!r}: STOP must be greater than START", what)
    return ScanSelection(start, stop, step)


def parse_outliers(text: str, what: str = "--outliers") -> tuple[int, float | None]:
    """``N`` readings, or ``P%`` of the readings used in each scan."""
    s = str(text).strip()
    if s.endswith("%"):
        share = parse_positive(s[:-1], what) / 100.0 if s[:-1].strip() not in ("0", "0.0") else 0.0
        if share >= 1:
            raise InputError(f"{text!r} leaves no reading to trust", what)
        return 0, share
    return parse_count(s, what), None


def _read_log(path: str) -> tuple[str, str]:
    if path != "-" and path.endswith(".gz"):
        text, source = read_gzip_text(path), path
    else:
        text, source = read_text(path)
    if path.endswith((".bag", ".db3", ".mcap")):
        raise InputError("ROS bags are not read by track yet: give a CARMEN log", source)
    if not looks_like_carmen(text) and not path.endswith((".log", ".log.gz")):
        raise InputError("not a CARMEN log (ODOM and FLASER or ROBOTLASER1 records)", source)
    return text, source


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
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML or segments CSV."),
    log_file: str = typer.Argument(
        ..., metavar="LOG", help="CARMEN log (.log or .log.gz) with ODOM and laser records."
    ),
    odometry_error: str = typer.Option(
        "0.05+10%",
        "--odometry-error",
        help="Bound on each translation component: metres + share of the distance.",
    ),
    odometry_error_theta: str = typer.Option(
        "2deg+10%",
        "--odometry-error-theta",
        help="Heading bound: angle + share of the rotation (+ angle per metre, e.g. +1deg/m).",
    ),
    outliers: str = typer.Option("0", "--outliers", help="Readings allowed to be wrong per scan: N or P%."),
    range_error: str = options.RangeError,
    beam_width: str = options.BeamWidth,
    angle_error: str = options.AngleError,
    model: str = typer.Option("sector", "--model", help="Observation model: sector or cone (first echo)."),
    eps: str = typer.Option("0.02", "--eps", help="Precision in x and y (m)."),
    eps_theta: str = typer.Option("1deg", "--eps-theta", help="Precision in heading."),
    domain: str = typer.Option(
        None, "--domain", help="Search box x0:x1,y0:y1[,t0:t1deg] (default: map bounds)."
    ),
    init: str = typer.Option(
        None, "--init", help="Known start pose X,Y,THETA (default: global localization)."
    ),
    init_radius: str = typer.Option("0.5", "--init-radius", help="Start region half-size in x and y (m)."),
    init_theta_radius: str = typer.Option(
        "10deg", "--init-theta-radius", help="Start region half-width in heading."
    ),
    bad_scans: str = typer.Option(
        "2", "--bad-scans", help="Consecutive scans allowed to contradict the prediction."
    ),
    no_relocalize: bool = typer.Option(
        False, "--no-relocalize", help="Stop when lost instead of re-initializing."
    ),
    smooth: bool = typer.Option(
        False, "--smooth", help="Backward smoothing pass after the last scan (in the summary)."
    ),
    truth_from_log: bool = typer.Option(
        False, "--truth-from-log", help="Check each set against the logged pose."
    ),
    scans: str = typer.Option(None, "--scans", help="Laser records START:STOP[:STEP] (0-based)."),
    time_limit: str = typer.Option(
        None, "--time-limit", help="Per-scan solver time limit (s); sets stay guaranteed."
    ),
    max_cells: str = typer.Option(
        "20000", "--max-cells", help="Bound on the predicted cells (grid coarsens past it)."
    ),
    summary: str = typer.Option(None, "--summary", help="Write the run totals (JSON) to this file."),
    plot: str = options.Plot,
    output: str = options.Output,
    timings: bool = typer.Option(True, "--timings/--no-timings", help="Include wall times."),
) -> None:
    """Track the robot through a log: one guaranteed pose set per scan (JSON Lines)."""
    if model not in ("sector", "cone"):
        raise InputError(f"{model!r} is not sector or cone", "--model")
    defaults = options.beam_defaults(range_error, beam_width, angle_error)
    trans = parse_range_error(odometry_error, "--odometry-error")
    a, b, c = parse_heading_error(odometry_error_theta, "--odometry-error-theta")
    n_o, share = parse_outliers(outliers)
    sopt = SiviaOptions(
        eps=parse_positive(eps, "--eps"),
        eps_theta=parse_angle(eps_theta, "--eps-theta"),
        outliers=n_o,
        model=model,
        time_limit=None
        if time_limit is None
        else parse_positive(time_limit.removesuffix("s"), "--time-limit"),
    )
    if sopt.eps_theta <= 0:
        raise InputError(f"{eps_theta!r} must be positive", "--eps-theta")
    region = None
    if init is not None:
        theta_r = parse_angle(init_theta_radius, "--init-theta-radius")
        if theta_r < 0:
            raise InputError(f"{init_theta_radius!r} must not be negative", "--init-theta-radius")
        region = InitialRegion(
            parse_pose(init, "--init"), parse_positive(init_radius, "--init-radius"), theta_r
        )
    topt = TrackOptions(
        sivia=sopt,
        odometry=OdometryErrorModel(trans.absolute, trans.relative, a, b, c),
        outlier_share=share,
        domain=parse_domain(domain) if domain is not None else None,
        init=region,
        bad_scans=parse_count(bad_scans, "--bad-scans"),
        relocalize=not no_relocalize,
        max_cells=parse_count(max_cells, "--max-cells", minimum=1),
    )
    selection = parse_scans(scans) if scans is not None else None
    check_destinations({"--output": output, "--summary": summary, "--plot": plot})
    m = load_map(map_file)
    text, source = _read_log(log_file)
    steps = carmen_steps(text, source, defaults, selection)
    del text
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
