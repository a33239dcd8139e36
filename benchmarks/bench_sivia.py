"""Benchmark of `localize sivia` on the shipped examples.

Prints, per example: solver time, whole-command time (a real subprocess,
Python start-up included), boxes processed, inside/boundary counts, outer and
inside volumes, hypotheses, whether the true pose is covered; and, in the same
process, the same problem solved by reference configurations (with the cell
grid, which is off by default on maps this small; no contraction at all; no
inherited decisions; no inside test; and a plain outer-only SIVIA with none of
these), with time ratios. Then a table of solver time against the number of
facets and beams.

Run:  python benchmarks/bench_sivia.py [--quick] [--reference-limit 60]
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from localizer.core.bounds import Domain, RangeErrorModel
from localizer.core.scan import BeamDefaults
from localizer.io.load import load_map, load_scan
from localizer.io.mapfile import map_from_dict
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import localize_ranges
from localizer.ranges.solver import full_domain, sivia
from localizer.simulate.ranges import simulate_scan, sonar_ring

ROOT = Path(__file__).resolve().parents[1]

# name, map, scan, domain (x0, x1, y0, y1), outliers, true pose (x, y, theta)
EXAMPLES = [
    ("two-corridors", "two-corridors", (-0.5, 4.5, -0.5, 3.0), 0, (1.0, 1.2, math.radians(20))),
    ("two-corridors-equal", "two-corridors-equal", (-0.5, 4.5, -0.5, 3.0), 0, (1.0, 1.2, math.radians(20))),
    ("hall (n_o=16)", "hall", (-0.5, 5.0, -0.5, 6.0), 16, (1.8, 2.1, math.radians(30))),
    ("office (n_o=2)", "office", (0.0, 10.0, 0.0, 8.0), 2, (5.2, 6.1, math.radians(100))),
]

REFERENCES = [
    ("full", {}),
    ("with cell grid", {"cells": True}),
    ("no contraction", {"contract": False}),
    ("no inheritance", {"inherit": False}),
    ("no inside test", {"inside_test": False}),
    ("plain outer-only", {"contract": False, "inherit": False, "inside_test": False}),
]


def _command_time(map_file: Path, scan_file: Path, domain: tuple, outliers: int) -> float:
    exe = shutil.which("localize") or str(Path(sys.executable).with_name("localize"))
    dom = f"{domain[0]}:{domain[1]},{domain[2]}:{domain[3]}"
    t0 = time.perf_counter()
    subprocess.run(
        [exe, "-q", "sivia", str(map_file), str(scan_file), f"--domain={dom}", "--outliers", str(outliers)],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - t0


def examples_table(quick: bool, reference_limit: float) -> None:
    print("## Examples (solver time is the median of 3 runs for the full configuration)")
    print(
        f"{'example':22} {'config':17} {'solver s':>9} {'ratio':>6} {'boxes':>9} {'inside':>7} "
        f"{'boundary':>9} {'outer vol':>10} {'inside vol':>10} {'hyp':>4} {'truth':>5} {'stop':>9}"
    )
    for name, stem, dom, n_o, truth in EXAMPLES:
        m = load_map(ROOT / "maps" / f"{stem}.yaml")
        scan = load_scan(str(ROOT / "datasets" / f"{stem}.csv"), BeamDefaults())
        domain = Domain((dom[0], dom[1]), (dom[2], dom[3]))
        base_time = None
        for label, kw in REFERENCES:
            if quick and label != "full":
                continue
            opts = SiviaOptions(outliers=n_o, time_limit=None if label == "full" else reference_limit, **kw)
            runs = 3 if label == "full" else 1
            times = []
            for _ in range(runs):
                res = localize_ranges(m, scan, domain, opts)
                times.append(res.paving.stats.time_s)
            pav = res.paving
            t = float(np.median(times))
            base_time = base_time or t
            covered = bool(pav.contains(np.array([truth]))[0])
            print(
                f"{name:22} {label:17} {t:9.3f} {t / base_time:6.1f} {pav.stats.boxes_processed:9d} "
                f"{int(pav.inside.sum()):7d} {int((~pav.inside).sum()):9d} {pav.outer_volume:10.3g} "
                f"{pav.inside_volume:10.3g} {len(res.hypotheses):4d} {'yes' if covered else 'NO':>5} "
                f"{pav.stats.stop_reason:>9}"
            )
        cmd = _command_time(ROOT / "maps" / f"{stem}.yaml", ROOT / "datasets" / f"{stem}.csv", dom, n_o)
        print(f"{name:22} {'whole command':17} {cmd:9.3f}")
    print()


def _office_variant(extra_pillars: int):
    """The office map with extra square pillars (4 facets each) in the open areas."""
    import yaml

    doc = yaml.safe_load((ROOT / "maps" / "office.yaml").read_text())
    holes = doc["free_space"][0]["holes"]
    spots = [
        (1.0, 1.0),
        (5.5, 1.2),
        (8.5, 1.2),
        (1.2, 3.8),
        (6.2, 4.3),
        (9.2, 3.8),
        (1.5, 6.8),
        (8.5, 6.8),
        (2.4, 1.8),
        (6.0, 2.0),
        (8.0, 2.0),
        (2.5, 3.4),
        (3.6, 4.4),
        (9.4, 4.4),
        (4.5, 6.0),
        (9.0, 6.0),
        (0.6, 4.4),
        (2.2, 4.2),
        (6.4, 3.0),
        (9.5, 3.1),
    ]
    for x, y in spots[:extra_pillars]:
        s = 0.12
        holes.append([[x - s, y - s], [x + s, y - s], [x + s, y + s], [x - s, y + s]])
    return map_from_dict(doc)


def scaling_table() -> None:
    print("## Solver time against facets and beams (office map plus pillars, n_o = 2, full turn)")
    pose = (5.2, 6.1, math.radians(100))
    beams_list = [8, 16, 24, 48]
    print(f"{'facets':>7} " + " ".join(f"{f'{b} beams':>16}" for b in beams_list) + "   (seconds, boxes)")
    for pillars in (0, 5, 10, 20):
        m = _office_variant(pillars)
        cells = []
        for n_beams in beams_list:
            layout = sonar_ring(n_beams, radius=0.0)
            scan, _ = simulate_scan(
                m.facets, layout, pose, RangeErrorModel(0.0, 0.02), np.random.default_rng(5), outliers=2
            )
            t0 = time.perf_counter()
            pav = sivia(m.facets, scan, full_domain((0, 10, 0, 8)), SiviaOptions(outliers=2, time_limit=60))
            cells.append(f"{time.perf_counter() - t0:7.3f} {pav.stats.boxes_processed:8d}")
        print(f"{len(m.facets):7d} " + " ".join(f"{c:>16}" for c in cells))
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the full configuration, no scaling table")
    parser.add_argument(
        "--reference-limit", type=float, default=60.0, help="time limit of reference runs (s)"
    )
    args = parser.parse_args()
    examples_table(args.quick, args.reference_limit)
    if not args.quick:
        scaling_table()


if __name__ == "__main__":
    main()
