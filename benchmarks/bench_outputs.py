"""What comes after the solver, against its plain reference, in one process.

On one paving (the shipped hall example: ``localize sivia maps/hall.yaml
datasets/hall.csv --outliers 16 --domain=-0.5:5,-0.5:6``, 752,047 boxes), the
time of each step after the solver, done the way ``localize`` does it and
the plain way it is checked against, and whether the two give the same
output:

- the hypotheses: small components summarised a size at a time, against one
  component at a time (``extent.SMALL_COMPONENT = 0``);
- the paving as CSV and as JSON: the compiled float formatter, against
  ``repr`` per number (the path without the extension);
- the summary's JSON text: ``jsontext.to_json``, against the standard
  library's ``json.dumps(indent=2)``.

Each step runs ``--repeat`` times and the fastest run counts (the machine may
be shared: say what else ran when quoting the figures).

Run:  python benchmarks/bench_outputs.py [--repeat 3] [--jobs N]
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from localizer.core.bounds import Domain
from localizer.core.scan import BeamDefaults
from localizer.io import floattext
from localizer.io.jsontext import clean_json, to_json
from localizer.io.load import load_map, load_scan
from localizer.ranges import extent, hypotheses
from localizer.ranges.engine import resolve_jobs
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import localize_ranges
from localizer.ranges.report import boxes_csv, boxes_json, summary

ROOT = Path(__file__).resolve().parents[1]


def fastest(f: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def plain(module: Any, name: str, value: Any) -> Callable[[Callable[[], Any]], Callable[[], Any]]:
    """Run a step with ``module.name`` set to ``value`` (the plain reference)."""

    def wrap(f: Callable[[], Any]) -> Callable[[], Any]:
        def run() -> Any:
            old = getattr(module, name)
            setattr(module, name, value)
            try:
                return f()
            finally:
                setattr(module, name, old)

        return run

    return wrap


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args()
    hall = load_map(str(ROOT / "maps/hall.yaml"))
    scan = load_scan(str(ROOT / "datasets/hall.csv"), BeamDefaults())
    opts = SiviaOptions(outliers=16, jobs=args.jobs)
    result = localize_ranges(hall, scan, Domain((-0.5, 5.0), (-0.5, 6.0), None), opts)
    paving = result.paving
    print(f"hall: {len(paving.boxes)} boxes, {len(result.hypotheses)} hypotheses\n")

    def hyps() -> Any:
        found, _ = hypotheses.find_hypotheses(paving, hall.facets, scan, 16, jobs=resolve_jobs(opts.jobs))
        return [{k: np.asarray(v).tolist() for k, v in vars(h).items()} for h in found]

    def one_at_a_time(f: Callable[[], Any]) -> Callable[[], Any]:
        return plain(extent, "SMALL_COMPONENT", 0)(plain(hypotheses, "SMALL_COMPONENT", 0)(f))

    doc = summary(result, hall, scan, {"map": "hall", "scan": "hall.csv"}, timings=False)
    no_extension = plain(floattext, "_compiled", lambda: None)
    steps = [
        ("hypotheses (with components)", hyps, one_at_a_time(hyps)),
        ("paving CSV", lambda: boxes_csv(result), no_extension(lambda: boxes_csv(result))),
        ("paving JSON", lambda: boxes_json(result), no_extension(lambda: boxes_json(result))),
        ("summary JSON", lambda: to_json(doc), lambda: json.dumps(clean_json(doc), indent=2) + "\n"),
    ]
    print("| step | localize (s) | plain (s) | plain / localize | same output |")
    print("| --- | --- | --- | --- | --- |")
    for name, fast, ref in steps:
        t_fast, out_fast = fastest(fast, args.repeat)
        t_ref, out_ref = fastest(ref, args.repeat)
        if name == "summary JSON":  # another layout of the same document
            same = "same content" if json.loads(out_fast) == json.loads(out_ref) else "DIFFERENT"
        else:
            same = "identical" if _same(out_fast, out_ref) else "DIFFERENT"
        print(f"| {name} | {t_fast:.3f} | {t_ref:.3f} | {t_ref / t_fast:.1f} | {same} |")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, str):
        return a == b
    return repr(a) == repr(b)  # numbers to the last bit, arrays as lists


if __name__ == "__main__":
    main()
