"""The compiled core against the numpy engine, in one process.

Per problem: solver time of the numpy engine, of the compiled one on one
thread and on two, their ratios, boxes processed, and whether the pavings
agree (the same boxes, or the same to 1e-14 relative: libm's last bits can
move a contracted bound by an ulp). Problems:

- the hall (``maps/hall.yaml``) with the scan of
  ``localize simulate maps/hall.yaml --pose 1.8,2.1,30deg --outliers 10 --seed 3``,
  localized with 16 outliers over ``-0.5:5,-0.5:6``; also the whole
  ``localize sivia`` command (a subprocess per engine, JSON to /dev/null);
- ACES scans from the Radish data (whole map, full turn, sector model,
  ``γ = 0.5°``, ``eps`` 0.1 m / 2°): fast bounds ``δ = 0.1 m + 1 %``, 30 %
  outliers, and tolerant ones ``0.2 m + 1 %``, 45 %, as in ``radish_global.py``.

Each configuration runs ``--repeat`` times and the fastest run counts (the
machine may be shared: say what else ran when quoting the figures).

Run:  python benchmarks/bench_kernel.py [--scans 3] [--tolerant-scans 3] [--repeat 1] [--time-limit 60]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from localizer.core.scan import BeamDefaults
from localizer.io.load import load_map, load_scan
from localizer.ranges import engine
from localizer.ranges.budget import plan
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import search_domain
from localizer.ranges.solver import full_domain, sivia

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from radish_global import DATA, laser_scan, load_scans  # noqa: E402

HALL = ["maps/hall.yaml", "--pose", "1.8,2.1,30deg", "--outliers", "10", "--seed", "3"]
HALL_SIVIA = ["--outliers", "16", "--domain=-0.5:5,-0.5:6"]


def _localize() -> list[str]:
    return [sys.executable, "-c", "from localize_cli.app import main; main()"]


def _hall_scan(folder: Path) -> Path:
    path = folder / "hall_scan.csv"
    text = subprocess.run([*_localize(), "simulate", *HALL], cwd=ROOT, capture_output=True, check=True).stdout
    path.write_bytes(text)
    return path


def _problems(n_fast: int, n_tolerant: int, time_limit: float, scan_path: Path) -> list[tuple]:
    hall = load_map(str(ROOT / "maps" / "hall.yaml"))
    scan = load_scan(str(scan_path), BeamDefaults())
    opts = SiviaOptions(outliers=16, time_limit=time_limit)
    out = [("hall (n_o=16)", hall.facets, scan, full_domain((-0.5, 5.0, -0.5, 6.0)), opts)]
    if not DATA.is_dir():
        print(f"radish data not found at {DATA}: ACES rows left out", file=sys.stderr)
        return out
    aces = load_map(str(DATA / "aces_segments.csv"))
    box = search_domain(aces, None)
    scans = load_scans("aces")
    for label, count, err_abs, frac in (("fast", n_fast, 0.1, 0.3), ("tolerant", n_tolerant, 0.2, 0.45)):
        for sid, ang, rng, _ in scans[:count]:
            s = laser_scan(ang, rng, math.radians(0.5), err_abs, 0.01, "aces")
            n_used = int(np.isfinite(s.ranges).sum())
            opts = SiviaOptions(
                outliers=min(int(frac * n_used), n_used - 1),
                eps=0.1,
                eps_theta=math.radians(2.0),
                time_limit=time_limit,
            )
            out.append((f"ACES {label} scan {sid}", aces.facets, s, box, opts))
    return out


def _time(facets, scan, domain, opts, repeat: int):
    """The fastest of ``repeat`` solves, each engine with the memory planner's batches for it."""
    solve = plan(facets, scan, domain, opts)
    best, paving = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        paving = sivia(facets[solve.facet_index], scan, domain, solve.options)
        best = min(best, time.perf_counter() - t0)
    return best, paving


def _same(a, b) -> str:
    """Whether two pavings agree, order aside."""
    ka, kb = np.lexsort(a.boxes.T[::-1]), np.lexsort(b.boxes.T[::-1])
    if a.boxes.shape != b.boxes.shape or not np.array_equal(a.inside[ka], b.inside[kb]):
        return "no"
    if np.array_equal(a.boxes[ka], b.boxes[kb]):
        return "identical"
    return "yes (1e-14)" if np.allclose(a.boxes[ka], b.boxes[kb], rtol=1e-14, atol=1e-14) else "no"


def _command(scan_path: Path, name: str, jobs: int | None, repeat: int) -> float:
    env = dict(os.environ, LOCALIZE_ENGINE=name)
    args = [*_localize(), "-q", "sivia", "maps/hall.yaml", str(scan_path), *HALL_SIVIA, "-o", os.devnull]
    if jobs is not None:
        args += ["--jobs", str(jobs)]
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, cwd=ROOT, env=env, check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scans", type=int, default=3, help="ACES scans with the fast bounds")
    p.add_argument("--tolerant-scans", type=int, default=3, help="ACES scans with the tolerant bounds")
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--time-limit", type=float, default=60.0, help="per run (s); a stopped run is flagged")
    p.add_argument("--no-command", action="store_true", help="leave out the whole hall command")
    a = p.parse_args()
    if not engine.available():
        print("localizer.ranges._kernel is not built: nothing to compare", file=sys.stderr)
        return
    print(f"threads available: {engine.resolve_jobs(None)}; load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        scan_path = _hall_scan(Path(tmp))
        print(
            "| problem | boxes | numpy (s) | compiled 1 thread (s) | compiled 2 threads (s) "
            "| numpy / compiled-1 | compiled-1 / compiled-2 | same paving | complete |"
        )
        print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for name, facets, scan, domain, opts in _problems(a.scans, a.tolerant_scans, a.time_limit, scan_path):
            t_np, p_np = _time(facets, scan, domain, replace(opts, engine="numpy"), a.repeat)
            t_1, p_1 = _time(facets, scan, domain, replace(opts, engine="compiled", jobs=1), a.repeat)
            t_2, p_2 = _time(facets, scan, domain, replace(opts, engine="compiled", jobs=2), a.repeat)
            complete = "/".join("yes" if q.complete else "no" for q in (p_np, p_1, p_2))
            print(
                f"| {name} | {p_1.stats.boxes_processed} | {t_np:.3f} | {t_1:.3f} | {t_2:.3f} "
                f"| {t_np / t_1:.2f} | {t_1 / t_2:.2f} | {_same(p_1, p_np)} | {complete} |",
                flush=True,
            )
        if not a.no_command:
            print()
            print("| hall, whole command | numpy (s) | compiled 1 thread (s) | compiled 2 threads (s) |")
            print("| --- | --- | --- | --- |")
            t_np = _command(scan_path, "numpy", None, a.repeat)
            t_1 = _command(scan_path, "compiled", 1, a.repeat)
            t_2 = _command(scan_path, "compiled", 2, a.repeat)
            print(f"| command | {t_np:.3f} | {t_1:.3f} | {t_2:.3f} |", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
