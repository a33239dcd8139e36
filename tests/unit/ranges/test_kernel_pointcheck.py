"""The compiled point checks against numpy's, the reference (``pointbatch.explain_poses``).

The kernel repeats the operations of ``pointcheck.sector_pairs`` and ``explain``
one for one, pose by pose: on random rooms, walls split and repeated (ties
between facets), readings whose bounds touch the true distance, mounted
sensors, readings with no return or no error bound, with the facet grid (small
cells: wide sectors take every facet) and without, the facet and the verdict of
every reading at every pose must be numpy's, whatever the number of threads.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from localizer.core.scan import Scan
from localizer.geometry.distfield import FacetGrid
from localizer.geometry.raycast import cast_rays
from localizer.ranges import compiled, engine, pointbatch
from localizer.ranges.hypotheses import find_hypotheses
from localizer.ranges.options import POINTCHECK_GRID_FROM_FACETS
from localizer.ranges.paving import Paving, SolveStats
from tests.support.randmaps import random_pose, random_room

pytestmark = pytest.mark.skipif(not engine.available(), reason="localizer.ranges._kernel is not built")


def _split_walls(rng: np.random.Generator, facets: np.ndarray, repeat: bool) -> np.ndarray:
    """Each wall cut into pieces (corners between pieces), the whole repeated if asked (equal facets)."""
    pieces = []
    for ax, ay, bx, by in facets:
        cuts = np.linspace(0.0, 1.0, int(rng.integers(1, 4)) + 1)
        for s0, s1 in itertools.pairwise(cuts):
            pieces.append(
                [ax + s0 * (bx - ax), ay + s0 * (by - ay), ax + s1 * (bx - ax), ay + s1 * (by - ay)]
            )
    out = np.array(pieces)
    return np.concatenate([out, out[::-1]]) if repeat else out


def _scan(rng: np.random.Generator, facets: np.ndarray, pose: tuple[float, float, float], n: int) -> Scan:
    """Readings at random directions: half of them the true distance at ``pose`` with a bound that
    puts it exactly at one end, the others random; some with no return, some with no bound."""
    mounts = rng.uniform(-0.3, 0.3, (n, 2)) * (rng.uniform() < 0.5)
    angles = rng.uniform(-math.pi, math.pi, n)
    half = rng.choice([0.0, 0.002, 0.01, 0.1, 0.4, 1.2, 3.5], n)
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    origins = np.column_stack(
        [x + c * mounts[:, 0] - s * mounts[:, 1], y + s * mounts[:, 0] + c * mounts[:, 1]]
    )
    true, _ = cast_rays(facets, origins, th + angles)
    err = rng.uniform(0.0, 0.3, n)
    exact = np.isfinite(true) & (rng.uniform(size=n) < 0.5)
    ranges = np.where(exact, true + np.where(rng.uniform(size=n) < 0.5, err, -err), rng.uniform(0.1, 8.0, n))
    ranges[rng.uniform(size=n) < 0.1] = np.inf
    err = np.where(rng.uniform(size=n) < 0.1, np.nan, err)
    return Scan(ranges, angles, mounts, half, np.where(np.isfinite(ranges), err, np.nan))


def _reference(monkeypatch, facets, scan, poses, grid) -> tuple[np.ndarray, np.ndarray]:
    """numpy's answers: the engine set to numpy, the kernel's entry refused."""
    with monkeypatch.context() as m:
        m.setenv(engine.ENV_VAR, "numpy")

        def refuse(*args, **kwargs):
            raise AssertionError("the numpy reference called the kernel")

        m.setattr(compiled, "explain_poses", refuse)
        return pointbatch.explain_poses(facets, scan, poses, grid, per_call=7)


@pytest.mark.parametrize("seed", range(16))
def test_the_kernel_explains_every_reading_as_numpy_does(seed: int, monkeypatch) -> None:
    rng = np.random.default_rng(900 + seed)
    room, free = random_room(rng, offset=25_000.0 if seed % 4 == 3 else 0.0)
    facets = _split_walls(rng, room.facets, repeat=seed % 3 == 0)
    if seed % 5 == 4:
        facets = np.concatenate([facets, facets[:1, [0, 1, 0, 1]]])  # a facet of length zero
    pose0 = random_pose(rng, free) or (float(facets[0, 0]), float(facets[0, 1]), 0.0)
    scan = _scan(rng, facets, pose0, 40)
    # The scan's own pose, poses about it (some on the walls' lines), and poses anywhere.
    near = np.array(pose0) + rng.normal(0.0, [0.05, 0.05, 0.02], (30, 3))
    far = np.column_stack(
        [
            rng.uniform(*free.bounds[0::2], 30),
            rng.uniform(*free.bounds[1::2], 30),
            rng.uniform(-7.0, 7.0, 30),
        ]
    )
    on_wall = facets[rng.integers(0, len(facets), 6)]
    walls = np.column_stack([on_wall[:, :2] + 0.5 * (on_wall[:, 2:] - on_wall[:, :2]), rng.uniform(-3, 3, 6)])
    poses = np.concatenate([[pose0], near, far, walls])
    compared = explained = 0
    for grid in (None, FacetGrid.build(facets, 0.3), FacetGrid.build(facets, float(rng.choice([1.0, 3.0])))):
        want_f, want_ok = _reference(monkeypatch, facets, scan, poses, grid)
        for jobs in (1, 2):
            got_f, got_ok = compiled.explain_poses(facets, scan, poses, grid, pointbatch.GAP_TIE, jobs)
            np.testing.assert_array_equal(got_f, want_f)
            np.testing.assert_array_equal(got_ok, want_ok)
        # The dispatch takes the kernel where it is built.
        f, ok = pointbatch.explain_poses(facets, scan, poses, grid)
        np.testing.assert_array_equal(f, want_f)
        np.testing.assert_array_equal(ok, want_ok)
        compared += want_f.size
        explained += int(want_ok.sum())
    assert explained > 0 and explained < compared  # both verdicts occur


def test_no_reading_and_no_pose(monkeypatch) -> None:
    facets = np.array([[1.0, -1.0, 1.0, 1.0]])
    scan = Scan(np.array([1.0]), np.zeros(1), np.zeros((1, 2)), np.array([0.1]), np.array([0.05]))
    f, ok = pointbatch.explain_poses(facets, scan, np.zeros((0, 3)))
    assert f.shape == (0, 1) and ok.shape == (0, 1)
    f, ok = compiled.explain_poses(facets, scan, np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi]]), None, 1e-9)
    assert f.tolist() == [[0], [-1]] and ok.tolist() == [[True], [False]]


def test_the_engine_option_picks_the_point_checks(monkeypatch) -> None:
    """``engine="numpy"`` checks every hypothesis' pose with numpy alone (the kernel's point checks
    and grid search refused), ``"compiled"`` with the kernel: the same hypotheses."""
    rng = np.random.default_rng(5)
    room, free = random_room(rng)
    pieces = _split_walls(rng, room.facets, repeat=False)
    facets = np.concatenate([pieces] * (POINTCHECK_GRID_FROM_FACETS // len(pieces) + 1))  # the grid's size
    pose = random_pose(rng, free) or (0.0, 0.0, 0.0)
    scan = _scan(rng, facets, pose, 24)
    n_used = int(np.isfinite(scan.ranges).sum())
    boxes = np.array(pose)[None, :].repeat(40, axis=0) + rng.normal(0, [0.3, 0.3, 0.2], (40, 3))
    lo = boxes - rng.uniform(0.01, 0.05, (40, 3))
    paving = Paving(
        boxes=np.stack([lo[:, 0], boxes[:, 0], lo[:, 1], boxes[:, 1], lo[:, 2], boxes[:, 2]], axis=1),
        inside=rng.uniform(size=40) < 0.3,
        domain=np.array([-10.0, 10.0, -10.0, 10.0, 0.0, 2 * math.pi]),
        periodic=True,
        stats=SolveStats(40, 1, 0.0, "complete", 0),
    )
    outliers = n_used // 2
    with monkeypatch.context() as m:

        def refuse(*args, **kwargs):
            raise AssertionError("the numpy point checks called the kernel")

        m.setattr(compiled, "explain_poses", refuse)
        m.setattr(compiled, "grid_near", refuse)
        by_numpy, _ = find_hypotheses(paving, facets, scan, outliers, engine_name="numpy")
    calls = []
    real = compiled.explain_poses
    monkeypatch.setattr(compiled, "explain_poses", lambda *a, **k: calls.append(1) or real(*a, **k))
    by_kernel, _ = find_hypotheses(paving, facets, scan, outliers, engine_name="compiled")
    assert calls
    assert len(by_numpy) == len(by_kernel) > 1
    for a, b in zip(by_numpy, by_kernel, strict=True):
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.facet, b.facet)
        np.testing.assert_array_equal(a.consistent, b.consistent)
