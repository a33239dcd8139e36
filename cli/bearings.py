"""``localize bearings``: the pose from bearings to known landmarks.

Exit status: 0 when the scan (or, in a batch, at least one scan) is solved;
1 when the bearings cannot be explained by one pose (fewer than three usable,
a landmark behind its bearing, the χ² test failing, or a layout that does not
determine the pose); 2 for bad input. The result is written in every case
except bad input, with each scan's ``status`` saying what happened.
"""

from __future__ import annotations

import logging
from collections import Counter
from typing import TYPE_CHECKING

import typer
from localize_cli import options
from localize_cli.bearingset import SetRequest, run_guaranteed
from localize_cli.values import Pose, parse_allowance, parse_count

from localizer.core.bounds import Domain, RangeErrorModel
from localizer.errors import InconsistentDataError, InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.bearings.results import BearingSolution
    from localizer.io.bearingsfile import BearingScans

log = logging.getLogger("localizer")


def _parse_outliers(text: str) -> int | None:
    """``auto`` → ``None`` (let the data decide), else a count."""
    if str(text).strip().lower() == "auto":
        return None
    return parse_count(text, "--outliers")


def _failure(sol: BearingSolution, landmark_ids: tuple[str, ...], rejecting: bool) -> str:
    """Why a scan has no acceptable pose, in one sentence (``rejecting``: outliers were sought)."""
    from localizer.bearings.results import CHI2_ALPHA

    hint = "a larger --sigma" if rejecting else "--outliers auto or a larger --sigma"
    if sol.status == "too_few":
        return f"only {int(sol.inliers.sum())} usable bearings: at least 3 are needed"
    if sol.status == "degenerate":
        return (
            "these bearings do not determine the pose (the robot on the circle through the landmarks "
            "or in line with them, or the landmarks in one place)"
        )
    behind = [lid for lid, f, k in zip(landmark_ids, sol.in_front, sol.inliers, strict=True) if k and not f]
    if behind:
        return (
            f"landmark {', '.join(behind)} would be behind its bearing: no pose explains the bearings "
            f"(a misidentified landmark? try {hint})"
        )
    return (
        f"the bearings do not fit one pose: chi2 = {sol.chi2:.1f} for {sol.dof} dof "
        f"(p = {sol.p_value:.2g} < {CHI2_ALPHA:g}); try {hint}"
    )


def _require_identities(obs: BearingScans) -> None:
    """Refuse a row naming a class of several landmarks: the point estimators need to know which."""
    from localizer.io.landmarkclasses import first_ambiguous

    at = None if obs.classes is None else first_ambiguous(obs.classes, obs.mask)
    if at is not None:
        b, j = at
        raise InputError(
            f"landmark {obs.landmark_ids[b][j]!r} is a class of {len(obs.classes[b, j])} landmarks: "
            "the point estimators need known landmarks (use --guaranteed for a set over the class)",
            obs.source,
            str(obs.where[b, j]),
        )


def bearings_command(
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML with landmarks (- for stdin)."),
    bearings_file: str = typer.Argument(..., metavar="BEARINGS", help="Bearings CSV or JSON (- for stdin)."),
    method: str = typer.Option("shimshoni", "--method", help="linear, shimshoni (near-optimal) or ml."),
    sigma: float | None = options.BearingSigma,
    outliers: str = typer.Option("0", "--outliers", help="Reject up to N misidentified bearings, or auto."),
    output_format: str = options.Format,
    output: str = options.Output,
    plot: str | None = options.Plot,
    truth_pose: Pose | None = options.Truth,
    guaranteed: bool = options.Guaranteed,
    bearing_error: float | None = options.BearingError,
    anonymous: bool = options.Anonymous,
    range_error: RangeErrorModel = options.RangeError,
    domain: Domain | None = options.SearchDomain,
    eps: float = options.Eps,
    eps_theta: float = options.EpsTheta,
    time_limit: float | None = options.TimeLimit,
    max_boxes: int = options.MaxBoxes,
    boxes: str | None = options.Boxes,
    timings: bool = typer.Option(True, "--timings/--no-timings", help="Include wall times (--guaranteed)."),
) -> None:
    """Pose from bearings to landmarks of MAP (Shimshoni's near-optimal linear method), or with
    --guaranteed every pose consistent with them."""
    from localizer.bearings.report import (
        records_to_csv,
        records_to_json,
        records_to_jsonl,
        records_to_text,
        solution_record,
    )
    from localizer.bearings.results import METHODS
    from localizer.bearings.robust import solve_robust_batch
    from localizer.bearings.solve import solve_batch
    from localizer.io.bearingsfile import load_bearings
    from localizer.io.load import load_map
    from localizer.io.outputs import OutputBatch, check_destinations

    if method not in METHODS:
        raise InputError(f"{method!r} is not one of {', '.join(METHODS)}", "--method")
    sigma_rad = sigma
    if map_file == "-" and bearings_file == "-":
        raise InputError("only one of MAP and BEARINGS can be standard input", "-")
    if plot is not None and not str(plot).lower().endswith(".svg"):
        raise InputError(f"{plot!r}: the plot is SVG, give a name ending in .svg", "--plot")
    if not guaranteed:
        for flag, given in (
            ("--bearing-error", bearing_error is not None),
            ("--anonymous", anonymous),
            ("--boxes", boxes is not None),
        ):
            if given:
                raise InputError(f"{flag} needs --guaranteed", flag)
    else:
        if bearing_error is None:
            raise InputError(
                "give the bound on each bearing's error, e.g. --bearing-error 2deg", "--bearing-error"
            )
        if str(outliers).strip().lower() == "auto":
            raise InputError("with --guaranteed give a number of outliers (N or P%), not auto", "--outliers")
        request = SetRequest(
            bearing_error,
            parse_allowance(outliers),
            range_error,
            domain,
            eps,
            eps_theta,
            max_boxes,
            time_limit,
            method,
            timings,
        )
        check_destinations({"--output": output, "--plot": plot, "--boxes": boxes})
        m = load_map(map_file)
        if not m.landmark_ids:
            raise InputError("map has no landmarks to take bearings to", map_file)
        obs = load_bearings(
            bearings_file, m.landmark_ids, anonymous=anonymous, classes=m.class_members()
        ).with_default_sigma(sigma_rad)
        inputs = {"map_file": map_file, "bearings_file": obs.source, "anonymous": anonymous, "method": method}
        run_guaranteed(m, obs, request, anonymous, inputs, output, output_format, boxes, plot, truth_pose)
        return
    max_outliers = _parse_outliers(outliers)
    check_destinations({"--output": output, "--plot": plot})

    m = load_map(map_file)
    if not m.landmark_ids:
        raise InputError("map has no landmarks to take bearings to", map_file)
    obs = load_bearings(bearings_file, m.landmark_ids, classes=m.class_members())
    obs = obs.with_default_sigma(sigma_rad)
    _require_identities(obs)
    positions = obs.landmark_positions(m)
    if max_outliers == 0:
        batch = solve_batch(positions, obs.bearings, obs.mask, obs.sigmas, method)
    else:
        batch = solve_robust_batch(positions, obs.bearings, obs.mask, obs.sigmas, method, max_outliers)

    solutions = [batch.scan(i) for i in range(len(batch))]
    records = []
    for i, sol in enumerate(solutions):
        scan_id = None if obs.scan_ids is None else obs.scan_ids[i]
        bearings = obs.bearings[i][obs.mask[i]]
        records.append(solution_record(sol, obs.landmark_ids[i], bearings, scan_id, truth_pose))

    if str(output).lower().endswith(".csv"):
        text = records_to_csv(records)
    elif output_format == "text":
        text = records_to_text(records, m.name)
    elif obs.scan_ids is not None:
        text = records_to_jsonl(records)
    else:
        record = {
            "map": m.name,
            **records[0],
            "input": {
                "map_file": map_file,
                "bearings_file": obs.source,
                "method": method,
                "sigma_rad": sigma_rad,
                "outliers": "auto" if max_outliers is None else max_outliers,
            },
        }
        text = records_to_json(record)
    # Everything is rendered before anything is written; a failure leaves no file.
    with OutputBatch() as out:
        if plot is not None:
            from localizer.plot.bearings import bearings_svg

            items = [
                (sol, positions[i][obs.mask[i]], obs.bearings[i][obs.mask[i]])
                for i, sol in enumerate(solutions)
            ]
            title = f"{m.name}: {method}" + ("" if len(solutions) == 1 else f", {len(solutions)} scans")
            out.add(plot, bearings_svg(m, items, truth_pose, title))
        out.add(output, text)

    statuses = Counter(sol.status for sol in solutions)
    flags = Counter(f for sol in solutions if sol.solved for f in sol.conditioning.flags)
    for flag, count in sorted(flags.items()):
        where = "" if len(solutions) == 1 else f" in {count} of {len(solutions)} scans"
        log.warning("warning: %s%s", flag.replace("_", " "), where)
    if obs.scan_ids is None:
        if not solutions[0].solved:
            raise InconsistentDataError(_failure(solutions[0], obs.landmark_ids[0], max_outliers != 0))
        return
    failed = len(solutions) - statuses["ok"]
    if failed == len(solutions):
        raise InconsistentDataError(
            f"no scan could be solved ({', '.join(f'{n} {s}' for s, n in sorted(statuses.items()))}); "
            "see each scan's status"
        )
    if failed:
        detail = ", ".join(f"{n} {s}" for s, n in sorted(statuses.items()) if s != "ok")
        log.warning("warning: %d of %d scans not solved (%s)", failed, len(solutions), detail)
