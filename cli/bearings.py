"""``localize bearings``: the pose from bearings to known landmarks.

Exit status: 0 when the scan (or, in a batch, at least one scan) is solved;
1 when the bearings cannot be explained by one pose (fewer than three usable,
a landmark behind its bearing, the χ² test failing, or a layout that does not
determine the pose); 2 for bad input. The result is written in every case
except bad input, with each scan's ``status`` saying what happened.
"""

from __future__ import annotations

import logging
import os
from collections import Counter

import numpy as np
import typer
from localize_cli import options
from localize_cli.values import parse_angle, parse_count, parse_pose

from localizer.bearings.robust import solve_robust_batch
from localizer.bearings.solve import CHI2_ALPHA, METHODS, BearingSolution, solve_batch
from localizer.errors import InconsistentDataError, InputError
from localizer.io.bearingsfile import (
    load_bearings,
    records_to_csv,
    records_to_json,
    records_to_jsonl,
    records_to_text,
    solution_record,
)
from localizer.io.load import load_map
from localizer.io.outputs import write_text_atomic

log = logging.getLogger("localizer")


def _parse_outliers(text: str) -> int | None:
    """``auto`` → ``None`` (let the data decide), else a count."""
    if str(text).strip().lower() == "auto":
        return None
    return parse_count(text, "--outliers")


def _failure(sol: BearingSolution, landmark_ids: tuple[str, ...], rejecting: bool) -> str:
    """Why a scan has no acceptable pose, in one sentence (``rejecting``: outliers were sought)."""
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


def _check_destinations(destinations: dict[str, str | None]) -> None:
    """Refuse, before solving, an output whose folder is missing or a file named twice."""
    seen: dict[str, str] = {}
    for what, path in destinations.items():
        if path is None or path == "-":
            continue
        full = os.path.abspath(path)
        if not os.path.isdir(os.path.dirname(full)):
            raise InputError("folder does not exist", what, path)
        if os.path.isdir(full):
            raise InputError("is a folder, not a file", what, path)
        if full in seen:
            raise InputError(f"the same file as {seen[full]}", what, path)
        seen[full] = what


def bearings_command(
    map_file: str = typer.Argument(..., metavar="MAP", help="Map YAML with landmarks (- for stdin)."),
    bearings_file: str = typer.Argument(..., metavar="BEARINGS", help="Bearings CSV or JSON (- for stdin)."),
    method: str = typer.Option("shimshoni", "--method", help="linear, shimshoni (near-optimal) or ml."),
    sigma: str = typer.Option(
        None, "--sigma", help="Bearing noise (std), e.g. 1deg, where the file gives none; default: estimated."
    ),
    outliers: str = typer.Option("0", "--outliers", help="Reject up to N misidentified bearings, or auto."),
    output_format: str = options.Format,
    output: str = options.Output,
    plot: str = options.Plot,
    truth: str = options.Truth,
) -> None:
    """Pose from bearings to landmarks of MAP (Shimshoni's near-optimal linear method)."""
    options.check_format(output_format)
    if method not in METHODS:
        raise InputError(f"{method!r} is not one of {', '.join(METHODS)}", "--method")
    sigma_rad = None
    if sigma is not None:
        sigma_rad = parse_angle(sigma, "--sigma")
        if not 0 < sigma_rad < np.pi:
            raise InputError(f"{sigma!r} must be positive and below 180deg", "--sigma")
    max_outliers = _parse_outliers(outliers)
    truth_pose = parse_pose(truth, "--truth") if truth is not None else None
    if map_file == "-" and bearings_file == "-":
        raise InputError("only one of MAP and BEARINGS can be standard input", "-")
    if plot is not None and not str(plot).lower().endswith(".svg"):
        raise InputError(f"{plot!r}: the plot is SVG, give a name ending in .svg", "--plot")
    _check_destinations({"--output": output, "--plot": plot})

    m = load_map(map_file)
    if not m.landmark_ids:
        raise InputError("map has no landmarks to take bearings to", map_file)
    obs = load_bearings(bearings_file, m.landmark_ids).with_default_sigma(sigma_rad)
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
    write_text_atomic(output, text)

    if plot is not None:
        from localizer.plot.bearings import plot_bearings

        items = [
            (sol, positions[i][obs.mask[i]], obs.bearings[i][obs.mask[i]]) for i, sol in enumerate(solutions)
        ]
        title = f"{m.name}: {method}" + ("" if len(solutions) == 1 else f", {len(solutions)} scans")
        plot_bearings(m, items, plot, truth=truth_pose, title=title)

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
