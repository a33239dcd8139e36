"""Reading ROS bags: open a bag and read one scan, and read every scan of a 1,000-scan bag.

Bags of 1,000 LaserScan messages of 360 readings (plus /tf_static) are written
in a temporary folder with ``rosbags``' writers, one per format (ROS 1, ROS 2
sqlite3, ROS 2 MCAP); each figure is the best of ``--repeat`` runs in this process.

    python benchmarks/bench_rosbag.py [--scans 1000] [--beams 360] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository: its tests/support helpers

from localizer.core.scan import BeamDefaults
from localizer.io.rosbag import LASERSCAN, iter_scans, read_scan
from tests.support.bagwriter import KINDS, laserscan, static_tf, write_bag

T0 = 1_700_000_000_000_000_000


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=1000)
    ap.add_argument("--beams", type=int, default=360)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    inc = math.pi / args.beams
    scans = [
        (
            T0 + k * 25_000_000,
            laserscan(T0 + k * 25_000_000, rng.uniform(0.5, 20, args.beams), -math.pi / 2, inc),
        )
        for k in range(args.scans)
    ]
    tf = (
        "tf2_msgs/msg/TFMessage",
        [(T0 - 1, {"transforms": [static_tf("base_link", "laser", (0.2, 0, 0.3))]})],
    )
    defaults = BeamDefaults()
    print(
        f"| format | size (MB) | open + scan 0 (ms) | open + scan {args.scans // 2} (ms) "
        f"| open + nearest to a time (ms) | all {args.scans} scans (s) | per scan (ms) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as folder:
        for kind in KINDS:
            bag = write_bag(Path(folder), kind, kind, {"/scan": (LASERSCAN, scans), "/tf_static": tf})
            size = sum(p.stat().st_size for p in ([bag] if bag.is_file() else bag.iterdir())) / 1e6
            first = best(lambda bag=bag: read_scan(bag, defaults), args.repeat)
            middle = best(lambda bag=bag: read_scan(bag, defaults, index=args.scans // 2), args.repeat)
            near = best(lambda bag=bag: read_scan(bag, defaults, time=(T0 + 1e10) / 1e9), args.repeat)
            every = best(lambda bag=bag: sum(1 for _ in iter_scans(bag, defaults)), args.repeat)
            print(
                f"| {kind} | {size:.1f} | {first * 1e3:.1f} | {middle * 1e3:.1f} | {near * 1e3:.1f} "
                f"| {every:.2f} | {every / args.scans * 1e3:.2f} |"
            )


if __name__ == "__main__":
    main()
