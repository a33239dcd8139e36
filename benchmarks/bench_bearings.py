"""Monte-Carlo accuracy and speed of the bearing solvers (``localize bearings``).

For each layout, number of landmarks ``N`` and noise ``σ``, many random scans
are solved by ``linear``, ``shimshoni`` and ``ml``; the table gives the RMS
position and heading errors divided by the Cramér–Rao bound (RMS of the
bound's standard deviations over the same scans), the ratio ``shimshoni/ml``
and the rate of catastrophic failures (error² above 25 × the bound's trace,
position or heading, or no pose at all). Then: misidentified landmarks
(1–2 of 10 bearings replaced by wrong ones) with and without rejection, and
the time per solve, single and batched.

Layouts:
- ``circle``: N landmarks spread round a circle of 10 m radius (even spacing,
  jittered by ±40 % of it, random rotation), the robot within 2.5 m of the centre;
- ``field``: N landmarks uniform over a 20 m × 20 m field, the robot uniform
  over its central 10 m × 10 m; every landmark is seen.

Run: ``python benchmarks/bench_bearings.py`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import math
import os
import time
import timeit

import numpy as np

from localizer.bearings.robust import solve_robust_batch
from localizer.bearings.solve import crb, solve_batch, solve_bearings
from localizer.bearings.total import total_pose
from localizer.core.angles import wrap_angle

METHODS = ("linear", "shimshoni", "ml")


def layout(kind: str, rng: np.random.Generator, trials: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Landmarks ``(trials, n, 2)`` and true poses ``(trials, 3)``."""
    if kind == "circle":
        ang = np.arange(n) * 2 * np.pi / n + rng.uniform(0, 2 * np.pi, (trials, 1))
        ang = ang + rng.uniform(-0.4, 0.4, (trials, n)) * 2 * np.pi / n
        lm = 10.0 * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        xy = rng.uniform(-1, 1, (trials, 2)) * 2.5
    else:
        lm = rng.uniform(-10, 10, (trials, n, 2))
        xy = rng.uniform(-5, 5, (trials, 2))
    return lm, np.column_stack([xy, rng.uniform(0, 2 * np.pi, trials)])


def bearings_from(lm: np.ndarray, pose: np.ndarray) -> np.ndarray:
    d = lm - pose[:, None, :2]
    return wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - pose[:, None, 2])


def errors(est: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Squared position and heading errors per trial (inf where no pose)."""
    e2 = np.sum((est[:, :2] - pose[:, :2]) ** 2, axis=1)
    h2 = wrap_angle(est[:, 2] - pose[:, 2]) ** 2
    bad = ~np.isfinite(e2) | ~np.isfinite(h2)
    return np.where(bad, np.inf, e2), np.where(bad, np.inf, h2)


def accuracy_table(trials: int, seed: int) -> list[dict]:
    """The Monte-Carlo table; returns one dict per cell."""
    rows = []
    print("\n## Accuracy against the Cramér–Rao bound\n")
    print("RMS/CRB: RMS error over the scans / RMS of the bound's standard deviation over the same scans.")
    print("norm: √mean(e²/trace CRB) per scan, which heavy-tailed bounds (field layout) cannot dominate.")
    print("fail: % of scans with no pose or error² > 25 × trace of the bound (position or heading).\n")
    short = ("lin", "shim", "ml")
    head = (
        f"{'layout':<7}{'N':>3}{'σ°':>5} {'CRB m':>8} "
        + "".join(f"{s:>7}" for s in short)
        + f" {'CRB θ°':>8} "
        + "".join(f"{s:>7}" for s in short)
        + f" {'shim/ml':>8} "
        + "".join(f"{'n.' + s:>8}" for s in short)
        + " "
        + "".join(f"{'f%' + s:>8}" for s in short)
    )
    print(f"{'':<16}{'':>8} {'RMS/CRB position':^21} {'':>8} {'RMS/CRB heading':^21}")
    print(head)
    for kind in ("circle", "field"):
        for n in (3, 4, 6, 10, 20):
            for sigma_deg in (0.5, 1.0, 2.0):
                rng = np.random.default_rng([seed, n, int(sigma_deg * 10), kind == "field"])
                sigma = math.radians(sigma_deg)
                lm, pose = layout(kind, rng, trials, n)
                beta = bearings_from(lm, pose) + rng.normal(0, sigma, (trials, n))
                bound = crb(lm, pose, sigma)
                b_pos = bound[:, 0, 0] + bound[:, 1, 1]
                b_th = bound[:, 2, 2]
                row: dict = {"layout": kind, "n": n, "sigma_deg": sigma_deg}
                row["crb_pos"] = math.sqrt(np.mean(b_pos))
                row["crb_theta"] = math.sqrt(np.mean(b_th))
                sq = {}
                for m in METHODS:
                    est = solve_batch(lm, beta, sigmas=np.full(beta.shape, sigma), method=m).poses
                    e2, h2 = errors(est, pose)
                    fail = ~np.isfinite(e2) | (e2 > 25 * b_pos) | (h2 > 25 * b_th)
                    ok = np.isfinite(e2)
                    sq[m] = e2
                    row[m] = {
                        "pos": math.sqrt(np.mean(e2[ok]) / np.mean(b_pos[ok])),
                        "theta": math.sqrt(np.mean(h2[ok]) / np.mean(b_th[ok])),
                        "norm": math.sqrt(np.mean(e2[ok] / b_pos[ok])),
                        "fail": 100.0 * np.mean(fail),
                    }
                both = np.isfinite(sq["shimshoni"]) & np.isfinite(sq["ml"])
                row["shim_ml"] = math.sqrt(np.mean(sq["shimshoni"][both]) / np.mean(sq["ml"][both]))
                rows.append(row)
                print(
                    f"{kind:<7}{n:>3}{sigma_deg:>5} {row['crb_pos']:>8.4f} "
                    + "".join(f"{row[m]['pos']:>7.3f}" for m in METHODS)
                    + f" {math.degrees(row['crb_theta']):>8.3f} "
                    + "".join(f"{row[m]['theta']:>7.3f}" for m in METHODS)
                    + f" {row['shim_ml']:>8.4f} "
                    + "".join(f"{row[m]['norm']:>8.3f}" for m in METHODS)
                    + " "
                    + "".join(f"{row[m]['fail']:>8.2f}" for m in METHODS)
                )
    return rows


def outlier_table(trials: int, seed: int) -> None:
    print(
        "\n## Misidentified landmarks: circle layout, N = 10, σ = 1°; RMS position error / clean shimshoni\n"
    )
    rng = np.random.default_rng([seed, 99])
    n, sigma = 10, math.radians(1.0)
    lm, pose = layout("circle", rng, trials, n)
    clean = bearings_from(lm, pose) + rng.normal(0, sigma, (trials, n))
    sig = np.full(clean.shape, sigma)
    e_clean, _ = errors(solve_batch(lm, clean, sigmas=sig).poses, pose)
    rms_clean = math.sqrt(np.mean(e_clean))
    print(f"clean RMS position error {rms_clean:.4f} m\n")
    print(
        f"{'wrong':>5}  {'no rejection':>12}  {'auto, σ known':>13}  {'auto, σ unknown':>15}  "
        f"{'N=2, σ known':>12}"
        f"  {'oracle':>6}  {'time/scan':>9}"
    )
    for k in (1, 2):
        beta = clean.copy()
        bad = np.zeros(clean.shape, dtype=bool)
        idx = np.argsort(rng.uniform(size=(trials, n)), axis=1)[:, :k]
        np.put_along_axis(bad, idx, True, axis=1)
        beta[bad] = rng.uniform(-np.pi, np.pi, bad.sum())
        out = []
        e, _ = errors(solve_batch(lm, beta, sigmas=sig).poses, pose)
        out.append(math.sqrt(np.mean(e)) / rms_clean)
        t0 = time.perf_counter()
        e, _ = errors(solve_robust_batch(lm, beta, sigmas=sig).poses, pose)
        per_scan = (time.perf_counter() - t0) / trials
        out.append(math.sqrt(np.mean(e)) / rms_clean)
        e, _ = errors(solve_robust_batch(lm, beta).poses, pose)
        out.append(math.sqrt(np.mean(e)) / rms_clean)
        e, _ = errors(solve_robust_batch(lm, beta, sigmas=sig, max_outliers=2).poses, pose)
        out.append(math.sqrt(np.mean(e)) / rms_clean)
        e, _ = errors(solve_batch(lm, beta, sigmas=sig, use=~bad).poses, pose)
        out.append(math.sqrt(np.mean(e)) / rms_clean)
        print(
            f"{k:>2}/10  {out[0]:>12.2f}  {out[1]:>13.3f}  {out[2]:>15.3f}  {out[3]:>12.3f}  {out[4]:>6.3f}"
            f"  {per_scan * 1e6:>7.0f}µs"
        )


def timing_table(seed: int, batch: int) -> None:
    print(f"\n## Time per solve, N = 10 (load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)\n")
    rng = np.random.default_rng([seed, 7])
    n = 10
    lm, pose = layout("field", rng, batch, n)
    beta = bearings_from(lm, pose) + rng.normal(0, 0.01, (batch, n))
    print(f"{'method':<10} {'single call µs':>15} {'batched solves/s':>17}")
    for m in METHODS:
        one = (
            min(timeit.repeat(lambda m=m: solve_bearings(lm[0], beta[0], method=m), number=500, repeat=7))
            / 500
        )
        many = min(timeit.repeat(lambda m=m: solve_batch(lm, beta, method=m), number=1, repeat=3))
        print(f"{m:<10} {one * 1e6:>15.1f} {batch / many:>17,.0f}")
    lm3, beta3 = lm[:, :3], beta[:, :3]
    one = min(timeit.repeat(lambda: total_pose(lm3[0], beta3[0]), number=2000, repeat=7)) / 2000
    many = min(timeit.repeat(lambda: total_pose(lm3, beta3), number=1, repeat=3))
    print(f"{'ToTal (3)':<10} {one * 1e6:>15.1f} {batch / many:>17,.0f}   (pose only)")
    full3 = min(timeit.repeat(lambda: solve_bearings(lm3[0], beta3[0]), number=500, repeat=7)) / 500
    many3 = min(timeit.repeat(lambda: solve_batch(lm3, beta3), number=1, repeat=3))
    print(f"{'N = 3':<10} {full3 * 1e6:>15.1f} {batch / many3:>17,.0f}   (full solution by ToTal)")
    sub = slice(0, min(batch, 20000))
    many_r = min(
        timeit.repeat(lambda: solve_robust_batch(lm[sub], beta[sub], sigmas=0.01), number=1, repeat=2)
    )
    print(
        f"{'--outliers':<10} {'':>15} {(sub.stop - sub.start) / many_r:>17,.0f}"
        "   (auto, 120 triple hypotheses)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--trials", type=int, default=20000, help="Monte-Carlo scans per cell (default 20000)"
    )
    parser.add_argument(
        "--batch", type=int, default=100_000, help="scans in the batched timing (default 100000)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="2000 trials and a 20000-scan batch")
    parser.add_argument(
        "--only",
        choices=("accuracy", "outliers", "timing"),
        help="print one table only (timing on a quiet machine)",
    )
    args = parser.parse_args()
    trials, batch = (2000, 20000) if args.quick else (args.trials, args.batch)
    print(f"# localize bearings: Monte-Carlo accuracy ({trials} scans per cell) and speed")
    if args.only in (None, "accuracy"):
        accuracy_table(trials, args.seed)
    if args.only in (None, "outliers"):
        outlier_table(max(trials // 5, 1000), args.seed)
    if args.only in (None, "timing"):
        timing_table(args.seed, batch)


if __name__ == "__main__":
    main()
