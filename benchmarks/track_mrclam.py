"""Tracking with landmark bearings on MR.CLAM, against single-snapshot bearing sets.

Data: K. Y. K. Leung, T. D. Barfoot, H. H. T. Liu, "The UTIAS Multi-Robot
Cooperative Localization and Mapping Dataset", IJRR 30(8):969–974, 2011 —
dataset 6 (``../shared/data/mrclam/dataset6/``): the raw camera measurements
``RobotN_Measurement.dat`` (t, barcode, range, bearing), the Vicon poses
``RobotN_Groundtruth.dat.gz`` (60 Hz), ``Landmark_Groundtruth.dat`` and ``Barcodes.dat``.

Frames. The measurements are grouped into camera frames (a frame starts at a
measurement and takes every one within 0.1 s of it); barcodes are mapped to
subjects with ``Barcodes.dat``; sightings of robots (subjects 1–5) and of
barcodes not in the table are dropped, and only the first sighting of a
landmark in a frame is kept. A frame whose sightings were all dropped stays,
with no bearing (the tracker predicts only). Ranges are used as range rings
with ``--range-error A --range-rel R`` (``|e| ≤ A + R·d``); the script prints the
measured range error's quantiles against the Vicon distances to choose them.

**The odometry is synthetic.** The robots' odometry files are not in the
shared data, so the increment between two frames is the Vicon pose at the
second relative to the Vicon pose at the first (interpolated at the frame
times), plus an error drawn uniformly within the stated bounds (seeded). The
figures therefore say how the observer does when its odometry bounds hold by
construction; they say nothing about the real robots' odometry.

Bounds. Bearings: ``δβ = 0.05 rad`` (the data README: p99 of the bearing error
0.043 rad, 0.7 % beyond 0.05 rad), ``n_o = 1`` per frame for misreads. Whether
the bearing bound held at a frame (all but ``n_o`` bearings within ``δβ`` of the
direction to their landmark seen from the Vicon pose) is checked here with
plain ``math.atan2``, apart from the tracker. A frame of one bearing, with
``n_o = 1``, constrains nothing (prediction only); two bearings need one to hold.

Comparison: on the frames with at least three bearings, ``localize bearings
--guaranteed`` (the same paver over the whole arena, same ``δβ``, ``n_o``, ``eps``).

Run: ``python benchmarks/track_mrclam.py [--robot 1] [--frames N] [--seed 0] [--data DIR]``.
Times are wall times on whatever machine runs it (quote them with its load).
"""

from __future__ import annotations

import argparse
import gzip
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bearing_sets import ARENA, BOUND, EPS, EPS_DEG, heading_width, q, xy_area

from localizer.bearings.constraints import BearingConstraints
from localizer.bearings.guaranteed import SetOptions
from localizer.bearings.setpipeline import localize_bearing_set
from localizer.core.bounds import Domain, OutlierAllowance, RangeErrorModel
from localizer.core.map import Map
from localizer.ranges.options import SiviaOptions
from localizer.tracking.observer import TRACKING, InitialRegion, Observer, TrackOptions, as_paving
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep, relative_pose
from localizer.tracking.sightings import LandmarkSightings
from localizer.tracking.source import TrackStep

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "mrclam" / "dataset6"
FRAME_S = 0.1
#: ``n_o`` per frame (``--outliers``).
OUTLIERS = 1
#: A set counts as a fix when it is one hypothesis of at most this area (m²).
FIX_AREA = 2.0
#: Odometry bounds per frame-to-frame increment: 2 cm + 5 % per component, 1° + 5 % of the turn + 2°/m.
ODOMETRY = OdometryErrorModel(0.02, 0.05, math.radians(1.0), 0.05, math.radians(2.0))
STEP_TIME_LIMIT = 10.0


def _table(path: Path) -> np.ndarray:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as fh:
        return np.array(
            [[float(v) for v in ln.split()] for ln in fh if ln.strip() and not ln.startswith("#")]
        )


def load_map(data: Path) -> tuple[Map, dict[int, int]]:
    """The landmark map (subjects 6–20) and the barcode → map row of each landmark."""
    lm = _table(data / "Landmark_Groundtruth.dat")
    codes = _table(data / "Barcodes.dat")
    subjects = [int(s) for s in lm[:, 0]]
    row = {s: k for k, s in enumerate(subjects)}
    barcode = {int(b): row[int(s)] for s, b in codes if int(s) in row}
    m = Map("mrclam-dataset6", np.zeros((0, 4)), (), tuple(str(s) for s in subjects), lm[:, 1:3].copy())
    return m, barcode


Frame = tuple[float, np.ndarray, np.ndarray, np.ndarray]


def frames(data: Path, robot: int, barcode: dict[int, int]) -> list[Frame]:
    """``(t, landmark rows, bearings, ranges)`` per camera frame."""
    meas = _table(data / f"Robot{robot}_Measurement.dat")
    meas = meas[np.argsort(meas[:, 0], kind="stable")]
    out, k = [], 0
    while k < len(meas):
        t0 = meas[k, 0]
        j = k
        while j < len(meas) and meas[j, 0] - t0 <= FRAME_S:
            j += 1
        rows, beta, dist = [], [], []
        for _, code, d, b in meas[k:j]:
            r = barcode.get(int(code))
            if r is not None and r not in rows:
                rows.append(r)
                beta.append(b)
                dist.append(d)
        out.append((float(np.mean(meas[k:j, 0])), np.array(rows, dtype=int), np.array(beta), np.array(dist)))
        k = j
    return out


def vicon(data: Path, robot: int, times: np.ndarray) -> np.ndarray:
    """``(n, 3)`` Vicon poses interpolated at ``times`` (heading along the shorter arc)."""
    gt = _table(data / f"Robot{robot}_Groundtruth.dat.gz")
    th = np.unwrap(gt[:, 3])
    return np.stack(
        [
            np.interp(times, gt[:, 0], gt[:, 1]),
            np.interp(times, gt[:, 0], gt[:, 2]),
            np.interp(times, gt[:, 0], th),
        ],
        axis=1,
    )


def noisy(rng: np.random.Generator, true: OdometryStep) -> OdometryStep:
    """A reading whose error is uniform within the bounds (computed from the reading, so checked)."""
    while True:
        et, eth = ODOMETRY.bounds(true)
        u = rng.uniform(-1.0, 1.0, 3) * (1 - 1e-9)
        meas = OdometryStep(true.dx + u[0] * et, true.dy + u[1] * et, true.dtheta + u[2] * eth)
        et2, eth2 = ODOMETRY.bounds(meas)
        if (
            abs(meas.dx - true.dx) <= et2
            and abs(meas.dy - true.dy) <= et2
            and abs(meas.dtheta - true.dtheta) <= eth2
        ):
            return meas


def bound_holds(
    m: Map,
    rows: np.ndarray,
    beta: np.ndarray,
    dist: np.ndarray,
    pose: np.ndarray,
    n_o: int,
    ranges: RangeErrorModel | None,
) -> bool:
    """All but ``n_o`` sightings within their bounds at ``pose`` (plain atan2 and hypot).

    A sighting holds when its bearing is within ``δβ`` of its landmark's direction
    and, with ``ranges``, its range within the range bound of the distance.
    """
    bad = 0
    for r, b, d in zip(rows, beta, dist, strict=True):
        lx, ly = m.landmarks[r]
        e = math.remainder(b - (math.atan2(ly - pose[1], lx - pose[0]) - pose[2]), 2 * math.pi)
        off = abs(d - math.hypot(lx - pose[0], ly - pose[1]))
        bad += abs(e) > BOUND or (ranges is not None and off > ranges.bound(float(d)))
    return bad <= n_o


def constraints(m: Map, rows: np.ndarray, beta: np.ndarray, dist: np.ndarray, ranges: RangeErrorModel | None):
    """One frame's constraints: bearings, and range rings with ``ranges``."""
    if ranges is None:
        return BearingConstraints.build(m.landmarks, beta, BOUND, rows)
    err = ranges.bound(dist)
    return BearingConstraints.build(m.landmarks, beta, BOUND, rows, ranges=dist, range_error=err)


def range_error_table(m: Map, fr: list[Frame], truth: np.ndarray) -> str:
    """Quantiles of the measured range error against the Vicon distance, absolute and relative."""
    err, rel = [], []
    for (_t, rows, _beta, dist), pose in zip(fr, truth, strict=True):
        for r, d in zip(rows, dist, strict=True):
            true = math.hypot(m.landmarks[r][0] - pose[0], m.landmarks[r][1] - pose[1])
            err.append(abs(d - true))
            rel.append(abs(d - true) / max(true, 1e-9))
    if not err:
        return "no sightings"
    qs = (50, 90, 95, 99)
    a = " / ".join(f"{np.percentile(err, v):.3f}" for v in qs)
    b = " / ".join(f"{100 * np.percentile(rel, v):.1f}" for v in qs)
    return f"range error |d - d_Vicon| p50/p90/p95/p99: {a} m; relative {b} % ({len(err)} sightings)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--robot", type=int, nargs="+", default=[1])
    ap.add_argument("--frames", type=int, default=None, help="first N frames only")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--outliers", type=int, default=OUTLIERS, help="n_o per frame")
    ap.add_argument(
        "--init-radius",
        type=float,
        default=None,
        help="start from the Vicon pose ± R m, ± 10° (default: global)",
    )
    ap.add_argument("--range-error", type=float, default=None, help="use the ranges: absolute bound (m)")
    ap.add_argument("--range-rel", type=float, default=0.0, help="with --range-error: plus this share of d")
    args = ap.parse_args()
    ranges = None if args.range_error is None else RangeErrorModel(args.range_error, args.range_rel)
    if not args.data.exists():
        sys.exit(f"{args.data} not found (the shared data folder ../shared/data is absent)")
    m, barcode = load_map(args.data)
    print(
        f"MR.CLAM dataset 6; δβ = {BOUND} rad, n_o = {args.outliers}, eps {EPS} m / {EPS_DEG}°, "
        f"arena {ARENA[:4].tolist()}; "
        "SYNTHETIC odometry: Vicon increments + uniform errors within "
        f"{ODOMETRY.trans_abs} m + {ODOMETRY.trans_rel:.0%}, {math.degrees(ODOMETRY.theta_abs):g}° + "
        f"{ODOMETRY.theta_rel:.0%} + {math.degrees(ODOMETRY.theta_per_m):g}°/m (seed {args.seed}); "
        + ("global start" if args.init_radius is None else f"start: Vicon pose ± {args.init_radius} m, ± 10°")
        + ("" if ranges is None else f"; ranges within {ranges.absolute} m + {100 * ranges.relative:g} %")
    )
    for robot in args.robot:
        run_robot(
            m, barcode, args.data, robot, args.frames, args.seed, args.init_radius, args.outliers, ranges
        )


def run_robot(
    m: Map,
    barcode: dict[int, int],
    data: Path,
    robot: int,
    n_frames: int | None,
    seed: int,
    init: float | None,
    n_o: int,
    ranges: RangeErrorModel | None,
) -> None:
    fr = frames(data, robot, barcode)[:n_frames]
    times = np.array([f[0] for f in fr])
    truth = vicon(data, robot, times)
    rng = np.random.default_rng(seed)
    region = None if init is None else InitialRegion(tuple(truth[0]), init, math.radians(10))
    opts = TrackOptions(
        init=region,
        sivia=SiviaOptions(eps=EPS, eps_theta=math.radians(EPS_DEG), time_limit=STEP_TIME_LIMIT),
        odometry=ODOMETRY,
        outliers=OutlierAllowance(n_o),
        domain=Domain((ARENA[0], ARENA[1]), (ARENA[2], ARENA[3])),
    )
    obs = Observer(m, opts)
    rec_rows = []
    held_since_start = True
    print(range_error_table(m, fr, truth))
    for k, (t, rows, beta, dist) in enumerate(fr):
        pose = truth[k]
        odo = () if k == 0 else (noisy(rng, relative_pose(tuple(truth[k - 1]), tuple(pose))),)
        c = constraints(m, rows, beta, dist, ranges)
        seen = LandmarkSightings(c, tuple(m.landmark_ids[r] for r in rows))
        step = TrackStep(k, t, seen, odo, (float(pose[0]), float(pose[1]), float(pose[2])))
        rec = obs.update(step)
        holds = bound_holds(m, rows, beta, dist, pose, n_o, ranges)
        held_since_start &= holds
        if rec.status in ("lost", "relocalized"):
            held_since_start = holds
        area = xy_area(as_paving(rec.boxes, rec.inside))
        rec_rows.append(
            {
                "n": len(rows),
                "covered": rec.covers(step.truth),
                "holds": holds,
                "held": held_since_start,
                "status": rec.status,
                "hyps": len(rec.hypotheses),
                "area": area,
                "width": math.degrees(heading_width(rec)),
                "time": rec.time_s,
                "complete": rec.complete,
            }
        )
    print(f"\nrobot {robot}: {len(fr)} frames over {times[-1] - times[0]:.0f} s of the log")
    report_robot(robot, rec_rows, n_o)
    compare_snapshots(m, fr, truth, rec_rows, n_o, ranges)


def _share(flags) -> str:
    flags = list(flags)
    return f"{100 * sum(flags) / len(flags):.1f} % of {len(flags)}" if flags else "–"


def report_robot(robot: int, rows: list[dict], n_o: int) -> None:
    n = np.array([r["n"] for r in rows])
    print(
        "bearings per frame 0/1/2/≥3: "
        + " / ".join(str(int(v)) for v in (np.sum(n == 0), np.sum(n == 1), np.sum(n == 2), np.sum(n >= 3)))
    )
    statuses = [r["status"] for r in rows]
    print("statuses:", {s: statuses.count(s) for s in dict.fromkeys(statuses)})
    first = next((k for k, r in enumerate(rows) if r["status"] == TRACKING and r["n"] > n_o), None)
    fix = [k for k, r in enumerate(rows) if r["hyps"] == 1 and r["area"] <= FIX_AREA]
    print(
        f"first single hypothesis after a constraining frame: step {first}; first fix (one hypothesis, "
        f"≤ {FIX_AREA} m²): step {fix[0] if fix else None}; frames with a fix: {len(fix)}"
    )
    hyps = [r["hyps"] for r in rows]
    area = [r["area"] for r in rows]
    width = [r["width"] for r in rows]
    ms = [1000 * r["time"] for r in rows]
    print(
        "| frames | Vicon pose in the set | where the bound held at the frame "
        "| where it held at every frame so far "
        "| hypotheses median / p90 / max | set area m² median / p90 | heading width ° median / p90 "
        "| time ms median / p90 | incomplete (time limit) |"
    )
    print("|" + " --- |" * 9)
    print(
        f"| {len(rows)} | {_share(r['covered'] for r in rows)} "
        f"| {_share(r['covered'] for r in rows if r['holds'])} "
        f"| {_share(r['covered'] for r in rows if r['held'])} "
        f"| {q(hyps, 50):.0f} / {q(hyps, 90):.0f} / {max(hyps)} | {q(area, 50):.3g} / {q(area, 90):.3g} "
        f"| {q(width, 50):.3g} / {q(width, 90):.3g} | {q(ms, 50):.0f} / {q(ms, 90):.0f} "
        f"| {sum(not r['complete'] for r in rows)} |"
    )


def compare_snapshots(
    m: Map, fr, truth: np.ndarray, rows: list[dict], n_o: int, ranges: RangeErrorModel | None
) -> None:
    """Single-snapshot sets on the frames with at least three bearings, beside the tracker's there."""
    opts = SetOptions(eps=EPS, eps_theta=math.radians(EPS_DEG), outliers=n_o, time_limit=STEP_TIME_LIMIT)
    snap, track = [], []
    for k, (_t, lm_rows, beta, dist) in enumerate(fr):
        if len(lm_rows) < 3:
            continue
        c = constraints(m, lm_rows, beta, dist, ranges)
        t0 = time.perf_counter()
        res = localize_bearing_set(c, ARENA, opts)
        dt = time.perf_counter() - t0
        snap.append(
            {
                "covered": bool(res.paving.contains(truth[k][None, :])[0]),
                "holds": rows[k]["holds"],
                "hyps": len(res.hypotheses),
                "area": xy_area(res.paving),
                "width": math.degrees(heading_width(res)),
                "time": dt,
            }
        )
        track.append(rows[k])
    if not snap:
        print("no frame with three bearings or more")
        return
    print(
        f"\nframes with ≥ 3 bearings ({len(snap)}): tracker against single-snapshot sets (n_o = {n_o})"
    )
    print(
        "| method | Vicon pose in the set | where the bound held | hypotheses median / max "
        "| set area m² median / p90 "
        "| heading width ° median / p90 | time ms median / p90 |"
    )
    print("|" + " --- |" * 7)
    for name, rs in (("tracker", track), ("snapshot", snap)):
        hyps, area, width = [r["hyps"] for r in rs], [r["area"] for r in rs], [r["width"] for r in rs]
        ms = [1000 * r["time"] for r in rs]
        print(
            f"| {name} | {_share(r['covered'] for r in rs)} "
            f"| {_share(r['covered'] for r in rs if r['holds'])} "
            f"| {q(hyps, 50):.0f} / {max(hyps)} | {q(area, 50):.3g} / {q(area, 90):.3g} "
            f"| {q(width, 50):.3g} / {q(width, 90):.3g} | {q(ms, 50):.0f} / {q(ms, 90):.0f} |"
        )


if __name__ == "__main__":
    main()
