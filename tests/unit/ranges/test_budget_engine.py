"""The memory planner's bytes per open test follow the engine, and the compiled engine's figure holds.

The compiled engine evaluates a batch without numpy's per-test temporaries, so
the planner lets its batches hold more tests; the figure it uses must still
bound the measured peak: a fresh interpreter runs batches of about a million
tests (60 beams, almost all allowed to be wrong) and its peak resident memory
grows by less than the figure per test of the largest batch.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from localizer.core.scan import Scan
from localizer.ranges import engine
from localizer.ranges.budget import MEMORY_BUDGET, bytes_per_test, plan
from localizer.ranges.options import SiviaOptions
from localizer.ranges.solver import full_domain
from tests.support import paths
from tests.support.cli import run

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")

CHILD = """
import math, resource, sys
from dataclasses import replace
from localizer.core.scan import BeamDefaults
from localizer.io.load import load_map, load_scan
from localizer.ranges import compiled, solver
from localizer.ranges.budget import plan
from localizer.ranges.options import SiviaOptions
from localizer.ranges.pipeline import search_domain
m = load_map(sys.argv[1])
s = load_scan(sys.argv[2], BeamDefaults())
box = search_domain(m, None)
opts = SiviaOptions(
    outliers=55, eps=0.001, eps_theta=math.radians(0.01), max_boxes=40000, engine="compiled", jobs=1
)
sp = plan(m.facets, s, box, opts)
# Many boxes per batch, so that the tests per batch (the planned cap) bind, not the boxes or the
# frontier's share.
o = replace(sp.options, batch_boxes=65536, frontier_bytes=2**62)
seen = [0]
inner = compiled.evaluate_compiled
def counted(batch, *a, **k):
    seen[0] = max(seen[0], len(batch.triples))
    return inner(batch, *a, **k)
compiled.evaluate_compiled = counted
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
solver.sivia(m.facets[sp.facet_index], s, box, o)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(seen[0], peak - base, o.batch_triples)
"""


def test_compiled_batches_may_hold_more_tests_within_the_same_budget() -> None:
    facets = np.array([[0.0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]])
    n = 20_000
    k = np.arange(n)
    scan = Scan(np.full(n, 0.5), k * 1e-3, np.zeros((n, 2)), np.full(n, 0.01), np.full(n, 0.01))
    got = {
        name: plan(facets, scan, full_domain((0, 1, 0, 1)), SiviaOptions(engine=name)).options.batch_triples
        for name in ("numpy", "compiled")
    }
    assert bytes_per_test("compiled") < bytes_per_test("numpy")
    assert got["compiled"] > got["numpy"]
    for name, triples in got.items():
        assert triples * bytes_per_test(name) <= 0.5 * MEMORY_BUDGET


def test_the_compiled_figure_bounds_the_measured_peak(tmp_path: Path) -> None:
    office = str(paths.MAPS / "office.yaml")
    res = run(["simulate", office, "--pose", "3,2,0.5", "--sensors", "60", "--seed", "1"])
    assert res.exit_code == 0, res.stderr
    scan = tmp_path / "office60.csv"
    scan.write_text(res.stdout)
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, str(paths.MAPS / "office.yaml"), str(scan)],
        capture_output=True,
        text=True,
        cwd=paths.ROOT,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    largest, grown, cap = (int(v) for v in proc.stdout.split())
    assert largest > 500_000, "batches too small for the figure to matter"
    assert largest <= cap
    assert grown <= largest * bytes_per_test("compiled"), (grown, largest)
