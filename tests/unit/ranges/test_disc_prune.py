"""The disc pruning in one kernel call (``compiled.disc_prune``) against the numpy engine's.

Random batches (boxes near the pose and far from it, decisions already taken,
unlisted pairs, a random part of the triples; mounted and centred sensors;
maps near the origin and far from it) are pruned by both; the decisions, the
listed flags and the triples left (in order) must be equal.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from localizer.ranges import compiled, engine
from localizer.ranges.batch import NO, OPEN
from localizer.ranges.evaluate import build_field, disc_prune
from localizer.ranges.options import SiviaOptions
from localizer.ranges.sector import pair_discs
from tests.unit.ranges.test_kernel_batch import _batch, _copy

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")


# 600 boxes: the pairs' discs and the triples' tests run in blocks over threads.
@pytest.mark.parametrize(
    "seed, n_boxes", [(seed, 24) for seed in range(16)] + [(seed, 600) for seed in range(3)]
)
@pytest.mark.parametrize("radius", [0.3, 2.0])
def test_one_call_prunes_as_the_numpy_engine(seed: int, n_boxes: int, radius: float) -> None:
    batch, bt, table, _, _ = _batch(seed, n_boxes)
    facets = np.column_stack([table.a, table.b])
    field = build_field(facets, SiviaOptions(enum_radius=radius).enum_radius)
    ref, got = _copy(batch), _copy(batch)
    disc_prune(ref, bt, field)
    compiled.disc_prune(got, bt, field, jobs=2)
    for name in ("echo", "block", "echo_listed", "block_listed"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in ("box", "beam", "facet", "kind"):
        np.testing.assert_array_equal(getattr(got.triples, name), getattr(ref.triples, name), err_msg=name)


def test_prunes_something_on_the_random_cases() -> None:
    pruned = listed = 0
    for seed in range(16):
        batch, bt, table, _, _ = _batch(seed)
        facets = np.column_stack([table.a, table.b])
        got = _copy(batch)
        compiled.disc_prune(got, bt, build_field(facets, 2.0))
        pruned += len(batch.triples.box) - len(got.triples.box)
        listed += int(got.echo_listed.sum() - batch.echo_listed.sum())
    assert pruned > 0
    assert listed > 0


def test_rejects_a_grid_that_does_not_fit() -> None:
    batch, bt, table, _, _ = _batch(0)
    facets = np.column_stack([table.a, table.b])
    dist_field, grid = build_field(facets, 2.0)
    bad = replace(grid, items=grid.items + 10**6)
    with pytest.raises(IndexError):
        compiled.disc_prune(_copy(batch), bt, (dist_field, bad))


@pytest.mark.parametrize("seed", range(6))
def test_discs_at_the_field_bound_prune_as_the_numpy_engine(seed: int) -> None:
    """A distance field whose bound at each disc's grid point is the disc's radius to a few ulps:
    the kernel's clear-of-facets test (a square root, and numpy's hypot near the limit) decides
    every pair as numpy does."""
    batch, bt, table, _, _ = _batch(seed, 200)
    facets = np.column_stack([table.a, table.b])
    dist_field, grid = build_field(facets, 2.0)
    pb, pi = np.nonzero(batch.echo == OPEN)
    cx, cy, r = pair_discs(batch.boxes, bt.table, pb, pi, bt.table.rho_lo[pi], bt.table.rho_hi[pi])
    ny, nx = dist_field.dist.shape
    ix = np.clip(np.rint((cx - dist_field.x0) / dist_field.step), 0, nx - 1).astype(np.int64)
    iy = np.clip(np.rint((cy - dist_field.y0) / dist_field.step), 0, ny - 1).astype(np.int64)
    off = np.hypot(cx - (dist_field.x0 + ix * dist_field.step), cy - (dist_field.y0 + iy * dist_field.step))
    rng = np.random.default_rng(seed)
    at_limit = r + (off * (1 + 1e-12) + 1e-9)
    at_limit = at_limit + rng.integers(-3, 4, len(r)) * np.spacing(at_limit)
    dist = dist_field.dist.copy()
    dist[iy, ix] = at_limit  # pairs sharing a grid point: the last one written
    field = (replace(dist_field, dist=dist), grid)
    ref, got = _copy(batch), _copy(batch)
    disc_prune(ref, bt, field)
    compiled.disc_prune(got, bt, field, jobs=2)
    np.testing.assert_array_equal(got.echo, ref.echo)
    np.testing.assert_array_equal(got.block, ref.block)
    cleared = (ref.echo == NO) & (batch.echo == OPEN)
    assert 0 < cleared.sum() < (batch.echo == OPEN).sum()  # both sides of the limit
