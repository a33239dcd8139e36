"""Bounded resources: no input makes a run use more than a few GB, and a budget stop is still valid.

Peak memory is measured in a fresh interpreter (``resource.getrusage``) on
runs built to be expensive: many beams, most of them allowed to be wrong, a
precision no budget reaches. Inputs that would not fit (too many beams for one
box, a map too wide for the distance field, huge files and images) are refused
with one line before any large allocation.
"""

from __future__ import annotations

import gzip
import json
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from localize_cli.app import app
from typer.testing import CliRunner

import localizer.io.text
from localizer.core.limits import MAX_BEAMS
from localizer.core.scan import Scan
from localizer.ranges.budget import MEMORY_BUDGET, facets_in_reach, plan
from localizer.ranges.components import label_components, label_touching, touching_pairs
from localizer.ranges.options import SiviaOptions
from localizer.ranges.solver import full_domain

MAPS = Path(__file__).resolve().parents[1] / "maps"
GB = 2**30


def run(args: list[str], input: str | None = None):
    return CliRunner().invoke(app, args, input=input)


def peak_rss_of(args: list[str], cwd: Path) -> tuple[int, float, str, str]:
    """Exit status, peak resident memory (bytes), stdout and stderr of ``localize ARGS`` in a new process."""
    code = (
        "import resource, sys\n"
        "from localize_cli.app import main\n"
        f"sys.argv = ['localize', *{args!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    rc = e.code\n"
        "sys.stderr.write(f'\\nPEAK {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss} RC {rc}\\n')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=300)
    tail = proc.stderr.strip().splitlines()[-1].split()
    return int(tail[3]), int(tail[1]) * 1024, proc.stdout, proc.stderr


@pytest.fixture(scope="module")
def wide_scan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """60 beams of a robot in the office map (38 facets)."""
    p = tmp_path_factory.mktemp("res") / "office60.csv"
    res = run(["simulate", str(MAPS / "office.yaml"), "--pose", "3,2,0.5", "--sensors", "60", "--seed", "1"])
    assert res.exit_code == 0, res.stderr
    p.write_text(res.stdout)
    return p


def test_a_budget_stop_is_flagged_bounded_and_still_covers_the_truth(wide_scan: Path, tmp_path: Path) -> None:
    """Almost every reading may be wrong and eps is out of reach: nothing is pruned, boxes pile up."""
    rc, peak, out, err = peak_rss_of(
        [
            "-q",
            "sivia",
            str(MAPS / "office.yaml"),
            str(wide_scan),
            "--outliers",
            "55",
            "--eps",
            "0.001",
            "--eps-theta",
            "0.01deg",
            "--max-boxes",
            "15000",
            "--truth",
            "3,2,0.5",
            "--no-timings",
            "--boxes",
            str(tmp_path / "b.csv"),
        ],
        tmp_path,
    )
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["stats"]["complete"] is False and doc["stats"]["stop_reason"] == "max_boxes"
    assert doc["stats"]["boxes_processed"] <= 15000 * 1.05  # boxes already waiting may finish past it
    assert doc["truth"]["in_outer_approximation"] is True
    rows = (tmp_path / "b.csv").read_text().count("\n") - 1
    assert rows == doc["stats"]["inside_boxes"] + doc["stats"]["boundary_boxes"] > 4000
    assert peak < 1 * GB, peak


def test_the_default_budget_bounds_the_batches() -> None:
    """Whatever the number of beams, the batch sizes keep the solver's working set within budget."""
    opts = SiviaOptions()
    facets = np.array([[0.0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]])
    for n in (1, 24, 1080, 20_000, MAX_BEAMS):
        k = np.arange(n)
        scan = Scan(np.full(n, 0.5), k * 1e-3, np.zeros((n, 2)), np.full(n, 0.01), np.full(n, 0.01))
        try:
            got = plan(facets, scan, full_domain((0, 1, 0, 1)), opts).options
        except Exception as exc:  # too many beams even for one box: refused, not attempted
            assert n * len(facets) > 500_000, exc
            continue
        assert got.batch_boxes * n * 400 <= MEMORY_BUDGET or got.batch_boxes == 16
        assert got.batch_triples * 1800 <= MEMORY_BUDGET
        assert got.max_boxes == opts.max_boxes and got.eps == opts.eps  # nothing else changes


def test_too_many_beams_for_one_box_are_refused_at_once(tmp_path: Path) -> None:
    lines = ["range,angle_deg"] + [f"{1 + k % 7 / 10},{k * 360 / 90000}" for k in range(90000)]
    scan = tmp_path / "dense.csv"
    scan.write_text("\n".join(lines) + "\n")
    rc, peak, _, err = peak_rss_of(["sivia", str(MAPS / "office.yaml"), str(scan)], tmp_path)
    assert rc == 2
    last = [ln for ln in err.splitlines() if ln.strip()][-2]
    assert last.startswith(f"localize: error: {scan}: 90000 readings x 38 facets = 3420000 tests for one box")
    assert last.endswith("use fewer readings (subsample the scan)")
    assert peak < 1 * GB


def wide_map(tmp_path: Path, span: float) -> Path:
    facets = [[k * span / 40, 0, k * span / 40 + 1, 0] for k in range(40)] + [[span, span, span + 1, span]]
    p = tmp_path / "wide.yaml"
    p.write_text(json.dumps({"facets": facets}))  # JSON is YAML
    return p


def test_a_map_too_wide_for_the_distance_field_is_refused_or_cropped(tmp_path: Path) -> None:
    room = wide_map(tmp_path, 8000.0)
    scan = "range,angle_deg\n1,0\n2,90\n1.5,180\n"
    (tmp_path / "s.csv").write_text(scan)
    rc, peak, _, err = peak_rss_of(["sivia", str(room), str(tmp_path / "s.csv")], tmp_path)
    assert rc == 2 and "too wide for the solver's memory budget" in err and peak < 1 * GB
    # With a domain, only the facets a beam can reach from it are used: it runs, and small.
    rc, peak, out, err = peak_rss_of(
        ["-q", "sivia", str(room), str(tmp_path / "s.csv"), "--domain", "0:30,-3:3", "--max-boxes", "2000"],
        tmp_path,
    )
    assert rc in (0, 1), err
    assert json.loads(out)["inputs"]["facets"] == 41  # the map itself is reported whole
    assert peak < 1 * GB


def test_facets_in_reach_keep_every_facet_a_beam_can_see() -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform(-50, 50, (500, 2))
    facets = np.concatenate([a, a + rng.normal(0, 2, (500, 2))], axis=1)
    domain = np.array([-5.0, 5.0, -3.0, 4.0, 0.0, 6.3])
    kept = set(facets_in_reach(facets, domain, 10.0).tolist())
    # Any facet with a point within 10 m of the domain box must be kept.
    t = np.linspace(0, 1, 201)[:, None, None]
    pts = facets[None, :, :2] + t * (facets[None, :, 2:] - facets[None, :, :2])
    dx = np.maximum(np.maximum(domain[0] - pts[..., 0], pts[..., 0] - domain[1]), 0)
    dy = np.maximum(np.maximum(domain[2] - pts[..., 1], pts[..., 1] - domain[3]), 0)
    near = np.flatnonzero((np.hypot(dx, dy) <= 10.0).any(axis=0))
    assert set(near.tolist()) <= kept
    assert len(kept) < len(facets)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32), k=st.integers(0, 300), periodic=st.booleans())
def test_labelling_by_chunks_equals_labelling_all_pairs(seed: int, k: int, periodic: bool) -> None:
    rng = np.random.default_rng(seed)
    lo = rng.integers(0, 12, (k, 3)) * np.array([0.25, 0.25, 0.6])
    hi = lo + rng.integers(1, 3, (k, 3)) * np.array([0.25, 0.25, 0.6])
    boxes = np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1], lo[:, 2], hi[:, 2]], axis=1)
    expected = label_components(k, *touching_pairs(boxes, periodic))
    assert np.array_equal(label_touching(boxes, periodic), expected)


# --- inputs too large to read ---------------------------------------------------------------------


def test_an_input_over_the_size_limit_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(localizer.io.text, "MAX_INPUT_BYTES", 1000)
    big = tmp_path / "big.csv"
    big.write_text("range,angle_deg\n" + "1,0\n" * 400)
    res = run(["sivia", str(MAPS / "hall.yaml"), str(big)])
    assert res.exit_code == 2
    assert res.stderr == f"localize: error: {big}: larger than 0 MiB: too large an input\n"


def test_a_gzip_bomb_is_refused_without_inflating_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(localizer.io.text, "MAX_INPUT_BYTES", 2**20)
    bomb = tmp_path / "log.gz"
    bomb.write_bytes(gzip.compress(b"0" * (64 * 2**20), compresslevel=9))
    assert bomb.stat().st_size < 2**20 // 4
    res = run(["sivia", str(MAPS / "hall.yaml"), str(bomb)])
    assert res.exit_code == 2
    assert res.stderr.startswith(f"localize: error: {bomb}: larger than 1 MiB")


def test_a_huge_png_is_refused_from_its_header(tmp_path: Path) -> None:
    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return len(data).to_bytes(4, "big") + body + zlib.crc32(body).to_bytes(4, "big")

    header = (60000).to_bytes(4, "big") * 2 + bytes([8, 0, 0, 0, 0])
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b"")
    (tmp_path / "grid.png").write_bytes(png)
    (tmp_path / "grid.yaml").write_text(
        "image: grid.png\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    res = run(["map", "show", str(tmp_path / "grid.yaml")])
    assert res.exit_code == 2
    assert res.stderr == f"localize: error: {tmp_path / 'grid.png'}: unusable image size 60000x60000\n"
