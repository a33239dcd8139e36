"""One batch's evaluation in one kernel call (``compiled.evaluate_compiled``) against the numpy engine.

Random batches (boxes around the true pose and far from it, decisions already
taken, some pairs unlisted, a random part of the triples) are evaluated by
both engines; every output must be equal bit for bit: the contracted boxes,
the decisions, the surviving triples, their cell masks, the cells, the inside
and undecided masks and the count of tests.
"""

from __future__ import annotations

import numpy as np
import pytest

from localizer.ranges import compiled, engine
from localizer.ranges.batch import Batch, Triples
from localizer.ranges.evaluate import evaluate
from localizer.ranges.options import SiviaOptions
from tests.unit.ranges.test_kernel import _all_triples, _boxes, _random_case

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")


def _batch(seed: int, n_boxes: int = 24) -> tuple[Batch, object, object, int, int]:
    rng, facets, pose, bt, table = _random_case(seed, model="cone" if seed % 3 else "sector")
    n, m = len(bt.used), len(facets)
    boxes = _boxes(rng, pose, n_boxes)
    boxes[::5, :4] += rng.uniform(-3, 3, (len(boxes[::5]), 1))  # some boxes away from the pose
    b, i, j, k = _all_triples(n_boxes, bt, m)
    keep = rng.uniform(size=len(b)) < 0.8
    echo = np.where(bt.needs_echo, 0, 1).astype(np.int8)[None, :].repeat(n_boxes, axis=0)
    block = np.where(bt.free_hi > 0, 0, -1).astype(np.int8)[None, :].repeat(n_boxes, axis=0)
    # Decisions a parent may have left: a few proven either way.
    echo[rng.uniform(size=echo.shape) < 0.1] = -1
    echo[rng.uniform(size=echo.shape) < 0.1] = 1
    block[(block == 0) & (rng.uniform(size=block.shape) < 0.1)] = 1
    listed = rng.uniform(size=echo.shape) < 0.9
    n_o = int(rng.integers(0, max(1, n // 2)))
    batch = Batch(
        boxes=boxes,
        echo=echo,
        block=block,
        triples=Triples(b[keep], i[keep], j[keep], k[keep]),
        depth=3,
        echo_listed=listed,
        block_listed=np.ones_like(listed),
    )
    return batch, bt, table, n, n_o


def _copy(batch: Batch) -> Batch:
    t = batch.triples
    return Batch(
        boxes=batch.boxes.copy(),
        echo=batch.echo.copy(),
        block=batch.block.copy(),
        triples=Triples(t.box.copy(), t.beam.copy(), t.facet.copy(), t.kind.copy()),
        depth=batch.depth,
        echo_listed=batch.echo_listed.copy(),
        block_listed=batch.block_listed.copy(),
    )


OPTIONS = [
    {},
    {"cells": True},
    {"cells": True, "inside_test": False},
    {"contract": False},
    {"inside_test": False, "contract": False},
]


def _both_engines(
    batch: Batch, bt, table, n: int, n_o: int, opt: SiviaOptions, jobs: int
) -> tuple[Batch, Batch]:
    """``batch`` evaluated by the numpy engine and by the kernel (copies of it, ``ref`` and ``got``):
    the masks, the count of tests, the boxes and the decisions must be equal; the two returned."""
    ref, got = _copy(batch), _copy(batch)
    in_r, und_r, tested_r = evaluate(ref, bt, table, n, n_o, opt, None)
    tables = compiled.Tables.pack(bt.table, bt.free_hi, table)
    in_g, und_g, tested_g = compiled.evaluate_compiled(got, bt, n, n_o, opt, None, tables, jobs=jobs)
    assert tested_g == tested_r
    np.testing.assert_array_equal(in_g, in_r)
    np.testing.assert_array_equal(und_g, und_r)
    np.testing.assert_array_equal(got.boxes, ref.boxes)
    np.testing.assert_array_equal(got.echo, ref.echo)
    np.testing.assert_array_equal(got.block, ref.block)
    return ref, got


# Batches of 24 boxes stay below the sizes at which the kernel's loops go parallel; batches of
# 600 run every loop on threads (over 4096 pairs, over 1024 triples).
@pytest.mark.parametrize(
    "seed, n_boxes", [(seed, 24) for seed in range(10)] + [(seed, 600) for seed in range(3)]
)
@pytest.mark.parametrize("kw", OPTIONS)
def test_one_call_gives_the_numpy_engines_batch(seed: int, n_boxes: int, kw: dict) -> None:
    batch, bt, table, n, n_o = _batch(seed, n_boxes)
    ref, got = _both_engines(batch, bt, table, n, n_o, SiviaOptions(outliers=n_o, **kw), jobs=2)
    for a, r in zip(got.triples.columns(), ref.triples.columns(), strict=True):
        np.testing.assert_array_equal(a, r)
        assert a.dtype == r.dtype
    assert (got.cells is None) == (ref.cells is None) and (got.tm is None) == (ref.tm is None)
    if ref.cells is not None:
        np.testing.assert_array_equal(got.cells, ref.cells)
        np.testing.assert_array_equal(got.tm, ref.tm)


def test_the_comparison_is_not_vacuous() -> None:
    """Across the seeds, batches end with boxes of each kind and decisions changed by the evaluation."""
    kinds = np.zeros(3, dtype=int)
    changed = contracted = 0
    for seed in range(10):
        batch, bt, table, n, n_o = _batch(seed)
        ref = _copy(batch)
        inside, undecided, _ = evaluate(ref, bt, table, n, n_o, SiviaOptions(outliers=n_o, cells=True), None)
        kinds += [inside.sum(), undecided.sum(), (~inside & ~undecided).sum()]
        changed += int((ref.echo != batch.echo).sum() + (ref.block != batch.block).sum())
        contracted += int((ref.boxes != batch.boxes).any(axis=1).sum())
    assert kinds.min() > 0, kinds
    assert changed > 0 and contracted > 0


def test_empty_batches_and_bad_arguments() -> None:
    batch, bt, table, n, n_o = _batch(1)
    tables = compiled.Tables.pack(bt.table, bt.free_hi, table)
    none = np.zeros(0, dtype=np.int64)
    ref, got = _copy(batch), _copy(batch)
    ref.triples = got.triples = Triples(none, none, none, none.astype(np.int8))
    opt = SiviaOptions(outliers=n_o, cells=True)
    r = evaluate(ref, bt, table, n, n_o, opt, None)
    g = compiled.evaluate_compiled(got, bt, n, n_o, opt, None, tables, jobs=1)
    for a, e in zip(g, r, strict=True):
        np.testing.assert_array_equal(a, e)
    np.testing.assert_array_equal(got.echo, ref.echo)
    assert got.cells is None and ref.cells is None
    args = [batch.boxes, batch.echo, batch.block, batch.echo_listed, batch.block_listed]
    t = batch.triples
    with pytest.raises(IndexError):
        engine.KERNEL.evaluate_batch(*args, t.box + len(batch.boxes), t.beam, t.facet, t.kind, tables.beams,
                                     tables.facets, n_o)
    with pytest.raises(ValueError):
        engine.KERNEL.evaluate_batch(*args, t.box, t.beam, t.facet, t.kind, tables.beams, tables.facets, n)


@pytest.mark.parametrize("cells", [False, True])
@pytest.mark.parametrize("keep_trig", [True, False])
def test_children_give_the_numpy_engines_batch(cells: bool, keep_trig: bool) -> None:
    """Children as the solver makes them: halves across x or y keep their parent's headings, and
    the kernel meets each beam direction of one twice in a row (it keeps their sines and cosines,
    ``set_trig_cache``); on or off, every output is the numpy engine's."""
    was = engine.KERNEL.set_trig_cache(keep_trig)
    try:
        for seed in range(6):
            batch, bt, table, n, n_o = _batch(seed, 200)
            opt = SiviaOptions(outliers=n_o, cells=cells)
            evaluate(batch, bt, table, n, n_o, opt, None)
            split = batch.cells != 0 if cells else np.ones(len(batch.boxes), dtype=bool)
            scale = np.array([1e-3, 1e-3, 1.0])  # x or y is the widest: siblings share their headings
            make = compiled.split_cells if cells else compiled.bisect
            children = make(batch, split, scale)
            assert len(children.triples) > 0
            _both_engines(children, bt, table, n, n_o, opt, jobs=1)
    finally:
        engine.KERNEL.set_trig_cache(was)
