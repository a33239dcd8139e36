"""Write the shipped class bearings: ``datasets/reflectors_bearings.csv`` over ``maps/reflectors.yaml``.

A 360° scanner at ``(5, 3.5, 20°)`` in the reflector hall sees every landmark
within 14 m; each bearing's error is uniform within ±0.8° (inside a
``--bearing-error 1deg`` bound). A reflector or a beacon cannot tell which one
it is, so its row names the landmark's class; the two barcoded landmarks name
their id. One extra return from a shiny pipe is labelled ``reflector`` (a
misread, for ``--outliers 1``). Columns: ``landmark, bearing_deg``.

Run: ``python benchmarks/make_reflector_bearings.py [--seed 2] [--out datasets/reflectors_bearings.csv]``.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from localizer.core.angles import wrap_angle
from localizer.io.load import load_map

ROOT = Path(__file__).resolve().parents[1]
POSE = (5.0, 3.5, math.radians(20.0))
RANGE_MAX = 14.0
NOISE = math.radians(0.8)
SPURIOUS_DEG = -100.0  # the pipe's direction in the robot frame, far from every landmark's


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "datasets" / "reflectors_bearings.csv")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    m = load_map(ROOT / "maps" / "reflectors.yaml")
    d = m.landmarks - np.array(POSE[:2])
    rel = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - POSE[2])
    seen = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) <= RANGE_MAX)
    rows = []
    for i in seen:
        name = m.landmark_classes[i] or m.landmark_ids[i]
        beta = float(wrap_angle(rel[i] + rng.uniform(-NOISE, NOISE)))
        rows.append([name, f"{math.degrees(beta):.4f}"])
    rows.append(["reflector", f"{SPURIOUS_DEG:.4f}"])
    with args.out.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["landmark", "bearing_deg"])
        w.writerows(rows)
    print(f"wrote {args.out}: {len(rows)} bearings ({len(seen)} landmarks seen, 1 spurious)")


if __name__ == "__main__":
    main()
