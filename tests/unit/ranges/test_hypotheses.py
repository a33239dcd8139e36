"""Hypotheses: batched point checks agree with one check per pose; a deadline cuts, never lies."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from localizer.core.scan import Scan
from localizer.ranges import pointbatch
from localizer.ranges.hypotheses import HypothesisProgress, find_hypotheses
from localizer.ranges.paving import Paving, SolveStats
from localizer.ranges.pointbatch import explain_poses
from localizer.ranges.pointcheck import explain


def _room(pieces: int) -> np.ndarray:
    """A 4 m square room, free inside (facets anticlockwise), each wall cut into ``pieces`` facets."""
    corners = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0]])
    rows = []
    for a, b in itertools.pairwise(corners):
        s = np.linspace(0.0, 1.0, pieces + 1)
        pts = a + s[:, None] * (b - a)
        rows += [[*p, *q] for p, q in itertools.pairwise(pts)]
    return np.array(rows)


def _scan(rng: np.random.Generator, n: int = 8) -> Scan:
    angles = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ranges = rng.uniform(0.5, 3.0, n)
    ranges[0] = np.inf  # a beam with no return takes no part
    return Scan(ranges, angles, np.zeros((n, 2)), np.full(n, 0.1), np.full(n, 0.05))


def _scattered_paving(rng: np.random.Generator, parts: int) -> Paving:
    """``parts`` separate clusters of two touching boxes each, somewhere in the room."""
    boxes = []
    for k in range(parts):
        x, y = 0.2 + 3.6 * (k % 15) / 15, 0.2 + 3.6 * (k // 15) / 15
        t = rng.uniform(0, 6)
        boxes += [[x, x + 0.05, y, y + 0.05, t, t + 0.1], [x + 0.05, x + 0.1, y, y + 0.05, t, t + 0.1]]
    boxes = np.array(boxes)
    inside = rng.random(len(boxes)) < 0.5
    domain = np.array([0.0, 4.0, 0.0, 4.0, 0.0, 2 * np.pi + 1e-9])
    return Paving(boxes, inside, domain, True, SolveStats(0, 0, 0.0, "complete", 0))


@pytest.mark.parametrize("pieces", [2, 20])  # 8 facets; 80, where the checks use the facet grid
def test_explain_poses_matches_one_check_per_pose(pieces, monkeypatch):
    rng = np.random.default_rng(pieces)
    facets, scan = _room(pieces), _scan(rng)
    scan = scan.subset(scan.has_return)
    poses = np.column_stack([rng.uniform(0, 4, 50), rng.uniform(0, 4, 50), rng.uniform(-7, 7, 50)])
    monkeypatch.setattr(pointbatch, "TABLE_ELEMENTS", 7 * len(facets) * 3)  # three poses a call
    from localizer.geometry.distfield import FacetGrid

    grid = FacetGrid.build(facets, 2.0) if pieces > 10 else None
    f, ok = explain_poses(facets, scan, poses, grid)
    for k, p in enumerate(poses):
        f1, ok1 = explain(facets, scan, p, grid)
        assert f[k].tolist() == f1.tolist() and ok[k].tolist() == ok1.tolist()
    assert ok.any() and not ok.all()  # the check can tell both ways


def test_refined_hypotheses_are_checked_at_their_pose():
    rng = np.random.default_rng(1)
    facets, scan, pav = _room(2), _scan(rng), _scattered_paving(rng, 100)
    outliers = 5
    hyps, labels = find_hypotheses(pav, facets, scan, outliers)
    assert len(hyps) == 100 and len(np.unique(labels)) == 100
    used = scan.has_return
    need = int(used.sum()) - outliers
    for k, h in enumerate(hyps):
        assert not h.cut
        f, ok = explain(facets, scan.subset(used), h.pose)
        assert h.facet[used].tolist() == f.tolist() and h.consistent[used].tolist() == ok.tolist()
        assert h.pose_feasible == (ok.sum() >= need)
        mine = pav.boxes[labels == k]
        if h.pose_feasible and not np.array_equal(h.pose, h.centre):
            # Otherwise a box centre of the part itself, heading taken modulo a turn.
            c = 0.5 * (mine[:, 0::2] + mine[:, 1::2])
            c[:, 2] = np.mod(c[:, 2], 2 * np.pi)
            assert np.isclose(c, h.pose).all(axis=1).any()
    assert any(h.pose_feasible for h in hyps) and not all(h.pose_feasible for h in hyps)


def test_passed_deadline_cuts_every_hypothesis_but_keeps_bounds():
    rng = np.random.default_rng(2)
    facets, scan, pav = _room(2), _scan(rng), _scattered_paving(rng, 30)
    full, labels = find_hypotheses(pav, facets, scan, 5)
    cut, cut_labels = find_hypotheses(pav, facets, scan, 5, deadline=time.perf_counter() - 1.0)
    assert labels.tolist() == cut_labels.tolist()
    for a, b in zip(full, cut, strict=True):
        assert b.cut and b.pose_feasible is None
        assert (b.facet == -1).all() and not b.consistent.any()
        assert (a.x, a.y, a.theta_from, a.theta_width) == (b.x, b.y, b.theta_from, b.theta_width)
        assert (a.volume, a.inside_boxes, a.boundary_boxes) == (b.volume, b.inside_boxes, b.boundary_boxes)
        assert np.array_equal(b.pose, a.centre)


def test_deadline_mid_way_cuts_the_smaller_rest():
    rng = np.random.default_rng(3)
    facets, scan, pav = _room(2), _scan(rng), _scattered_paving(rng, 150)
    full, _ = find_hypotheses(pav, facets, scan, 5)
    seen: list[HypothesisProgress] = []

    def slow(p: HypothesisProgress) -> None:
        seen.append(p)
        time.sleep(0.3)  # the first chunk's report runs past the deadline

    hyps, _ = find_hypotheses(pav, facets, scan, 5, deadline=time.perf_counter() + 0.2, progress=slow)
    refined = [h for h in hyps if not h.cut]
    assert len(seen) == 1 and seen[0].total == 150 and seen[0].refined == len(refined)
    assert 0 < len(refined) < 150
    assert all(not h.cut for h in hyps[: len(refined)])  # the largest parts are refined first
    for a, b in zip(full[: len(refined)], refined, strict=True):
        assert np.array_equal(a.pose, b.pose) and a.pose_feasible == b.pose_feasible


def _ranked_by_hand(boxes: np.ndarray, vol: np.ndarray, labels: np.ndarray) -> list[list[int]]:
    """Each component's boxes (ascending), largest volume first, ties leftmost first; in Python."""
    members: dict[int, list[int]] = {}
    for k, lab in enumerate(labels.tolist()):
        members.setdefault(lab, []).append(k)
    n_comp = int(labels.max()) + 1
    key = {}
    for lab in range(n_comp):
        got = members.get(lab, [])
        # numpy's bincount adds the volumes in box order, as here
        total = 0.0
        for k in got:
            total += float(vol[k])
        key[lab] = (-total, min((float(boxes[k, 0]) for k in got), default=np.inf), lab)
    return [members.get(lab, []) for lab in sorted(range(n_comp), key=lambda lab: key[lab])]


@pytest.mark.parametrize("seed", range(40))
def test_components_are_ranked_by_volume_then_leftmost_with_labels_missing_or_many(seed):
    from localizer.ranges.hypotheses import ranked_components

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    n_labels = int(rng.choice([3, 50, 70_000]))  # past 2^16 labels, and labels no box has
    labels = rng.integers(0, n_labels, n)
    boxes = np.repeat(rng.integers(0, 5, (n, 1)).astype(float), 6, axis=1)  # ties in x
    vol = rng.choice([0.5, 1.0, 2.0], n)  # ties in volume
    new, groups = ranked_components(boxes, vol, labels)
    assert [g.tolist() for g in groups] == _ranked_by_hand(boxes, vol, labels)
    for c, g in enumerate(groups):
        assert (new[g] == c).all()
