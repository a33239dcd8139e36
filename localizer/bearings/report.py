"""Bearing solutions out: the JSON record of a scan, and JSON, JSON Lines, CSV and text from records.

:func:`solution_record` turns a :class:`~localizer.bearings.results.BearingSolution`
into plain data (see the README for the fields); the ``records_to_*``
functions format a list of such records.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from localizer.bearings.results import CHI2_ALPHA, BearingSolution
from localizer.core.angles import wrap_angle
from localizer.io.jsontext import to_json


def _num(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def _pose(p: np.ndarray) -> dict[str, float | None]:
    return {"x": _num(p[0]), "y": _num(p[1]), "theta": _num(p[2])}


def truth_errors(sol: BearingSolution, truth: Sequence[float]) -> dict[str, Any]:
    """Position and heading error against a true pose, and the NEES under the reported covariance."""
    t = np.asarray(truth, dtype=float)
    err = np.array([sol.pose[0] - t[0], sol.pose[1] - t[1], float(wrap_angle(sol.pose[2] - t[2]))])
    nees = math.nan
    if np.isfinite(sol.covariance).all() and np.isfinite(err).all():
        try:
            nees = float(err @ np.linalg.solve(sol.covariance, err))
        except np.linalg.LinAlgError:
            nees = math.nan
    return {
        "pose": _pose(np.array([t[0], t[1], float(np.mod(t[2], 2 * np.pi))])),
        "position_error_m": _num(math.hypot(err[0], err[1])),
        "heading_error_rad": _num(err[2]),
        "nees": _num(nees),
    }


def solution_record(
    sol: BearingSolution,
    landmark_ids: Sequence[str],
    bearings: np.ndarray,
    scan_id: str | None = None,
    truth: Sequence[float] | None = None,
) -> dict[str, Any]:
    """The JSON-ready result of one scan (see the README for the fields)."""
    rec: dict[str, Any] = {}
    if scan_id is not None:
        rec["scan"] = scan_id
    cov = sol.covariance
    std = np.sqrt(np.abs(np.diagonal(cov)))
    rec.update(
        status=sol.status,
        pose=_pose(sol.pose),
        std=_pose(std),
        covariance=[[_num(v) for v in row] for row in cov],
        method=sol.method,
        bearings=len(landmark_ids),
        inliers=[lid for lid, k in zip(landmark_ids, sol.inliers, strict=True) if k],
        outliers=[lid for lid, k in zip(landmark_ids, sol.inliers, strict=True) if not k],
        residuals=[
            {
                "landmark": lid,
                "bearing_rad": _num(b),
                "residual_rad": _num(e),
                "residual_deg": _num(math.degrees(e)),
                "sigma_rad": _num(s),
                "inlier": bool(k),
                "in_front": bool(f),
            }
            for lid, b, e, s, k, f in zip(
                landmark_ids, bearings, sol.residuals, sol.sigmas, sol.inliers, sol.in_front, strict=True
            )
        ],
        sigma={
            "rad": _num(sol.sigma),
            "deg": _num(math.degrees(sol.sigma)),
            "estimated": sol.sigma_estimated,
        },
        chi2={"value": _num(sol.chi2), "dof": sol.dof, "p_value": _num(sol.p_value), "alpha": CHI2_ALPHA},
        cheirality_ok=sol.cheirality_ok,
        conditioning={
            "rcond": _num(sol.conditioning.rcond),
            "position_error_per_deg_m": _num(sol.conditioning.position_error_per_deg),
            "total": None if sol.conditioning.total is None else _num(sol.conditioning.total),
            "flags": list(sol.conditioning.flags),
        },
    )
    if truth is not None:
        rec["truth"] = truth_errors(sol, truth)
    return rec


def records_to_json(record: dict[str, Any]) -> str:
    """One record as indented JSON."""
    return to_json(record)


def records_to_jsonl(records: Sequence[dict[str, Any]]) -> str:
    """JSON Lines: one compact record per line."""
    return "".join(to_json(r, indent=None) for r in records)


CSV_COLUMNS = (
    "scan", "status", "method", "x", "y", "theta", "std_x", "std_y", "std_theta",
    "cov_xx", "cov_xy", "cov_xtheta", "cov_yy", "cov_ytheta", "cov_thetatheta",
    "bearings", "inliers", "outliers", "sigma_rad", "sigma_estimated", "chi2", "dof", "p_value",
    "cheirality_ok", "rcond", "position_error_per_deg_m", "flags",
)  # fmt: skip


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def records_to_csv(records: Sequence[dict[str, Any]]) -> str:
    """One CSV row per scan (:data:`CSV_COLUMNS`); outliers and flags joined by ``;``."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in records:
        c = r["covariance"]
        w.writerow(
            _cell(v)
            for v in (
                r.get("scan"), r["status"], r["method"], r["pose"]["x"], r["pose"]["y"], r["pose"]["theta"],
                r["std"]["x"], r["std"]["y"], r["std"]["theta"],
                c[0][0], c[0][1], c[0][2], c[1][1], c[1][2], c[2][2],
                r["bearings"], len(r["inliers"]), ";".join(r["outliers"]), r["sigma"]["rad"],
                r["sigma"]["estimated"], r["chi2"]["value"], r["chi2"]["dof"], r["chi2"]["p_value"],
                r["cheirality_ok"], r["conditioning"]["rcond"], r["conditioning"]["position_error_per_deg_m"],
                ";".join(r["conditioning"]["flags"]),
            )
        )  # fmt: skip
    return out.getvalue()


def _f(v: float | None, fmt: str) -> str:
    """``format(v, fmt)``, or a dash as wide as the format says for ``None``."""
    if v is None:
        width = fmt.split(".")[0]
        return "-".rjust(int(width)) if width.isdigit() else "-"
    return format(v, fmt)


def _deg(v: float | None) -> float | None:
    return None if v is None else math.degrees(v)


def _pose_line(label: str, p: dict[str, float | None]) -> str:
    theta = _f(_deg(p["theta"]), ".3f")
    return f"{label:<7} x {_f(p['x'], '.4f')} m   y {_f(p['y'], '.4f')} m   theta {theta} deg"


def records_to_text(records: Sequence[dict[str, Any]], map_name: str) -> str:
    """A human summary: the details of one scan, or a table of many."""
    lines: list[str] = []
    if len(records) == 1 and "scan" not in records[0]:
        r = records[0]
        chi = r["chi2"]
        sig = r["sigma"]
        cond = r["conditioning"]
        lines += [
            f"map {map_name}: {r['bearings']} bearings, method {r['method']}, status {r['status']}",
            _pose_line("pose", r["pose"]),
            _pose_line("std", r["std"]),
            f"sigma   {_f(sig['deg'], '.3f')} deg ({'estimated' if sig['estimated'] else 'given'})   "
            f"chi2 {_f(chi['value'], '.2f')} for {chi['dof']} dof (p = {_f(chi['p_value'], '.3g')})",
            f"conditioning  rcond {_f(cond['rcond'], '.3g')}   "
            f"{_f(cond['position_error_per_deg_m'], '.3g')} m per degree of noise   "
            f"flags: {', '.join(cond['flags']) or 'none'}",
            f"outliers: {', '.join(r['outliers']) or 'none'}   "
            f"cheirality: {'ok' if r['cheirality_ok'] else 'FAILED'}",
        ]
        if "truth" in r:
            t = r["truth"]
            lines.append(
                f"truth   position error {_f(t['position_error_m'], '.4f')} m   heading error "
                f"{_f(_deg(t['heading_error_rad']), '.3f')} deg   NEES {_f(t['nees'], '.2f')}"
            )
        lines.append(
            f"{'landmark':<12} {'bearing_deg':>12} {'residual_deg':>13} {'inlier':>7} {'in_front':>9}"
        )
        for e in r["residuals"]:
            lines.append(
                f"{e['landmark']:<12} {_f(_deg(e['bearing_rad']), '12.4f')} {_f(e['residual_deg'], '13.4f')} "
                f"{'yes' if e['inlier'] else 'no':>7} {'yes' if e['in_front'] else 'no':>9}"
            )
        return "\n".join(lines) + "\n"
    lines.append(
        f"{'scan':<12} {'status':<12} {'method':<9} {'x':>10} {'y':>10} {'theta_deg':>9} "
        f"{'std_xy':>8} {'n':>3} {'out':>3} {'p_value':>8}  flags"
    )
    for r in records:
        p, s = r["pose"], r["std"]
        std_xy = None if s["x"] is None or s["y"] is None else math.hypot(s["x"], s["y"])
        lines.append(
            f"{r.get('scan', '-')!s:<12} {r['status']:<12} {r['method']:<9} {_f(p['x'], '10.4f')} "
            f"{_f(p['y'], '10.4f')} {_f(_deg(p['theta']), '9.3f')} {_f(std_xy, '8.4f')} {r['bearings']:>3} "
            f"{len(r['outliers']):>3} {_f(r['chi2']['p_value'], '8.3g')}  "
            f"{','.join(r['conditioning']['flags'])}"
        )
    return "\n".join(lines) + "\n"
