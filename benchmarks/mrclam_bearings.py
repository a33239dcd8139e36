"""``localize bearings`` on real data: the UTIAS MRCLAM snapshots.

Data: K. Y. K. Leung, T. D. Barfoot, H. H. T. Liu, "The UTIAS Multi-Robot
Cooperative Localization and Mapping Dataset", International Journal of
Robotics Research 30(8):969–974, 2011 — dataset 6, as 1349 snapshots in which a
robot's camera saw at least three static landmarks within 0.1 s, with the Vicon
pose interpolated at that time (``../shared/data/mrclam/``, see its README).

Every snapshot is solved as one scan of a batch. The tables give, per number of
landmarks seen, the position and heading errors against Vicon (median, p90,
p99) without and with outlier rejection, the share of snapshots the solver
accepts (status ``ok``), and the calibration of the reported covariance: the
NEES ``eᵀ Σ⁻¹ e`` of the pose error, whose mean is 3 and median 2.37 when the
covariance is right.

Run: ``python benchmarks/mrclam_bearings.py [--data DIR]``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from localizer.bearings.robust import solve_robust_batch
from localizer.bearings.solve import BatchSolution, solve_batch
from localizer.core.angles import wrap_angle

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "mrclam"
SNAPSHOTS = "dataset6_bearing_snapshots.csv"
CHI2_3_95 = 7.814727903251178
CHI2_3_MEDIAN = 2.365973884375338


def load(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Padded landmarks ``(S, N, 2)``, bearings and mask ``(S, N)``, truth ``(S, 3)``, robot ids ``(S,)``."""
    groups: dict[str, list[dict[str, str]]] = defaultdict(list)
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            groups[row["snapshot_id"]].append(row)
    width = max(len(g) for g in groups.values())
    s = len(groups)
    lm, beta = np.zeros((s, width, 2)), np.zeros((s, width))
    mask = np.zeros((s, width), dtype=bool)
    truth, robot = np.zeros((s, 3)), np.zeros(s, dtype=int)
    for i, rows in enumerate(groups.values()):
        for j, r in enumerate(rows):
            lm[i, j] = float(r["landmark_x"]), float(r["landmark_y"])
            beta[i, j] = float(r["bearing_rad"])
            mask[i, j] = True
        truth[i] = float(rows[0]["gt_x"]), float(rows[0]["gt_y"]), float(rows[0]["gt_theta"])
        robot[i] = int(rows[0]["robot"])
    return lm, beta, mask, truth, robot


def pose_errors(sol: BatchSolution, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position error (m), heading error (rad) and NEES per snapshot."""
    err = sol.poses - truth
    err[:, 2] = wrap_angle(err[:, 2])
    pos = np.hypot(err[:, 0], err[:, 1])
    nees = np.full(len(err), np.nan)
    good = np.isfinite(err).all(axis=1) & np.isfinite(sol.covariances).all(axis=(1, 2))
    if good.any():
        nees[good] = np.einsum(
            "bi,bi->b", err[good], np.linalg.solve(sol.covariances[good], err[good][..., None])[..., 0]
        )
    return pos, err[:, 2], nees


def pct(values: np.ndarray, q: float) -> float:
    v = values[np.isfinite(values)]
    return float(np.percentile(v, q)) if len(v) else math.nan


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help=f"folder of {SNAPSHOTS}")
    args = parser.parse_args()
    path = args.data / SNAPSHOTS
    if not path.exists():
        print(f"MRCLAM snapshots not found at {path}: nothing to measure (see ../shared/data/README.md).")
        return 0
    lm, beta, mask, truth, _robot = load(path)
    counts = mask.sum(axis=1)
    print("# localize bearings on UTIAS MRCLAM dataset 6 (Leung, Barfoot & Liu, IJRR 2011)")
    print(f"{len(beta)} snapshots, {int(counts.sum())} bearings; landmarks per snapshot: "
          + ", ".join(f"{n}: {int((counts == n).sum())}" for n in np.unique(counts)))  # fmt: skip

    # The measured bearing errors, for reference.
    d = lm - truth[:, None, :2]
    e = wrap_angle(beta - (np.arctan2(d[..., 1], d[..., 0]) - truth[:, None, 2]))[mask]
    mad = np.median(np.abs(e - np.median(e)))
    print(f"bearing errors against Vicon: median {np.median(e):+.4f} rad, MAD {mad:.4f} rad "
          f"(robust σ {1.4826 * mad:.4f} rad = {math.degrees(1.4826 * mad):.2f}°), "
          f"p95 |e| {np.percentile(np.abs(e), 95):.4f}, p99 {np.percentile(np.abs(e), 99):.4f}, "
          f"max {np.abs(e).max():.2f}")  # fmt: skip

    sigma = math.radians(0.5)
    sig = np.full(beta.shape, sigma)
    configs = {
        "shimshoni, σ estimated": lambda: solve_batch(lm, beta, mask),
        "shimshoni, σ 0.5°": lambda: solve_batch(lm, beta, mask, sig),
        "linear, σ 0.5°": lambda: solve_batch(lm, beta, mask, sig, "linear"),
        "ml, σ 0.5°": lambda: solve_batch(lm, beta, mask, sig, "ml"),
        "shimshoni, σ 0.5°, --outliers auto": lambda: solve_robust_batch(lm, beta, mask, sig),
        "ml, σ 0.5°, --outliers auto": lambda: solve_robust_batch(lm, beta, mask, sig, "ml"),
        "shimshoni, σ estimated, --outliers auto": lambda: solve_robust_batch(lm, beta, mask),
    }
    results = {}
    for name, run in configs.items():
        t0 = time.perf_counter()
        sol = run()
        dt = time.perf_counter() - t0
        results[name] = (sol, *pose_errors(sol, truth), dt)

    print("\n## Position error (m) and heading error (°) against Vicon, per number of landmarks N")
    print("('well' = the snapshots not flagged ill_conditioned, any N)\n")
    print(f"{'method':<40} {'N':>4} {'scans':>5} {'ok %':>6}  {'pos med':>8} {'p90':>7} {'p99':>7}  "
          f"{'θ° med':>7} {'p90':>6} {'p99':>6}")  # fmt: skip
    for name, (sol, pos, head, _nees, dt) in results.items():
        well = (sol.flags & 1) == 0  # not flagged ill_conditioned
        groups = [(str(n), counts == n) for n in np.unique(counts)]
        groups += [("all", counts > 0), ("well", well)]
        for k, (label_n, sel) in enumerate(groups):
            ok = 100.0 * np.mean(sol.status[sel] == "ok")
            h = np.degrees(np.abs(head[sel]))
            p = pos[sel]
            label = name if k == 0 else ""
            print(
                f"{label:<40} {label_n:>4} {int(sel.sum()):>5} {ok:>6.1f}  {pct(p, 50):>8.3f} "
                f"{pct(p, 90):>7.3f} {pct(p, 99):>7.3f}  "
                f"{pct(h, 50):>7.2f} {pct(h, 90):>6.2f} {pct(h, 99):>6.2f}"
            )
        print(f"{'':<40} time {dt * 1e3:.0f} ms for {len(beta)} snapshots")

    print("\n## Covariance calibration: NEES of the pose error over the accepted snapshots")
    print(
        "(a right covariance gives mean 3, median 2.37, 95 % ≤ 7.81; 'well' = not flagged ill_conditioned)\n"
    )
    print(
        f"{'method':<40} {'N':>5} {'scans':>5} {'mean':>9} {'median':>7} {'≤7.81 %':>8}  "
        f"{'σ fitting the median':>20}"
    )
    ill = 1  # the ill_conditioned bit of BatchSolution.flags
    for name, (sol, _pos, _head, nees, _dt) in results.items():
        ok = (sol.status == "ok") & np.isfinite(nees)
        first = True
        groups = (("3", counts == 3), ("4-5", (counts >= 4) & (counts <= 5)), ("6-8", counts >= 6),
                  ("all", counts > 0), ("well", (sol.flags & ill) == 0))  # fmt: skip
        for label, sel in groups:
            v = nees[sel & ok]
            if not len(v):
                continue
            med = float(np.median(v))
            fit = f"{math.degrees(sigma * math.sqrt(med / CHI2_3_MEDIAN)):.2f}°" if "0.5°" in name else "-"
            print(f"{name if first else '':<40} {label:>5} {len(v):>5} {np.mean(v):>9.1f} {med:>7.2f} "
                  f"{100 * np.mean(v <= CHI2_3_95):>8.1f}  {fit:>20}")  # fmt: skip
            first = False
    return 0


if __name__ == "__main__":
    sys.exit(main())
