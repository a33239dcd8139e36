"""The compiled kernel against the numpy engine, the reference.

1. Per triple, on random problems: the same ``never`` and ``always`` decisions
   and the same contracted enclosures as the numpy primitives (a difference
   would have to be strictly tighter and sound; none is expected, since the
   kernel repeats the numpy operations one for one).
2. The primitives on adversarial inputs: huge coordinates, ulp-thin boxes,
   angles near ±π and multiples of π/2; the trigonometric enclosures also
   against mpmath.
3. Whole runs: the same paving for both engines, whatever the number of
   threads; the engine option and the environment variable.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import mpmath
import numpy as np
import pytest

from localizer.core.bounds import RangeErrorModel
from localizer.errors import InputError
from localizer.geometry import interval as iv
from localizer.geometry.distfield import DistanceField, FacetGrid, point_segment_distance
from localizer.geometry.interval import Interval
from localizer.ranges import cellgrid, compiled, engine
from localizer.ranges.batch import Triples, beam_table
from localizer.ranges.options import SiviaOptions
from localizer.ranges.sector import (
    BeamTable,
    FacetTable,
    always,
    contract_theta,
    contract_xy,
    never_radius,
    ray_directions,
    triple_frame,
    witness_points,
)
from localizer.ranges.solver import sivia
from localizer.simulate.ranges import simulate_scan, sonar_ring
from tests.support.randmaps import random_pose, random_room

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")
KERNEL = engine.KERNEL
ECHO, BLOCK = 0, 1
FRAME_FIELDS = ("u", "v", "psi", "sin_psi", "cos_psi", "theta", "tx", "ty")


def _random_case(seed: int, model: str = "cone"):
    """A random map and scan (cone model: both kinds of triple), with the solver's tables."""
    rng = np.random.default_rng(seed)
    offset = float(rng.choice([0.0, 1000.0, -25000.0, 3e6]))
    pose = None
    while pose is None:
        m, free = random_room(rng, offset)
        pose = random_pose(rng, free)
    layout = sonar_ring(
        int(rng.integers(4, 12)), float(rng.choice([0.0, 0.2])), math.radians(rng.uniform(2, 40))
    )
    scan, _ = simulate_scan(
        m.facets, layout, pose, RangeErrorModel(0.01, 0.02), rng, max_range=5.0, model=model
    )
    bt = beam_table(scan, model, 5.0)
    return rng, m.facets, pose, bt, FacetTable.from_facets(m.facets)


def _boxes(rng: np.random.Generator, pose: tuple[float, float, float], count: int) -> np.ndarray:
    """Boxes around the pose: wide, narrow, ulp-thin, and headings near ±π and multiples of π/2."""
    x, y, t = pose
    out = []
    for q in range(count):
        kind = q % 4
        if kind == 0:
            h, w = rng.uniform(0.05, 1.5), rng.uniform(0.05, 3.5)
        elif kind == 1:
            h, w = rng.uniform(0.001, 0.05), rng.uniform(0.001, 0.05)
        elif kind == 2:
            h, w = 0.0, 0.0  # ulp-thin below
        else:
            h, w = rng.uniform(0.01, 0.3), rng.uniform(0.001, 0.02)
        cx, cy = x + rng.normal(scale=0.2), y + rng.normal(scale=0.2)
        tc = float(rng.choice([t, math.pi, -math.pi, math.pi / 2, 3 * math.pi / 2, 0.0, 2 * math.pi]))
        tc += float(rng.choice([0.0, 1e-15, -1e-12, rng.normal(scale=0.1)]))
        box = [cx - h, cx + h, cy - h, cy + h, tc - w, tc + w]
        if kind == 2:
            box = [cx, np.nextafter(cx, np.inf), cy, np.nextafter(cy, np.inf), tc, np.nextafter(tc, np.inf)]
        out.append(box)
    return np.array(out)


def _all_triples(n_boxes: int, bt, m: int):
    kinds = [(i, ECHO) for i in np.flatnonzero(bt.needs_echo)] + [
        (i, BLOCK) for i in np.flatnonzero(bt.free_hi > 0)
    ]
    b, i, j, k = [], [], [], []
    for box in range(n_boxes):
        for beam, kind in kinds:
            b += [box] * m
            i += [beam] * m
            j += list(range(m))
            k += [kind] * m
    return (
        np.array(b, dtype=np.int64),
        np.array(i, dtype=np.int64),
        np.array(j, dtype=np.int64),
        np.array(k, dtype=np.int8),
    )


def _numpy_reference(boxes, bt, table, b, i, j, k):
    """The numpy engine's steps of ``_evaluate`` for every triple (no selection by box)."""
    beams = bt.table
    frame = triple_frame(boxes, beams, table, b, i, j)
    two = k == BLOCK
    rho = Interval(np.where(two, 0.0, beams.rho_lo[i]), np.where(two, bt.free_hi[i], beams.rho_hi[i]))
    out, rho_c = never_radius(frame, rho, table.length[j], two_sided=two)
    provable = (boxes[b, 5] - boxes[b, 4]) < 2 * beams.gamma[i]
    prho = Interval(np.where(two, 2e-9, rho.lo), rho.hi)
    wit = witness_points(boxes, beams, table, b, i, j, prho)
    proven = always(frame, beams, table, i, j, prho, wit, two_sided=two) & provable & ~out
    rays = ray_directions(frame, table, j, rho_c)
    ct = contract_theta(frame, beams, table, i, j, rho_c, rays=rays)
    ok = rays.lo <= rays.hi
    narrowed = Interval(np.where(ok, rays.lo, frame.psi.lo), np.where(ok, rays.hi, frame.psi.hi))
    cos_r, sin_r = iv.cos_sin(narrowed)
    sub = dataclasses.replace(frame, psi=narrowed, sin_psi=sin_r, cos_psi=cos_r)
    cx, cy = contract_xy(sub, beams, table, i, j, rho_c)
    enc = np.stack([cx.lo, cx.hi, cy.lo, cy.hi, ct.lo, ct.hi], axis=1)
    return frame, out, rho_c, rays, proven, enc


def _assert_kernel_is_numpy(boxes, bt, table, n_facets) -> np.ndarray:
    """Every triple of ``boxes`` through the kernel and through the numpy engine's steps: the
    same frames, decisions, radii, rays and enclosures, bit for bit. Returns the numpy proofs."""
    b, i, j, k = _all_triples(len(boxes), bt, n_facets)
    tables = compiled.Tables.pack(bt.table, bt.free_hi, table)
    out_c, proven_c, enc_c, detail = compiled.triple_tests(
        boxes, Triples(b, i, j, k), tables, jobs=2, detail=True
    )
    with np.errstate(all="ignore"):  # boxes with infinities or NaN make NaNs in numpy too
        frame, out_n, rho_c, rays, proven_n, enc_n = _numpy_reference(boxes, bt, table, b, i, j, k)
    for f, name in enumerate(FRAME_FIELDS):
        got = getattr(frame, name)
        np.testing.assert_array_equal(detail[:, 2 * f], got.lo, err_msg=f"{name}.lo")
        np.testing.assert_array_equal(detail[:, 2 * f + 1], got.hi, err_msg=f"{name}.hi")
    np.testing.assert_array_equal(out_c, out_n)
    np.testing.assert_array_equal(detail[:, 16], rho_c.lo)
    np.testing.assert_array_equal(detail[:, 17], rho_c.hi)
    np.testing.assert_array_equal(proven_c, proven_n)
    echo = ~out_n & (k == ECHO)
    # The kernel calls numpy's own arccos, arcsin, arctan and arctan2 loops: the bounds are
    # the numpy engine's bit for bit (libm's differ from them in the last bit now and then).
    np.testing.assert_array_equal(detail[echo, 18:20], np.stack([rays.lo, rays.hi], axis=1)[echo])
    np.testing.assert_array_equal(enc_c[echo], enc_n[echo])
    # Elsewhere the kernel leaves the enclosures empty (never used).
    assert np.all(enc_c[~echo, 0::2] == np.inf)
    return proven_n


@pytest.mark.parametrize("seed", range(12))
def test_triples_decide_as_the_numpy_engine(seed: int) -> None:
    rng, facets, pose, bt, table = _random_case(seed)
    proven = _assert_kernel_is_numpy(_boxes(rng, pose, 24), bt, table, len(facets))
    assert proven.any() or seed % 3, "no triple proven: the comparison would be vacuous"


@pytest.mark.parametrize("seed", range(8))
def test_always_decides_as_the_numpy_engine_near_the_truth(seed: int) -> None:
    """Where ``always`` succeeds: small boxes about the true pose, narrow in heading. The kernel skips
    the witnesses of a triple when no point of its facet can pass their first two checks; the
    triples it proves are still exactly the numpy engine's, near the edge of those checks too."""
    rng, facets, pose, bt, table = _random_case(seed)
    x, y, t = pose
    count = 120
    h = rng.uniform(1e-4, 0.03, size=count)
    w = rng.uniform(1e-4, 0.05, size=count)
    cx, cy = x + rng.normal(scale=0.02, size=count), y + rng.normal(scale=0.02, size=count)
    tc = t + rng.normal(scale=0.03, size=count)
    boxes = np.stack([cx - h, cx + h, cy - h, cy + h, tc - w, tc + w], axis=1)
    b, i, j, k = _all_triples(len(boxes), bt, len(facets))
    tables = compiled.Tables.pack(bt.table, bt.free_hi, table)
    _, proven_c, _, _ = compiled.triple_tests(boxes, Triples(b, i, j, k), tables, jobs=1, detail=True)
    *_, proven_n, _ = _numpy_reference(boxes, bt, table, b, i, j, k)
    np.testing.assert_array_equal(proven_c, proven_n)
    assert proven_n.sum() >= 10, "few triples proven: the comparison would be weak"


def _trig_cases() -> np.ndarray:
    rng = np.random.default_rng(5)
    centres = [
        0.0,
        math.pi,
        -math.pi,
        math.pi / 2,
        -math.pi / 2,
        3 * math.pi / 2,
        2 * math.pi,
        1e6,
        -3e7,
        1e15,
    ]
    lo, hi = [], []
    for c in centres:
        for w in (0.0, 1e-300, 1e-16, 1e-12, 1e-6, 0.3, 3.0, 6.3, 1e3):
            for shift in (0.0, 1e-15, -1e-15, float(rng.normal(scale=1e-3))):
                a = c + shift
                lo.append(a)
                hi.append(np.nextafter(a, np.inf) if w == 1e-300 else a + w)
    return np.array(lo), np.array(hi)


def test_cos_sin_matches_numpy_and_encloses_the_exact_values() -> None:
    lo, hi = _trig_cases()
    got = KERNEL.cos_sin(lo, hi)
    c, s = iv.cos_sin(Interval(lo, hi))
    np.testing.assert_array_equal(got[:, 0], c.lo)
    np.testing.assert_array_equal(got[:, 1], c.hi)
    np.testing.assert_array_equal(got[:, 2], s.lo)
    np.testing.assert_array_equal(got[:, 3], s.hi)
    mpmath.mp.prec = 200
    for q in range(len(lo)):
        for x in np.linspace(lo[q], hi[q], 5):
            if hi[q] - lo[q] > 1e4:
                continue
            cx, sx = mpmath.cos(mpmath.mpf(float(x))), mpmath.sin(mpmath.mpf(float(x)))
            assert got[q, 0] <= cx <= got[q, 1], (lo[q], hi[q], x)
            assert got[q, 2] <= sx <= got[q, 3], (lo[q], hi[q], x)


def test_cells_distances_hulls_and_counts_match_numpy() -> None:
    rng = np.random.default_rng(3)
    boxes = _boxes(rng, (1.0, 2.0, 0.5), 40)
    b = rng.integers(0, len(boxes), 3000)
    lo = boxes[b][:, 0::2] + rng.uniform(-0.3, 1.0, (3000, 3)) * (boxes[b][:, 1::2] - boxes[b][:, 0::2])
    hi = lo + rng.uniform(-0.1, 1.0, (3000, 3)) * (boxes[b][:, 1::2] - boxes[b][:, 0::2])
    hi[::17] = np.nextafter(lo[::17], -np.inf)  # empty enclosures
    enc = np.empty((3000, 6))
    enc[:, 0::2], enc[:, 1::2] = lo, hi
    encl = tuple(Interval(enc[:, 2 * d], enc[:, 2 * d + 1]) for d in range(3))
    masks = KERNEL.triple_cells(boxes, b, enc)
    np.testing.assert_array_equal(masks, cellgrid.triple_cells(boxes, b, encl))
    # Per (box, beam) hulls and the cell count.
    n = 7
    i = rng.integers(0, n, 3000)
    los, his = KERNEL.pair_hulls(len(boxes), n, b, i, enc)
    for d in range(3):
        ref_lo = np.full((len(boxes), n), np.inf)
        ref_hi = np.full((len(boxes), n), -np.inf)
        np.minimum.at(ref_lo, (b, i), enc[:, 2 * d])
        np.maximum.at(ref_hi, (b, i), enc[:, 2 * d + 1])
        np.testing.assert_array_equal(los[d], ref_lo)
        np.testing.assert_array_equal(his[d], ref_hi)
    for share in (0.2, 0.6):
        full = rng.uniform(size=(len(boxes), n)) < share
        for q in (1, 3, 5, n):
            np.testing.assert_array_equal(
                KERNEL.surviving_cells(len(boxes), n, b, i, masks, full, q),
                cellgrid.surviving_cells(len(boxes), n, b, i, masks, full, q),
            )
    # Few triples, most beams of a box with none (only those with triples are counted).
    few = rng.choice(3000, 60, replace=False)
    full = rng.uniform(size=(len(boxes), n)) < 0.3
    for q in (1, 2, 4, n):
        np.testing.assert_array_equal(
            KERNEL.surviving_cells(len(boxes), n, b[few], i[few], masks[few], full, q),
            cellgrid.surviving_cells(len(boxes), n, b[few], i[few], masks[few], full, q),
        )
    # Facet distances and the facet grid.
    facets = np.concatenate([rng.uniform(-5, 5, (60, 4)), [[1.0, 1.0, 1.0, 1.0]]]) + 1e5 * (
        rng.uniform() < 0.5
    )
    cx, cy = facets[:, 0] + rng.normal(size=61), facets[:, 1] + rng.normal(size=61)
    r = rng.uniform(0, 1.5, 61)
    pos = rng.integers(-1, 61, 4000)
    j = rng.integers(0, 61, 4000)
    keep = KERNEL.disc_keep(pos, cx, cy, r, facets, j)
    ok = pos >= 0
    d = point_segment_distance(cx[pos[ok]], cy[pos[ok]], facets[j[ok]])
    np.testing.assert_array_equal(keep[ok], d <= r[pos[ok]] * (1 + 1e-12) + 1e-9)
    assert not keep[~ok].any()
    grid = FacetGrid.build(facets, 1.5)
    q_c, f_c = KERNEL.grid_near(
        cx,
        cy,
        r,
        grid.x0,
        grid.y0,
        grid.cell,
        grid.nx,
        grid.ny,
        grid.start.astype(np.int64),
        grid.items.astype(np.int64),
        facets,
    )
    q_n, f_n = grid.near(cx, cy, r)
    np.testing.assert_array_equal(q_c, q_n)
    np.testing.assert_array_equal(f_c, f_n)


@pytest.mark.parametrize("seed", range(6))
def test_distance_field_is_the_numpy_one(seed: int) -> None:
    """The kernel's nearest-facet distances build the numpy field bit for bit: short and long
    facets, degenerate ones, near the origin and far from it, fine and coarse grids."""
    rng = np.random.default_rng(seed)
    short = rng.uniform(-5, 5, (80, 2))
    facets = np.concatenate(
        [
            np.hstack([short, short + rng.normal(scale=0.3, size=(80, 2))]),
            rng.uniform(-6, 6, (5, 4)),  # long ones, over many cells
            [[1.0, 1.0, 1.0, 1.0]],
        ]
    ) + (1e5 if seed % 2 else 0.0)
    step = float(rng.choice([0.05, 0.1, 0.3]))
    grid = FacetGrid.build(facets, float(rng.choice([0.5, 1.0, 3.0])))
    ref = DistanceField.build(grid, step)
    got = DistanceField.build(grid, step, compiled.nearest_facet)
    assert (ref.x0, ref.y0, ref.step) == (got.x0, got.y0, got.step)
    np.testing.assert_array_equal(got.dist, ref.dist)
    assert (ref.dist < grid.cell * 0.5).any() and (ref.dist >= grid.cell * (1 - 1e-9) - 1e-8).any()


def test_kernel_rejects_indices_out_of_range() -> None:
    _, facets, _, bt, table = _random_case(1)
    tables = compiled.Tables.pack(bt.table, bt.free_hi, table)
    boxes = np.array([[0.0, 1.0, 0.0, 1.0, 0.0, 1.0]])
    one = np.zeros(1, dtype=np.int64)
    with pytest.raises(IndexError):
        compiled.triple_tests(boxes, Triples(one, one, one + len(facets), one.astype(np.int8)), tables)
    with pytest.raises(IndexError):
        compiled.triple_tests(boxes, Triples(one + 1, one, one, one.astype(np.int8)), tables)


def _run(seed: int, **kw):
    rng, facets, pose, _, _ = _random_case(seed, model="sector")
    layout = sonar_ring(10, 0.15, math.radians(25))
    scan, _ = simulate_scan(facets, layout, pose, RangeErrorModel(0.01, 0.02), rng, outliers=1)
    x, y, _ = pose
    domain = np.array([x - 0.6, x + 0.6, y - 0.6, y + 0.6, 0.0, float(np.nextafter(2 * np.pi, 7))])
    opts = SiviaOptions(eps=0.03, eps_theta=math.radians(2), outliers=1, **kw)
    return pose, sivia(facets, scan, domain, opts)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(
    "bounds", [{}, {"cells": True}, {"distance_field": True, "lazy": True, "enum_radius": 0.6}]
)
def test_whole_runs_give_the_numpy_paving_whatever_the_threads(seed: int, bounds: dict) -> None:
    pose, ref = _run(seed, engine="numpy", **bounds)
    assert ref.contains(np.array([pose]))[0]
    _, one = _run(seed, engine="compiled", jobs=1, **bounds)
    # The numpy engine's paving, bit for bit (in another order: the compiled core's solver takes
    # several batches at a time).
    assert one.stats.boxes_processed == ref.stats.boxes_processed
    k_one, k_ref = np.lexsort(one.boxes.T[::-1]), np.lexsort(ref.boxes.T[::-1])
    np.testing.assert_array_equal(one.inside[k_one], ref.inside[k_ref])
    np.testing.assert_array_equal(one.boxes[k_one], ref.boxes[k_ref])
    # Byte for byte the same whatever the number of threads.
    for jobs in (2, 3):
        _, got = _run(seed, engine="compiled", jobs=jobs, **bounds)
        np.testing.assert_array_equal(got.boxes, one.boxes)
        np.testing.assert_array_equal(got.inside, one.inside)


def test_engine_option_and_environment(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.delenv(engine.ENV_VAR, raising=False)
    assert engine.resolve_engine("auto") == "compiled"
    assert engine.resolve_engine("numpy") == "numpy"
    monkeypatch.setenv(engine.ENV_VAR, "numpy")
    assert engine.resolve_engine("auto") == "numpy"
    assert engine.resolve_engine("compiled") == "compiled"  # an explicit option wins
    monkeypatch.setenv(engine.ENV_VAR, "fortran")
    with pytest.raises(InputError, match="fortran"):
        engine.resolve_engine("auto")
    with pytest.raises(InputError, match="gpu"):
        engine.resolve_engine("gpu")
    with pytest.raises(InputError, match="jobs"):
        _run(0, engine="compiled", jobs=0)
    # Without the extension: "auto" falls back with one warning per process, "compiled" is refused.
    monkeypatch.delenv(engine.ENV_VAR)
    monkeypatch.setattr(engine, "KERNEL", None)
    monkeypatch.setattr(engine, "_warned", False)
    with caplog.at_level(logging.WARNING):
        assert engine.resolve_engine("auto") == "numpy"
        assert engine.resolve_engine("auto") == "numpy"
    assert len([r for r in caplog.records if "numpy engine" in r.getMessage()]) == 1
    with pytest.raises(InputError, match="not built"):
        engine.resolve_engine("compiled")


def test_tables_are_packed_in_the_kernel_layout() -> None:
    beams = BeamTable.from_arrays(
        np.array([[0.1, 0.0]]), np.array([0.5]), np.array([0.1]), np.array([1.0]), np.array([1.2])
    )
    facets = FacetTable.from_facets(np.array([[0.0, 0.0, 2.0, 0.0]]))
    t = compiled.Tables.pack(beams, np.array([0.9]), facets)
    assert t.beams.shape == (1, 7) and t.facets.shape == (1, 12)
    assert t.beams[0, 6] == 0.9 and t.facets[0, 4] == 2.0 and t.beams.flags.c_contiguous


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("count", [400, 40], ids=["dense", "sparse"])
def test_q_relaxed_contraction_matches_numpy(seed: int, count: int) -> None:
    # Sparse: most beams of a box have no triple (the kernel ranks only those that have), and the
    # beams that hold anywhere number about q, on either side (the kernel skips a box with q).
    from localizer.ranges.evaluate import q_relaxed_contract

    rng = np.random.default_rng(seed)
    n_boxes, n = 30, int(rng.integers(1, 12)) if count > 100 else int(rng.integers(8, 25))
    boxes = _boxes(rng, (1.0, 2.0, 0.5), n_boxes)
    p_yes = 0.33 if count > 100 else float(rng.uniform(0.1, 0.6))
    shares = [(1 - p_yes) / 2, (1 - p_yes) / 2, p_yes]
    echo = rng.choice(np.array([-1, 0, 1], dtype=np.int8), size=(n_boxes, n), p=shares)
    block = rng.choice(np.array([-1, 0, 1], dtype=np.int8), size=(n_boxes, n), p=[0.6, 0.3, 0.1])
    listed = rng.uniform(size=(n_boxes, n)) < 0.8
    b, i = rng.integers(0, n_boxes, count), rng.integers(0, n, count)
    w = boxes[b][:, 1::2] - boxes[b][:, 0::2]
    lo = boxes[b][:, 0::2] + rng.uniform(-0.3, 1.0, (count, 3)) * w
    hi = lo + rng.uniform(-0.2, 1.0, (count, 3)) * w
    hi[::13] = -np.inf  # empty enclosures
    enc = np.empty((count, 6))
    enc[:, 0::2], enc[:, 1::2] = lo, hi
    encl = tuple(Interval(enc[:, 2 * d], enc[:, 2 * d + 1]) for d in range(3))
    changed = False
    for q in sorted({1, max(1, n // 2), n}):
        ref, got = boxes.copy(), boxes.copy()
        e_ref = q_relaxed_contract(ref, echo, block, listed, b, i, encl, q)
        e_got = compiled.q_relaxed_contract(got, echo, block, listed, b, i, enc, q)
        np.testing.assert_array_equal(e_got, e_ref)
        np.testing.assert_array_equal(got, ref)
        changed |= bool(e_ref.any() or (ref != boxes).any())
    assert changed, "nothing contracted: the comparison would be vacuous"


def test_take_rows_is_numpy_indexing_of_each_array() -> None:
    """The children's decision rows and triple columns (int8, bool and int64; 1-D and 2-D) are the
    rows numpy's indexing takes; an index out of range is an IndexError, an object array refused."""
    rng = np.random.default_rng(11)
    echo = rng.integers(-1, 2, (50, 7)).astype(np.int8)
    listed = rng.random((50, 7)) < 0.5
    beam, kind = rng.integers(0, 7, 50), rng.integers(0, 2, 50).astype(np.int8)
    boxes = rng.random((50, 6))
    for idx in (rng.integers(0, 50, 123), np.zeros(0, dtype=np.int64), np.repeat(np.arange(50), 2)):
        arrays = (echo, listed, beam, kind, boxes, echo[:, 2:5].copy())
        for got, a in zip(KERNEL.take_rows(arrays, idx), arrays, strict=True):
            assert got.dtype == a.dtype
            np.testing.assert_array_equal(got, a[idx])
    with pytest.raises(IndexError):
        KERNEL.take_rows((echo, beam[:10]), np.array([10]))
    with pytest.raises(TypeError):
        KERNEL.take_rows((np.array([None]),), np.array([0]))


def test_the_kernels_next_steps_are_nextafter() -> None:
    """The kernel's own nextafter towards -inf and +inf (a step of the bit pattern) gives numpy's
    numbers for zeros of either sign, subnormals, the largest finite values, infinities and NaN."""
    rng = np.random.default_rng(4)
    tiny = np.finfo(float).smallest_subnormal
    big, least = np.finfo(float).max, np.finfo(float).tiny
    special = [0.0, -0.0, tiny, -tiny, 2 * tiny, least, -least, 1.0, -1.0, big, -big, np.inf, -np.inf, np.nan]
    bits = rng.integers(0, 2**63, 20000, dtype=np.uint64) | rng.integers(0, 2, 20000, dtype=np.uint64) << 63
    a = np.concatenate([special, bits.view(np.float64), rng.normal(size=1000)])
    down, up = KERNEL.next_steps(a)
    with np.errstate(over="ignore"):  # numpy flags the step from the largest double to infinity
        want_down, want_up = np.nextafter(a, -np.inf), np.nextafter(a, np.inf)
    number = ~np.isnan(a)
    np.testing.assert_array_equal(down.view(np.uint64)[number], want_down.view(np.uint64)[number])
    np.testing.assert_array_equal(up.view(np.uint64)[number], want_up.view(np.uint64)[number])
    assert np.isnan(down[~number]).all() and np.isnan(up[~number]).all()


@pytest.mark.parametrize("seed", range(4))
def test_boxes_with_infinite_bounds_decide_as_the_numpy_engine(seed: int) -> None:
    """The kernel runs each chunk of triples with plain minimum and maximum, and again with
    numpy's NaN-propagating ones where the chunk made a NaN (an invalid operation). Boxes
    infinite in x make infinities and NaNs in the witnesses and frames: the results must be the
    numpy engine's still, bit for bit, those boxes' triples and their neighbours' in a chunk."""
    rng, facets, pose, bt, table = _random_case(seed)
    boxes = _boxes(rng, pose, 24)
    boxes[::5, 0:2] = [-np.inf, np.inf]  # every fifth box: the centre (a witness's) is inf - inf
    _assert_kernel_is_numpy(boxes, bt, table, len(facets))


@pytest.mark.parametrize("seed", range(4))
def test_a_nan_among_the_boxes_decides_as_the_numpy_engine(seed: int) -> None:
    """A NaN among the inputs is not made, so the kernel runs the NaN-propagating functions
    alone where the boxes or tables hold one (a comparison with a NaN may raise the invalid
    flag too, but that is the compiler's choice): its numbers stay the numpy engine's."""
    rng, facets, pose, bt, table = _random_case(seed)
    boxes = _boxes(rng, pose, 24)
    boxes[::4, 0] = np.nan
    boxes[1::4, 5] = np.nan
    _assert_kernel_is_numpy(boxes, bt, table, len(facets))


def test_the_outward_step_drops_the_tiny_term_exactly_where_it_cannot_count() -> None:
    """The kernel's up/dn step skips the ``+ 1e-300`` of interval._up / _down from |a| >= 2^-892 on
    (_kernel_eval.h, outward_step): there the sum rounds to |a| 2^-51 for every mantissa; one
    binade lower it does not (so the bound is the right one)."""
    rel, tiny = 2.0**-51, 1e-300
    rng = np.random.default_rng(5)
    exps = np.arange(-892, 1024)
    a = np.ldexp(rng.uniform(1.0, 2.0, (len(exps), 64)), exps[:, None])
    a = np.concatenate([a[np.isfinite(a)], np.ldexp(1.0, exps), [np.finfo(float).max]])
    assert np.array_equal(a * rel + tiny, a * rel)
    below = np.ldexp(rng.uniform(1.0, 2.0, 64), -893)
    assert np.any(below * rel + tiny != below * rel)


def test_cells_of_uncontracted_enclosures_match_numpy() -> None:
    """Enclosures that are their box's own bounds in some dimensions (the kernel sets those
    indices without dividing), over widths from subnormal to huge and flat boxes: numpy's masks."""
    rng = np.random.default_rng(11)
    k = 4000
    lo = rng.uniform(-1e3, 1e3, (k, 3)) * rng.choice([0.0, 1e-300, 1.0, 1e300], (k, 1))
    width = rng.choice([0.0, 5e-324, 1e-300, 1e-9, 0.5, 7.0, 1e300], (k, 3))
    boxes = np.empty((k, 6))
    boxes[:, 0::2], boxes[:, 1::2] = lo, lo + width
    contracted_lo = lo + rng.uniform(0.0, 0.6, (k, 3)) * width
    contracted_hi = contracted_lo + rng.uniform(0.0, 0.4, (k, 3)) * width
    whole = rng.uniform(size=(k, 3)) < 0.6  # most dimensions left as the box's own
    enc = np.empty((k, 6))
    enc[:, 0::2] = np.where(whole, boxes[:, 0::2], contracted_lo)
    enc[:, 1::2] = np.where(whole, boxes[:, 1::2], contracted_hi)
    b = np.arange(k)
    encl = tuple(Interval(enc[:, 2 * d], enc[:, 2 * d + 1]) for d in range(3))
    masks = KERNEL.triple_cells(boxes, b, enc)
    np.testing.assert_array_equal(masks, cellgrid.triple_cells(boxes, b, encl))
    assert (masks == np.uint64(2**64 - 1)).sum() > 100  # some enclosures are the whole box


def test_cells_of_extreme_enclosures_match_numpy() -> None:
    """Enclosure ends far outside their box (quotients huge but finite, or overflowing), infinite,
    NaN, empty or reversed, on boxes from subnormal to huge widths: numpy's masks."""
    rng = np.random.default_rng(12)
    k = 6000
    lo = rng.uniform(-1.0, 1.0, (k, 3)) * rng.choice([0.0, 1.0, 1e5], (k, 1))
    width = rng.choice([0.0, 5e-324, 1e-300, 1e-290, 1e-9, 0.5, 1e300], (k, 3))
    boxes = np.empty((k, 6))
    boxes[:, 0::2], boxes[:, 1::2] = lo, lo + width
    ends = np.sort(rng.uniform(-0.5, 1.5, (k, 3, 2)), axis=2) * width[..., None] + lo[..., None]
    far = rng.choice([0.0, 1e10, -1e10, 1e15, -1e15], (k, 3, 2))  # quotients up to 4e305, or inf
    ends = ends + far
    special = rng.choice([np.nan, np.inf, -np.inf], (k, 3, 2))
    ends = np.where(rng.uniform(size=(k, 3, 2)) < 0.05, special, ends)
    enc = ends.reshape(k, 6)
    b = np.arange(k)
    encl = tuple(Interval(enc[:, 2 * d], enc[:, 2 * d + 1]) for d in range(3))
    with np.errstate(all="ignore"):
        reference = cellgrid.triple_cells(boxes, b, encl)
    masks = KERNEL.triple_cells(boxes, b, enc)
    np.testing.assert_array_equal(masks, reference)
    # Every kind shows up: no cell, some cells, every cell.
    assert (masks == 0).sum() > 100 and (masks == np.uint64(2**64 - 1)).sum() > 100
    assert ((masks != 0) & (masks != np.uint64(2**64 - 1))).sum() > 100


def test_surviving_cells_of_many_beams_match_numpy() -> None:
    """Cell counts past 64 and 256 (a 720-beam scan): a count per cell of every box and rank."""
    rng = np.random.default_rng(13)
    n_boxes, n = 12, 720
    b = np.repeat(np.arange(n_boxes), 900)
    i = rng.integers(0, n, len(b))
    # Masks from sparse to nearly full, so that counts fall on both sides of every rank.
    density = rng.choice([0.1, 0.5, 0.9, 0.99], (len(b), 1))
    bits = rng.uniform(size=(len(b), 64)) < density
    masks = (bits * (np.uint64(1) << np.arange(64, dtype=np.uint64))).sum(axis=1, dtype=np.uint64)
    for share in (0.0, 0.3):
        full = rng.uniform(size=(n_boxes, n)) < share
        for q in (1, 2, 63, 64, 65, 255, 256, 257, 400, 519, 600, n):
            kept = KERNEL.surviving_cells(n_boxes, n, b, i, masks, full, q)
            np.testing.assert_array_equal(kept, cellgrid.surviving_cells(n_boxes, n, b, i, masks, full, q))


@pytest.mark.parametrize("offset", [0.0, 1e5, 3e7])
def test_disc_tests_at_the_limit_match_numpy(offset: float) -> None:
    """Points whose distance from a facet is the disc's limit to a few ulps (beside the facet, past
    an end, on its line), on maps far from the origin: the kernel's disc tests (alone, and in the
    grid's search behind a bounding-box shortcut) keep exactly the pairs numpy keeps."""
    rng = np.random.default_rng(14)
    k = 3000
    a = rng.uniform(-5, 5, (k, 2)) + offset
    b = a + rng.uniform(-3, 3, (k, 2)) * rng.choice([0.0, 1e-9, 1.0], (k, 1))
    facets = np.hstack([a, b])
    s = rng.choice([0.0, 1.0, -0.3, 1.4, 0.5], k)  # where along the facet's line the foot lies
    foot = a + s[:, None] * (b - a)
    angle = rng.uniform(0, 2 * np.pi, k)
    dist = rng.uniform(0.0, 2.0, k) * rng.choice([0.0, 1.0], k, p=[0.05, 0.95])
    cx, cy = foot[:, 0] + dist * np.cos(angle), foot[:, 1] + dist * np.sin(angle)
    d = point_segment_distance(cx, cy, facets)
    # The radius whose limit r (1 + 1e-12) + 1e-9 is the distance, then a few ulps either way.
    r = np.maximum((d - 1e-9) / (1 + 1e-12), 0.0)
    r = r + rng.integers(-4, 5, k) * np.spacing(np.maximum(r, 1e-300))
    pos = np.arange(k)
    keep = KERNEL.disc_keep(pos, cx, cy, r, facets, pos)
    np.testing.assert_array_equal(keep, d <= r * (1 + 1e-12) + 1e-9)
    assert 0.2 < keep.mean() < 0.8  # both sides of the limit
    grid = FacetGrid.build(facets, 4.0)  # a cell above every radius, as the search requires
    assert r.max() <= grid.cell
    got = compiled.grid_near(grid, cx, cy, r)
    want = grid.near(cx, cy, r)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    own = set(zip(got[0].tolist(), got[1].tolist(), strict=True))
    assert [(q, q) in own for q in range(k)] == keep.tolist()  # each point's own facet, at the limit
