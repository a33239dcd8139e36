"""Guaranteed bearing sets: real data (MR.CLAM) and a reflector hall in simulation.

Data: K. Y. K. Leung, T. D. Barfoot, H. H. T. Liu, "The UTIAS Multi-Robot
Cooperative Localization and Mapping Dataset", IJRR 30(8):969–974, 2011 —
dataset 6, 1349 snapshots of at least three landmarks with the Vicon pose
(``../shared/data/mrclam/``).

Bounds. The data README gives the bearing error against Vicon: p95 0.026 rad,
p99 0.043 rad, 0.7 % beyond 0.05 rad, a few gross outliers. With
``δβ = 0.05 rad`` a snapshot of ``n`` bearings meets the bound on all of them
with probability about ``0.993ⁿ`` (96–98 %), and on all but one with one
outlier allowed (> 99.9 %). The tables say, per number of landmarks: the share
of snapshots whose set holds the Vicon pose, overall and where the stated
bound holds (goal: all of them); the set's area in ``(x, y)`` and heading
width against the point estimate's 95 % ellipse (σ = 0.5°, as in
``mrclam_bearings.py``); and how often the ellipse misses the truth where the
set does not. The same with unknown association (any of the 15 landmarks may
explain any bearing). The search box is the arena, ``x ∈ [−1, 6.5]``,
``y ∈ [−6, 6.5]`` m, all headings.

Reflector hall (simulation): 8–20 identical reflectors in a 30 m × 20 m hall, a
360° scanner giving bearing (±0.5°) and range (±0.05 m) to every reflector
within 15 m, and 10 % more returns from things that are not reflectors;
global localization over the whole hall with unknown association.

Run: ``python benchmarks/bearing_sets.py [--data DIR] [--every K] [--only mrclam|anonymous|hall]``.
Times are wall times on whatever machine runs it (quote them with its load).
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from localizer.bearings.constraints import BearingConstraints
from localizer.bearings.guaranteed import SetOptions
from localizer.bearings.setpipeline import localize_bearing_set, point_estimates
from localizer.core.angles import wrap_angle
from localizer.ranges.paving import Paving

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "mrclam"
ARENA = np.array([-1.0, 6.5, -6.0, 6.5, 0.0, 2 * math.pi])
BOUND = 0.05
SIGMA = math.radians(0.5)
CHI2_2_95 = 5.991464547107979
# Precision of the pavings on MR.CLAM: the three-landmark sets are several m² wide.
EPS, EPS_DEG = 0.1, 2.0


def load(path: Path) -> list[dict]:
    """Snapshots: landmark ids, positions, bearings, truth."""
    groups: dict[str, list[dict[str, str]]] = defaultdict(list)
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            groups[row["snapshot_id"]].append(row)
    out = []
    for rows in groups.values():
        out.append(
            {
                "ids": [int(r["landmark_id"]) for r in rows],
                "lm": np.array([[float(r["landmark_x"]), float(r["landmark_y"])] for r in rows]),
                "beta": np.array([float(r["bearing_rad"]) for r in rows]),
                "truth": np.array([float(rows[0][k]) for k in ("gt_x", "gt_y", "gt_theta")]),
            }
        )
    return out


def xy_area(p: Paving) -> float:
    """Area (m²) of the set's projection on ``(x, y)``, by rasterising at the finest box size."""
    b = p.boxes
    if not len(b):
        return 0.0
    wx, wy = float((b[:, 1] - b[:, 0]).min()), float((b[:, 3] - b[:, 2]).min())
    x0, y0 = b[:, 0].min(), b[:, 2].min()
    nx = math.ceil((b[:, 1].max() - x0) / wx - 1e-9)
    ny = math.ceil((b[:, 3].max() - y0) / wy - 1e-9)
    scale = max(1.0, math.sqrt(nx * ny / 4e6))  # cap the raster: coarser cells overestimate a little
    wx, wy = wx * scale, wy * scale
    nx, ny = math.ceil((b[:, 1].max() - x0) / wx), math.ceil((b[:, 3].max() - y0) / wy)
    grid = np.zeros((nx + 1, ny + 1), dtype=bool)
    i0 = np.floor((b[:, 0] - x0) / wx + 1e-9).astype(int)
    i1 = np.ceil((b[:, 1] - x0) / wx - 1e-9).astype(int)
    j0 = np.floor((b[:, 2] - y0) / wy + 1e-9).astype(int)
    j1 = np.ceil((b[:, 3] - y0) / wy - 1e-9).astype(int)
    for a, bb, c, d in zip(i0, i1, j0, j1, strict=True):
        grid[a:bb, c:d] = True
    return float(grid.sum() * wx * wy)


def heading_width(res) -> float:
    """Total heading arc of the hypotheses (rad)."""
    return float(sum(h.theta_width for h in res.hypotheses))


def ellipse(cov: np.ndarray) -> tuple[float, np.ndarray | None]:
    c = np.asarray(cov, dtype=float)[:2, :2]
    if not np.isfinite(c).all() or np.linalg.det(c) <= 0:
        return math.nan, None
    return math.pi * CHI2_2_95 * math.sqrt(np.linalg.det(c)), np.linalg.inv(c)


def q(a, p):
    return float(np.percentile(a, p)) if len(a) else math.nan


def run_mrclam(
    snaps: list[dict], every: int, anonymous: bool, all_lm: np.ndarray, all_ids: list[int]
) -> None:
    print(
        f"\n{'unknown' if anonymous else 'known'} association, δβ = {BOUND} rad, eps {EPS} m / {EPS_DEG}°, "
        f"every {every}th snapshot"
    )
    header = (
        "| N | n_o | snapshots | covered | bound holds | covered where it holds | set area m² median / p90 "
        "| heading width ° median / p90 | ellipse area m² median | ellipse misses, set covers "
        "| hypotheses median / max | time ms median / p90 |"
    )
    print(header)
    print("|" + " --- |" * (header.count("|") - 1))
    rows: dict[tuple[int, int], list[dict]] = defaultdict(list)
    for s in snaps[::every]:
        n = len(s["beta"])
        # One outlier among three bearings leaves two: no fix at all, so n_o = 1 from four on.
        outl = (0, 1) if n >= 4 else (0,)
        e_true = wrap_angle(
            s["beta"]
            - (np.arctan2(s["lm"][:, 1] - s["truth"][1], s["lm"][:, 0] - s["truth"][0]) - s["truth"][2])
        )
        within = int((np.abs(e_true) <= BOUND).sum())
        for n_o in outl:
            if anonymous:
                c = BearingConstraints.build(all_lm, s["beta"], BOUND)
            else:
                index = np.array([all_ids.index(i) for i in s["ids"]])
                c = BearingConstraints.build(all_lm, s["beta"], BOUND, index)
            t0 = time.perf_counter()
            res = localize_bearing_set(
                c,
                ARENA,
                SetOptions(eps=EPS, eps_theta=math.radians(EPS_DEG), outliers=n_o, max_boxes=2_000_000),
            )
            dt = time.perf_counter() - t0
            est = point_estimates(res, np.full(n, SIGMA))
            covered = bool(res.paving.contains(s["truth"])[0])
            ell_area, ell_miss = math.nan, None
            if est and est[0].solution.solved:
                area, inv = ellipse(est[0].solution.covariance)
                if inv is not None:
                    d = est[0].solution.pose[:2] - s["truth"][:2]
                    ell_area, ell_miss = area, bool(d @ inv @ d > CHI2_2_95)
            rows[(min(n, 6), n_o)].append(
                {
                    "covered": covered,
                    "holds": within >= n - n_o,
                    "area": xy_area(res.paving),
                    "heading": math.degrees(heading_width(res)),
                    "ellipse": ell_area,
                    "miss": ell_miss,
                    "hyps": len(res.hypotheses),
                    "ms": 1e3 * dt,
                    "complete": res.paving.complete,
                }
            )
    for key in sorted(rows):
        r = rows[key]
        cov = np.array([x["covered"] for x in r])
        holds = np.array([x["holds"] for x in r])
        area = np.array([x["area"] for x in r if x["covered"]])
        head = np.array([x["heading"] for x in r if x["covered"]])
        ell = np.array([x["ellipse"] for x in r if np.isfinite(x["ellipse"])])
        miss = [x for x in r if x["miss"] is not None and x["covered"]]
        n_label = f"{key[0]}" if key[0] < 6 else "6–8"
        print(
            f"| {n_label} | {key[1]} | {len(r)} | {100 * cov.mean():.1f} % | {100 * holds.mean():.1f} % "
            f"| {100 * cov[holds].mean():.1f} % | {q(area, 50):.3g} / {q(area, 90):.3g} "
            f"| {q(head, 50):.3g} / {q(head, 90):.3g} | {q(ell, 50):.3g} "
            f"| {sum(x['miss'] for x in miss)} of {len(miss)} "
            f"| {int(q([x['hyps'] for x in r], 50))} / {max(x['hyps'] for x in r)} "
            f"| {q([x['ms'] for x in r], 50):.0f} / {q([x['ms'] for x in r], 90):.0f} |"
        )
        if not all(x["complete"] for x in r):
            print(f"  ({sum(not x['complete'] for x in r)} runs stopped by the box budget)")


def run_hall(scans: int, seed: int = 5) -> None:
    rng = np.random.default_rng(seed)
    size = np.array([30.0, 20.0])
    db, dr, reach = math.radians(0.5), 0.05, 15.0
    print(
        "\nreflector hall 30 m × 20 m, unknown association, ±0.5° / ±0.05 m, 10 % spurious, eps 0.05 m / 1°"
    )
    header = (
        "| reflectors | scans | seen median | truth covered | hypotheses median / max "
        "| time ms median / p90 / max |"
    )
    print(header)
    print("|" + " --- |" * (header.count("|") - 1))
    for k in (8, 12, 16, 20):
        cov, hyps, ms, seen = [], [], [], []
        for _ in range(scans):
            lm = rng.uniform([0, 0], size, (k, 2))
            pose = np.array([*rng.uniform([1, 1], size - 1), rng.uniform(0, 2 * math.pi)])
            d = np.hypot(*(lm - pose[:2]).T)
            vis = np.flatnonzero(d <= reach)
            beta = (
                np.arctan2(lm[vis, 1] - pose[1], lm[vis, 0] - pose[0])
                - pose[2]
                + rng.uniform(-db, db, len(vis))
            )
            rng_m = d[vis] + rng.uniform(-dr, dr, len(vis))
            spurious = len(vis) // 10
            beta = np.concatenate([beta, rng.uniform(-math.pi, math.pi, spurious)])
            rng_m = np.concatenate([rng_m, rng.uniform(0.5, reach, spurious)])
            n_o = max(1, math.ceil(0.1 * len(beta)))
            c = BearingConstraints.build(lm, beta, db, None, rng_m, dr)
            t0 = time.perf_counter()
            res = localize_bearing_set(
                c,
                np.array([0, size[0], 0, size[1], 0, 2 * math.pi]),
                SetOptions(eps=0.05, eps_theta=math.radians(1), outliers=n_o),
            )
            ms.append(1e3 * (time.perf_counter() - t0))
            cov.append(bool(res.paving.contains(pose)[0]))
            hyps.append(len(res.hypotheses))
            seen.append(len(vis))
        print(
            f"| {k} | {scans} | {int(np.median(seen))} | {100 * np.mean(cov):.0f} % "
            f"| {int(np.median(hyps))} / {max(hyps)} "
            f"| {np.median(ms):.0f} / {q(ms, 90):.0f} / {max(ms):.0f} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--every", type=int, default=1, help="use every K-th snapshot (known association)")
    ap.add_argument("--every-anonymous", type=int, default=10)
    ap.add_argument("--hall-scans", type=int, default=50)
    ap.add_argument("--only", choices=("mrclam", "anonymous", "hall"))
    args = ap.parse_args()
    if args.only in (None, "mrclam", "anonymous"):
        snaps = load(args.data / "dataset6_bearing_snapshots.csv")
        table: dict[int, np.ndarray] = {}
        for s in snaps:
            for i, p in zip(s["ids"], s["lm"], strict=True):
                table[i] = p
        ids = sorted(table)
        all_lm = np.array([table[i] for i in ids])
        if args.only in (None, "mrclam"):
            run_mrclam(snaps, args.every, False, all_lm, ids)
        if args.only in (None, "anonymous"):
            run_mrclam(snaps, args.every_anonymous, True, all_lm, ids)
    if args.only in (None, "hall"):
        run_hall(args.hall_scans)


if __name__ == "__main__":
    main()
