"""Write the shipped landmark track: ``datasets/landmarks_track.csv`` over ``maps/landmarks.yaml``.

A simulated robot drives 30 steps of 0.3–0.5 m round the pillar of the
12 m × 8 m landmark room, with a camera of ±50° field of view seeing the
landmarks within 9 m (0 to 4 per frame). Every bearing's error is uniform
within ±1.5° (inside a ``--bearing-error 2deg`` bound); one bearing of step 12 is
labelled with the wrong landmark (a misread, for ``--outliers 1``). The
odometry poses accumulate increments whose errors are uniform within 80 % of
the default bounds of ``localize track`` (``0.05+10%``, ``2deg+10%``). The
rows carry ``scan, t, landmark, bearing_deg, odom_x, odom_y, odom_theta,
truth_x, truth_y, truth_theta``; frames that see nothing have no row (the odometry
composes over them).

Run: ``python benchmarks/make_landmark_track.py [--seed 4] [--out datasets/landmarks_track.csv]``.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
from pathlib import Path

import numpy as np

from localizer.io.load import load_map
from localizer.tracking.odometry import OdometryErrorModel, OdometryStep, compose, wrap_pi

ROOT = Path(__file__).resolve().parents[1]
FOV_HALF = math.radians(50)
RANGE_MAX = 9.0
NOISE = math.radians(1.5)
MISREAD_STEP = 12
ODOMETRY = OdometryErrorModel()  # the track command's defaults


def waypoints_walk(rng: np.random.Generator, n: int) -> list[tuple[float, float, float]]:
    """True poses: an anticlockwise loop round the pillar at (6, 4), keeping off the walls."""
    poses = [(2.5, 2.0, 0.0)]
    for _ in range(n - 1):
        x, y, t = poses[-1]
        # Steer towards the tangent of the circle of radius 2.5 m round the pillar.
        ang = math.atan2(y - 4.0, x - 6.0)
        r = math.hypot(x - 6.0, y - 4.0)
        want = ang + math.pi / 2 + 0.4 * (r - 2.8)
        turn = max(-0.5, min(0.5, wrap_pi(want - t)))
        step = OdometryStep(float(rng.uniform(0.3, 0.5)), 0.0, turn)
        poses.append(compose(poses[-1], step))
    return poses


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--out", type=Path, default=ROOT / "datasets" / "landmarks_track.csv")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    m = load_map(ROOT / "maps" / "landmarks.yaml")
    truth = waypoints_walk(rng, args.steps)
    odom = [truth[0]]
    for a, b in itertools.pairwise(truth):
        c, s = math.cos(a[2]), math.sin(a[2])
        dx, dy = b[0] - a[0], b[1] - a[1]
        true = OdometryStep(c * dx + s * dy, -s * dx + c * dy, wrap_pi(b[2] - a[2]))
        et, eth = ODOMETRY.bounds(true)
        u = rng.uniform(-0.8, 0.8, 3)
        odom.append(
            compose(
                odom[-1], OdometryStep(true.dx + u[0] * et, true.dy + u[1] * et, true.dtheta + u[2] * eth)
            )
        )
    rows = []
    for k, (pose, od) in enumerate(zip(truth, odom, strict=True)):
        d = m.landmarks - np.array(pose[:2])
        rel = np.array([wrap_pi(v) for v in np.arctan2(d[:, 1], d[:, 0]) - pose[2]])
        seen = np.flatnonzero((np.abs(rel) <= FOV_HALF) & (np.hypot(d[:, 0], d[:, 1]) <= RANGE_MAX))
        ids = [m.landmark_ids[i] for i in seen]
        if k == MISREAD_STEP and len(seen) >= 2:
            # The camera reads the first landmark's barcode as another landmark's.
            others = [lid for lid in m.landmark_ids if lid not in ids]
            ids[0] = others[0]
        for lid, i in zip(ids, seen, strict=True):
            beta = wrap_pi(float(rel[i] + rng.uniform(-NOISE, NOISE)))
            rows.append(
                [
                    k,
                    f"{0.5 * k:.1f}",
                    lid,
                    f"{math.degrees(beta):.4f}",
                    *(f"{v:.5f}" for v in od),
                    *(f"{v:.5f}" for v in pose),
                ]
            )
    with args.out.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "scan",
                "t",
                "landmark",
                "bearing_deg",
                "odom_x",
                "odom_y",
                "odom_theta",
                "truth_x",
                "truth_y",
                "truth_theta",
            ]
        )
        w.writerows(rows)
    per = np.bincount([r[0] for r in rows], minlength=args.steps)
    print(f"wrote {args.out}: {args.steps} steps, {len(rows)} bearings, per frame {per.tolist()}")


if __name__ == "__main__":
    main()
