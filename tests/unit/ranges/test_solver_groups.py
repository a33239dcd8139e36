"""The solver's groups of batches: the paving does not depend on the threads, stops stay valid.

The solver takes up to ``BATCHES_AT_ONCE`` batches off its stack at a time and,
with two threads or more, evaluates them on two threads. Small batch limits make
every group full here. Checked: the same paving, box for box and in the same
order, on one thread, on two and on three; the same boxes on the numpy engine
(which takes one batch at a time, so in another order); stopped runs
(``max_boxes`` falling inside a group) the same whatever the threads, and still
outer approximations of the complete run (every box of the complete paving, by
sample points, lies in the stopped one) holding the true pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localizer.core.bounds import RangeErrorModel
from localizer.ranges import engine
from localizer.ranges.options import BATCHES_AT_ONCE, SiviaOptions
from localizer.ranges.solver import sivia
from localizer.simulate.ranges import simulate_scan, sonar_ring
from tests.support.randmaps import random_pose, random_room

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")


def _problem(seed: int):
    rng = np.random.default_rng(seed)
    pose = None
    while pose is None:
        room, free = random_room(rng)
        pose = random_pose(rng, free)
    layout = sonar_ring(12, 0.1, math.radians(15))
    scan, _ = simulate_scan(room.facets, layout, pose, RangeErrorModel(0.01, 0.02), rng, outliers=1)
    x, y, _ = pose
    domain = np.array([x - 1.0, x + 1.0, y - 1.0, y + 1.0, 0.0, float(np.nextafter(2 * np.pi, 7))])
    return room.facets, scan, domain, pose


def _run(seed: int, **kw):
    facets, scan, domain, pose = _problem(seed)
    opts = SiviaOptions(eps=0.05, eps_theta=math.radians(3), outliers=1, batch_boxes=4, **kw)
    return pose, sivia(facets, scan, domain, opts)


def _same(a, b, any_order: bool = False) -> None:
    ka, kb = (np.lexsort(p.boxes.T[::-1]) if any_order else slice(None) for p in (a, b))
    np.testing.assert_array_equal(a.boxes[ka], b.boxes[kb])
    np.testing.assert_array_equal(a.inside[ka], b.inside[kb])
    assert a.stats.boxes_processed == b.stats.boxes_processed
    assert a.stats.stop_reason == b.stats.stop_reason


def _centres(p) -> np.ndarray:
    return 0.5 * (p.boxes[:, 0::2] + p.boxes[:, 1::2])


@pytest.mark.parametrize("seed", range(3))
def test_groups_give_one_paving_whatever_the_threads(seed: int) -> None:
    pose, one = _run(seed, engine="compiled", jobs=1)
    assert one.complete and one.contains(np.array([pose]))[0]
    # Enough batches for full groups: the helper thread had work.
    assert one.stats.boxes_processed > 4 * BATCHES_AT_ONCE
    for jobs in (2, 3):
        _same(_run(seed, engine="compiled", jobs=jobs)[1], one)
    _same(_run(seed, engine="numpy")[1], one, any_order=True)


@pytest.mark.parametrize("seed", range(3))
def test_a_stop_inside_a_group_leaves_an_outer_approximation(seed: int) -> None:
    pose, complete = _run(seed, engine="compiled", jobs=1)
    for frac in (0.2, 0.5, 0.8):
        cap = max(1, int(frac * complete.stats.boxes_processed))
        _, stopped = _run(seed, engine="compiled", jobs=1, max_boxes=cap)
        assert stopped.stats.stop_reason == "max_boxes"
        _same(_run(seed, engine="compiled", jobs=2, max_boxes=cap)[1], stopped)
        assert stopped.contains(np.array([pose]))[0]
        assert stopped.contains(_centres(complete)).all()
        # A proven-inside box is proven whatever the stop: it lies inside the complete run's set.
        if stopped.inside.any():
            assert complete.contains(_centres(stopped)[stopped.inside]).all()


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_time_limit_inside_a_group_leaves_an_outer_approximation(jobs: int) -> None:
    """Past the limit no further batch of a group starts; what is left is boundary."""
    pose, complete = _run(1, engine="compiled", jobs=1)
    stops = set()
    for limit in (1e-4, 0.01, 0.03):
        _, stopped = _run(1, engine="compiled", jobs=jobs, time_limit=limit)
        stops.add(stopped.stats.stop_reason)
        assert stopped.contains(np.array([pose]))[0]
        assert stopped.contains(_centres(complete)).all()
        if stopped.inside.any():
            assert complete.contains(_centres(stopped)[stopped.inside]).all()
    assert "time_limit" in stops


@pytest.mark.parametrize("seed", range(3))
def test_batches_hold_at_most_their_frontier_share_and_the_paving_does_not_move(
    seed: int, monkeypatch
) -> None:
    """A batch whose decisions and open tests exceed ``frontier_bytes`` is halved before it is
    evaluated (down to one box); the boxes are the same whatever the share."""
    from localizer.ranges import solver
    from localizer.ranges.budget import frontier_bytes

    facets, scan, domain, _ = _problem(seed)
    base = SiviaOptions(eps=0.05, eps_theta=math.radians(3), outliers=1)
    whole = sivia(facets, scan, domain, base)
    seen: list[tuple[int, int]] = []
    step = solver._step

    def recording(batch, prob, run):
        seen.append(
            (len(batch.boxes), frontier_bytes(len(batch.boxes), batch.echo.shape[1], len(batch.triples)))
        )
        return step(batch, prob, run)

    monkeypatch.setattr(solver, "_step", recording)
    share = 20_000
    cut = sivia(
        facets,
        scan,
        domain,
        SiviaOptions(eps=0.05, eps_theta=math.radians(3), outliers=1, frontier_bytes=share),
    )
    assert seen and all(held <= share or boxes == 1 for boxes, held in seen)
    assert max(boxes for boxes, _ in seen) > 1  # the share still lets several boxes go together
    _same(whole, cut, any_order=True)
