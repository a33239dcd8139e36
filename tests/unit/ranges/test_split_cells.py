"""Children of a batch in the kernel (``compiled.split_cells``, ``cells_hull``, ``bisect``) against numpy's.

Random batches are evaluated (with the cell grid or without), then the
undecided boxes are split by both: the children (bounds bit for bit), their
decisions and the triples they inherit (in order) must be equal.
"""

from __future__ import annotations

import numpy as np
import pytest

from localizer.ranges import cellgrid, compiled, engine
from localizer.ranges.batch import bisect, split_cells
from localizer.ranges.evaluate import evaluate
from localizer.ranges.options import SiviaOptions
from tests.unit.ranges.test_kernel_batch import _batch, _copy

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")


def test_children_are_the_numpy_engines() -> None:
    tested = 0
    for seed in range(20):
        batch, bt, table, n, n_o = _batch(seed)
        evaluate(batch, bt, table, n, n_o, SiviaOptions(outliers=n_o, cells=True), None)
        rng = np.random.default_rng(seed)
        split = (batch.cells != 0) & (rng.uniform(size=len(batch.boxes)) < 0.8)
        if not split.any():
            continue  # every box refuted: nothing to split in this case
        tested += 1
        scale = np.array([0.01, 0.02, 0.005]) * rng.uniform(0.5, 2.0, 3)
        ref = split_cells(_copy_cells(batch), split, scale)
        got = compiled.split_cells(_copy_cells(batch), split, scale)
        _assert_same_batch(got, ref)
    assert tested >= 12


def test_halves_are_the_numpy_engines() -> None:
    tested = 0
    for seed in range(20):
        batch, bt, table, n, n_o = _batch(seed)
        evaluate(batch, bt, table, n, n_o, SiviaOptions(outliers=n_o, cells=False), None)
        rng = np.random.default_rng(seed)
        split = rng.uniform(size=len(batch.boxes)) < 0.7
        # Equal widths in scale units somewhere: the first of them is halved.
        scale = np.array([0.01, 0.02, 0.005]) * (rng.uniform(0.5, 2.0, 3) if seed % 2 else 1.0)
        if seed % 4 == 0:
            batch.boxes[: len(batch.boxes) // 2, 1::2] = batch.boxes[: len(batch.boxes) // 2, 0::2] + scale
        tested += int(split.any())
        ref = bisect(_copy(batch), split, scale)
        got = compiled.bisect(_copy(batch), split, scale)
        _assert_same_batch(got, ref)
    assert tested >= 15


def _assert_same_batch(got, ref) -> None:
    np.testing.assert_array_equal(got.boxes, ref.boxes)
    for name in ("echo", "block", "echo_listed", "block_listed"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in ("box", "beam", "facet", "kind"):
        a, b = getattr(got.triples, name), getattr(ref.triples, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert got.depth == ref.depth


def _copy_cells(batch):
    out = _copy(batch)
    out.cells, out.tm = batch.cells.copy(), None if batch.tm is None else batch.tm.copy()
    return out


def test_cells_hull_is_numpys() -> None:
    rng = np.random.default_rng(4)
    lo = rng.uniform(-1e6, 1e6, (500, 3)) * rng.choice([0.0, 1e-6, 1.0], (500, 1))
    w = rng.uniform(0, 2, (500, 3)) * rng.choice([0.0, 1e-300, 1e-9, 1.0], (500, 3))
    frames = np.empty((500, 6))
    frames[:, 0::2], frames[:, 1::2] = lo, lo + w
    cells = rng.integers(0, 2**63, 500, dtype=np.uint64) >> rng.integers(0, 63, 500).astype(np.uint64)
    np.testing.assert_array_equal(compiled.cells_hull(frames, cells), cellgrid.cells_hull(frames, cells))
