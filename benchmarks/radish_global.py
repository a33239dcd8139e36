"""Global localization of real laser scans (Radish: ACES, Freiburg 101) over the whole map.

For each of the 50 test scans of an environment: a full-turn search over the
map's bounding box, against the segment map extracted from the other scans,
with bounds justified by the data (see `--help` and the README):

- beam direction known to ±0.5° (the data's stated angular uncertainty): ``γ = 0.5°``;
- range error ``0.2 m + 1 %`` by default: the segments are fitted to occupied cells of
  0.05 m with an rms of 2–3 cm (so a wall's surface can lie a cell or more from its
  line, and wall thickness is not modelled), the corrected pose is off by a few cm,
  ranges come in 1 cm steps, and the pose's half-degree heading error moves a hit by
  0.9 % of its range;
- outliers: a fraction of the readings with a return (default 45 %), since
  10–25 % of beams are blocked by people and clutter and more miss the extracted
  segments; the per-scan fraction actually needed at the corrected pose is printed.
  With these bounds they hold at the corrected pose in 49 of the 50 ACES scans and
  all 50 Freiburg ones. ``--outliers 0.3 --range-abs 0.1`` is the faster, less
  tolerant setting.

Prints per scan: time, boxes processed, paving size, hypotheses, whether the
corrected pose is inside the outer approximation, the distance from it to the
nearest hypothesis; then a summary. ``--sonar`` repeats each scan with a sonar
ring emulated from the laser (minimum range in each cone of 15°).

Data: Radish / University of Freiburg corrected CARMEN logs (see ../shared/data/README.md).
Run:  python benchmarks/radish_global.py --env aces [--scans 10] [--sonar] [--jobs 2]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from localizer.core.scan import Scan
from localizer.io.load import load_map
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import localize_ranges
from localizer.ranges.pointcheck import sector_hits

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "radish"
RANGE_MAX = {"aces": 50.0, "freiburg-101": 81.91}


def load_scans(env: str) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """``(scan_id, angles, ranges, pose)`` for each test scan; readings at max range are no return."""
    by_id: dict[int, list[dict[str, str]]] = {}
    with open(DATA / f"{env}_50scans.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            by_id.setdefault(int(row["scan_id"]), []).append(row)
    out = []
    for sid in sorted(by_id):
        rows = sorted(by_id[sid], key=lambda r: int(r["beam_index"]))
        ang = np.array([float(r["angle_rad"]) for r in rows])
        rng = np.array([float(r["range_m"]) for r in rows])
        rng = np.where((rng > 0) & (rng < RANGE_MAX[env] - 0.05), rng, np.inf)
        pose = np.array([float(rows[0][k]) for k in ("pose_x", "pose_y", "pose_theta")])
        out.append((sid, ang, rng, pose))
    return out



def start_record(env: str, lines: list[int], spec: str) -> int:
    """Laser record index of ``K``, or of test scan ``sK`` of ``<env>_50scans_index.csv``.

    ``lines``: the log line of each laser record (the index file names scans by line).
    """
    if not spec.startswith("s"):
        return int(spec)
    with open(DATA / f"{env}_50scans_index.csv", newline="") as fh:
        line = {int(r["scan_id"]): int(r["log_line"]) for r in csv.DictReader(fh)}[int(spec[1:])]
    return lines.index(line)


def laser_scan(
    ang: np.ndarray, rng: np.ndarray, half_width: float, err_abs: float, err_rel: float, env: str
) -> Scan:
    n = len(ang)
    err = err_abs + err_rel * np.where(np.isfinite(rng), rng, 0.0)
    return Scan(
        rng,
        ang,
        np.zeros((n, 2)),
        np.full(n, half_width),
        np.where(np.isfinite(rng), err, np.nan),
        range_max=RANGE_MAX[env],
    )


def sonar_from_laser(
    ang: np.ndarray, rng: np.ndarray, cone_deg: float, extra: float, err_abs: float, err_rel: float, env: str
) -> Scan:
    """A ring of sonars over the laser's field of view: each reads the minimum range in its cone."""
    edges = np.arange(ang.min(), ang.max() + 1e-9, math.radians(cone_deg))
    centres, ranges = [], []
    for lo in edges:
        sel = (ang >= lo - 1e-9) & (ang < lo + math.radians(cone_deg) - 1e-9)
        if sel.sum() < 2:
            continue
        centres.append(float(ang[sel].mean()))
        ranges.append(float(np.min(rng[sel])))
    a, r = np.array(centres), np.array(ranges)
    half = math.radians(cone_deg) / 2 + extra
    return laser_scan(a, r, half, err_abs, err_rel, env).__class__(
        r,
        a,
        np.zeros((len(a), 2)),
        np.full(len(a), half),
        np.where(np.isfinite(r), err_abs + err_rel * np.where(np.isfinite(r), r, 0), np.nan),
        range_max=RANGE_MAX[env],
    )


def needed_outliers(facets: np.ndarray, scan: Scan, pose: np.ndarray) -> int:
    """Readings inconsistent at the corrected pose (sector model): the allowance the truth needs."""
    hit, _ = sector_hits(facets, scan, pose)
    return int((~hit.any(axis=1) & np.isfinite(scan.ranges)).sum())


def run_one(args: tuple) -> dict:
    env, map_name, sid, ang, rng, pose, kind, opt_kw, frac, err_abs, err_rel = args
    m = load_map(DATA / map_name)
    if kind == "laser":
        scan = laser_scan(ang, rng, math.radians(0.5), err_abs, err_rel, env)
    else:
        scan = sonar_from_laser(ang, rng, 15.0, math.radians(0.5), err_abs, err_rel, env)
    n_used = int(np.isfinite(scan.ranges).sum())
    opts = SiviaOptions(outliers=min(int(frac * n_used), n_used - 1), **opt_kw)
    t0 = time.perf_counter()
    res = localize_ranges(m, scan, None, opts)
    total = time.perf_counter() - t0
    pav = res.paving
    covered = bool(pav.contains(pose[None, :])[0])
    if res.hypotheses:
        poses = np.array([h.pose for h in res.hypotheses])
        d = np.hypot(poses[:, 0] - pose[0], poses[:, 1] - pose[1])
        k = int(np.argmin(d))
        dtheta = abs((poses[k, 2] - pose[2] + math.pi) % (2 * math.pi) - math.pi)
        nearest, nearest_theta = float(d[k]), math.degrees(dtheta)
    else:
        nearest = nearest_theta = float("nan")
    return {
        "env": env,
        "kind": kind,
        "scan": sid,
        "beams": n_used,
        "outliers": opts.outliers,
        "needed": needed_outliers(m.facets, scan, pose),
        "solver_s": pav.stats.time_s,
        "total_s": total,
        "boxes": pav.stats.boxes_processed,
        "paving": len(pav.boxes),
        "hyp": len(res.hypotheses),
        "covered": covered,
        "nearest_m": nearest,
        "nearest_deg": nearest_theta,
        "complete": pav.complete,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=["aces", "freiburg-101", "both"], default="both")
    p.add_argument("--scans", type=int, default=50, help="how many of the 50 test scans")
    p.add_argument("--outliers", type=float, default=0.45, help="outlier allowance, fraction of readings")
    p.add_argument("--range-abs", type=float, default=0.2)
    p.add_argument("--range-rel", type=float, default=0.01)
    p.add_argument("--eps", type=float, default=0.1)
    p.add_argument("--eps-theta-deg", type=float, default=2.0)
    p.add_argument(
        "--time-limit", type=float, default=30.0, help="per scan (s); past it the paving is flagged"
    )
    p.add_argument("--sonar", action="store_true", help="also a sonar ring emulated from the laser")
    p.add_argument("--sonar-outliers", type=float, default=0.25, help="outlier allowance of the sonar ring")
    p.add_argument("--laser", action=argparse.BooleanOptionalAction, default=True)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--csv", type=Path, help="also write the per-scan rows here")
    a = p.parse_args()
    if not DATA.is_dir():
        print(f"radish data not found at {DATA}: nothing to run", file=sys.stderr)
        return
    envs = ["aces", "freiburg-101"] if a.env == "both" else [a.env]
    opt_kw = {"eps": a.eps, "eps_theta": math.radians(a.eps_theta_deg), "time_limit": a.time_limit}
    kinds = (["laser"] if a.laser else []) + (["sonar"] if a.sonar else [])
    tasks = []
    for env in envs:
        for sid, ang, rng, pose in load_scans(env)[: a.scans]:
            for kind in kinds:
                frac = a.outliers if kind == "laser" else a.sonar_outliers
                tasks.append(
                    (
                        env,
                        f"{env}_segments.csv",
                        sid,
                        ang,
                        rng,
                        pose,
                        kind,
                        opt_kw,
                        frac,
                        a.range_abs,
                        a.range_rel,
                    )
                )
    cols = [
        "env",
        "kind",
        "scan",
        "beams",
        "outliers",
        "needed",
        "solver_s",
        "total_s",
        "boxes",
        "paving",
        "hyp",
        "covered",
        "nearest_m",
        "nearest_deg",
        "complete",
    ]
    print(" ".join(f"{c:>11}" for c in cols), flush=True)
    rows = []
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        for row in pool.map(run_one, tasks):
            rows.append(row)
            print(
                " ".join(
                    f"{row[c]:>11.3f}" if isinstance(row[c], float) else f"{row[c]!s:>11}" for c in cols
                ),
                flush=True,
            )
    if a.csv:
        with open(a.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)
    print()
    print(
        f"{'env':>13} {'kind':>6} {'scans':>5} {'covered':>8} {'median s':>9} {'p90 s':>7} {'max s':>7} "
        f"{'median total s':>14} {'p90 total s':>11} "
        f"{'incomplete':>10} {'median hyp':>10} {'ambiguous':>9} {'median near m':>13}"
    )
    for env in envs:
        for kind in kinds:
            sel = [r for r in rows if r["env"] == env and r["kind"] == kind]
            if not sel:
                continue
            t = np.array([r["solver_s"] for r in sel])
            whole = np.array([r["total_s"] for r in sel])
            print(
                f"{env:>13} {kind:>6} {len(sel):>5} {sum(r['covered'] for r in sel):>8} {np.median(t):9.2f} "
                f"{np.quantile(t, 0.9):7.2f} {t.max():7.2f} "
                f"{np.median(whole):14.2f} {np.quantile(whole, 0.9):11.2f} "
                f"{sum(not r['complete'] for r in sel):>10} "
                f"{np.median([r['hyp'] for r in sel]):10.0f} {sum(r['hyp'] > 1 for r in sel):>9} "
                f"{np.nanmedian([r['nearest_m'] for r in sel]):13.3f}"
            )


if __name__ == "__main__":
    main()
