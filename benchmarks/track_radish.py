"""Tracking through the Radish logs (ACES, Freiburg 101) with `localize track`'s observer.

For each log: the real odometry error (the last ``ODOM`` before each laser
record against the corrected increment, METHOD.md §4) and the share of steps
that the chosen bounds cover; then the observer from a global start (or the
logged first pose with ``--init-from-log``) over the selected scans, against
the segment map: truth covered at each step where the bounds held (the odometry
increments and, by the point checker at the logged pose, the range bounds with
their outlier allowance), steps and
metres to a single hypothesis, set size over time, time per step and the run
against the log's own duration; then a kidnapping splice (the scans jump to
a place at least 20 m away while the odometry goes on as before): steps to
detect it and to recover.

Bounds (defaults, justified by the data README's quantiles per ~1 m step):
translation ``0.10 m + 10 %`` per component (position error p90 0.08–0.10 m,
p99 0.13–0.21 m), heading ``3° + 15 %`` of the rotation ``+ 1°/m`` (p90 4°,
p99 6.5–10°); range ``0.2 m + 1 %``, beam ``±0.5°``, 45 % outliers as in
``radish_global.py``. The script prints the share of steps inside them.
Precision and readings: the tracker's defaults (``localizer.tracking.defaults``:
0.2 m, 4°, at most 180 readings a scan, evenly spaced).

Data: Radish / University of Freiburg corrected CARMEN logs (../shared/data/README.md).
Hard starts: ``--start sK`` begins at test scan ``K`` of ``<env>_50scans_index.csv``
(as ``particle_filter.py --start ENV:sK``; e.g. ``s22`` of ACES, a scan that fits
several places) and runs ``--steps`` records from there.

Run:  python benchmarks/track_radish.py --env aces --scans 0:60 [--init-from-log] [--kidnap 30]
      python benchmarks/track_radish.py --env aces --start s22 --steps 100
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
from localize_cli.values import parse_heading_error, parse_range_error, parse_scan_selection
from radish_global import start_record

from localizer.core.bounds import OutlierAllowance, RangeErrorModel
from localizer.core.scan import BeamDefaults
from localizer.core.selection import ScanSelection
from localizer.io.carmen import read_carmen_log
from localizer.io.load import load_map
from localizer.io.text import read_gzip_text
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pointcheck import explain
from localizer.tracking.defaults import TRACK_EPS, TRACK_EPS_THETA, TRACK_MAX_READINGS
from localizer.tracking.observer import (
    LOST,
    RELOCALIZED,
    SKIPPED,
    TRACKING,
    InitialRegion,
    Observer,
    TrackOptions,
)
from localizer.tracking.odometry import OdometryErrorModel, relative_pose, step_error, within
from localizer.tracking.source import TrackStep, carmen_steps

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "radish"


def odometry_table(steps: list[TrackStep], err: OdometryErrorModel) -> np.ndarray:
    """Per step: position error (m), heading error (rad), and whether the bounds hold."""
    rows = []
    for a, b in itertools.pairwise(steps):
        meas = b.odometry[0]
        true = relative_pose(a.truth, b.truth)
        ex, ey, eh = step_error(meas, true)
        rows.append((math.hypot(ex, ey), eh, within(err, meas, true)))
    return np.array(rows, dtype=float)


def _q(a: np.ndarray, q: float) -> float:
    return float(np.quantile(a, q)) if len(a) else float("nan")


def run(env: str, a: argparse.Namespace, err: OdometryErrorModel) -> None:
    m = load_map(DATA / f"{env}_segments.csv")
    defaults = BeamDefaults(RangeErrorModel(a.range_abs, a.range_rel), math.radians(1.0), 0.0)
    text = read_gzip_text(str(DATA / f"{env}-corrected.log.gz"))
    every = carmen_steps(text, env, defaults)
    table = odometry_table(every, err)
    print(f"\n== {env}: {len(every)} laser records, {every[-1].t - every[0].t:.0f} s")
    print(
        f"odometry error per step: position median {_q(table[:, 0], 0.5):.3f} p90 {_q(table[:, 0], 0.9):.3f} "
        f"p99 {_q(table[:, 0], 0.99):.3f} max {table[:, 0].max():.3f} m; heading median "
        f"{math.degrees(_q(table[:, 1], 0.5)):.2f} p90 {math.degrees(_q(table[:, 1], 0.9)):.2f} "
        f"p99 {math.degrees(_q(table[:, 1], 0.99)):.2f} max {math.degrees(table[:, 1].max()):.2f} deg; "
        f"inside the bounds: {int(table[:, 2].sum())}/{len(table)} steps"
    )
    start, stop, step = a.scans
    if a.start is not None:
        start = start_record(env, [r.line for r in read_carmen_log(text, env).records], a.start)
        stop = None if a.steps is None else start + a.steps
        print(f"start: {a.start} = laser record {start}")
    sel = ScanSelection(start, stop, step)
    steps = carmen_steps(text, env, defaults, sel)
    held = {s.index for s, ok in zip(every[1:], table[:, 2], strict=True) if ok}
    allowance = OutlierAllowance(share=Fraction(a.outliers).limit_denominator(1000))
    fits = range_bounds_hold(m.facets, steps, allowance)
    print(f"range bounds hold at the logged pose in {int(fits.sum())} of {len(steps)} scans")
    sopt = SiviaOptions(eps=a.eps, eps_theta=math.radians(a.eps_theta_deg), time_limit=a.time_limit)
    init = InitialRegion(steps[0].truth, 0.5, math.radians(10)) if a.init_from_log else None
    topt = TrackOptions(
        sivia=sopt,
        odometry=err,
        outliers=allowance,
        init=init,
        bad_scans=a.bad_scans,
        max_readings=a.max_readings or None,
    )
    records = _track(m, steps, topt, label="run")
    _report(records, steps, held, fits)
    if a.kidnap is not None:
        _kidnap(m, steps, every, topt, a.kidnap)


def _track(m, steps, topt, label: str):
    obs = Observer(m, topt)
    records = []
    for k, s in enumerate(steps):
        rec = obs.update(s)
        records.append(rec)
        print(
            f"{label} {k:4d} scan {s.index:4d} {rec.status:>11} hyp {len(rec.hypotheses):3d} "
            f"boxes {len(rec.boxes):6d} cells {rec.predicted_cells:6d} vol {rec.volume:9.5f} "
            f"covered {rec.covers(s.truth)!s:>5} {rec.time_s:7.2f} s",
            flush=True,
        )
    return records


def range_bounds_hold(facets: np.ndarray, steps: list[TrackStep], allowance: OutlierAllowance) -> np.ndarray:
    """Per step: at most ``n_o`` readings are explained by no facet at the logged pose (point checker)."""
    out = []
    for s in steps:
        used = np.isfinite(s.scan.ranges)
        _, consistent = explain(facets, s.scan, np.array(s.truth))
        out.append(int((used & ~consistent).sum()) <= allowance.of(int(used.sum())))
    return np.array(out, dtype=bool)


def _report(records, steps, held, fits) -> None:
    def ok_chain(k: int) -> bool:
        # The guarantee needs every increment and every scan since the start to be within bounds.
        return bool(fits[: k + 1].all()) and all(i in held for s in steps[1 : k + 1] for i in _indices(s))

    def _indices(s):
        return range(s.index - len(s.odometry) + 1, s.index + 1)

    checked = [k for k in range(len(records)) if ok_chain(k) and records[k].status != LOST]
    covered = sum(records[k].covers(steps[k].truth) for k in checked)
    times = np.array([r.time_s for r in records])
    single = next((k for k, r in enumerate(records) if r.status == TRACKING), None)
    metres = sum(o.distance for s in steps[1 : (single or 0) + 1] for o in s.odometry)
    span = steps[-1].t - steps[0].t
    vols = np.array([r.volume for r in records])
    print(
        f"truth covered where the bounds held (odometry and ranges, from the start on): "
        f"{covered}/{len(checked)}; all steps: "
        f"{sum(r.covers(s.truth) for r, s in zip(records, steps, strict=True))}/{len(records)}"
    )
    missed = [k for k, (r, s) in enumerate(zip(records, steps, strict=True)) if not r.covers(s.truth)]
    if missed:
        print(
            "steps whose set misses the logged pose: "
            + ", ".join(f"{k} (range bounds {'hold' if fits[k] else 'fail'} there)" for k in missed)
        )
    print(
        f"first single hypothesis: step {single} ({metres:.1f} m of odometry); statuses: "
        + ", ".join(
            f"{s} {sum(r.status == s for r in records)}" for s in dict.fromkeys(r.status for r in records)
        )
    )
    print(
        f"set volume median {np.median(vols):.5f} max {vols.max():.5f} m²rad; boxes median "
        f"{np.median([len(r.boxes) for r in records]):.0f} max {max(len(r.boxes) for r in records)}"
    )
    print(
        f"time per step median {np.median(times):.2f} s p90 {np.quantile(times, 0.9):.2f} s "
        f"(first {times[0]:.2f} s); "
        f"total {times.sum():.1f} s for {span:.0f} s of log: {span / max(times.sum(), 1e-9):.2f}x real time "
        "(machine shared)"
    )


def _kidnap(m, steps, every, topt, at: int) -> None:
    """From step ``at`` on, the scans, poses and odometry of a place >= 20 m away.

    The robot is carried off during step ``at``: that step's odometry is what its
    wheels said before (it knows nothing of the carrying); from then on its
    odometry measures its motion at the new place, as a real kidnapped robot's does.
    """
    here = np.array(steps[at].truth[:2])
    far = next(
        (k for k in range(len(every)) if np.hypot(*(np.array(every[k].truth[:2]) - here)) >= 20.0), None
    )
    if far is None:
        print("kidnap: no scan 20 m away")
        return
    n_after = len(steps) - at
    spliced = list(steps[:at])
    for j in range(n_after):
        src = every[min(far + j, len(every) - 1)]
        odometry = steps[at].odometry if j == 0 else src.odometry
        spliced.append(TrackStep(src.index, steps[at + j].t, src.scan, odometry, src.truth))
    print(
        f"\n-- kidnap at step {at}: scans jump from scan {steps[at].index} to scan {far} "
        f"({np.hypot(*(np.array(every[far].truth[:2]) - here)):.1f} m away)"
    )
    records = _track(m, spliced, topt, label="kidnap")
    after = records[at:]
    detect = next((k for k, r in enumerate(after) if r.status in (SKIPPED, LOST, RELOCALIZED)), None)
    recover = next((k for k, r in enumerate(after) if r.status == RELOCALIZED), None)
    covered = recover is not None and all(r.covers(r.step.truth) for r in after[recover:] if r.status != LOST)
    print(
        f"kidnap: detected after {detect} steps, relocalized after {recover} steps, "
        f"truth covered since: {covered}"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=["aces", "freiburg-101", "both"], default="both")
    p.add_argument("--scans", default=":", help="START:STOP[:STEP] of the laser records (default: all)")
    p.add_argument("--trans", default="0.10+10%", help="translation bound a+b%% per component")
    p.add_argument("--theta", default="3deg+15%+1deg/m", help="heading bound")
    p.add_argument("--outliers", type=float, default=0.45)
    p.add_argument("--range-abs", type=float, default=0.2)
    p.add_argument("--range-rel", type=float, default=0.01)
    p.add_argument("--eps", type=float, default=TRACK_EPS)
    p.add_argument("--eps-theta-deg", type=float, default=math.degrees(TRACK_EPS_THETA))
    p.add_argument("--time-limit", type=float, default=60.0, help="per solve (s); the set stays guaranteed")
    p.add_argument("--bad-scans", type=int, default=2)
    p.add_argument(
        "--init-from-log", action="store_true", help="start from the logged first pose (±0.5 m, ±10°)"
    )
    p.add_argument("--kidnap", type=int, help="splice a jump of >= 20 m at this step")
    p.add_argument("--start", help="K (laser record) or sK (test scan K of the 50-scan index)")
    p.add_argument(
        "--max-readings", type=int, default=TRACK_MAX_READINGS, help="readings per correction (0: all)"
    )
    p.add_argument("--steps", type=int, help="records from --start (default: to the end)")
    a = p.parse_args()
    if not DATA.is_dir():
        print(f"radish data not found at {DATA}: nothing to run", file=sys.stderr)
        return
    sel = parse_scan_selection(a.scans)
    a.scans = (sel.start, sel.stop, sel.step)
    t = parse_range_error(a.trans, "--trans")
    h = parse_heading_error(a.theta, "--theta")
    err = OdometryErrorModel(t.absolute, t.relative, *h)
    t0 = time.perf_counter()
    for env in ["aces", "freiburg-101"] if a.env == "both" else [a.env]:
        run(env, a, err)
    print(f"\nwall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
