"""The guarantee of bearing sets with landmark classes, checked against an independent point checker.

Random layouts of six reflectors (class ``A``), four beacons (class ``B``) and
two landmarks with identities; each bearing, with bounded noise, names the
class of its landmark (or its id); a few are misread (they name another class
or id, or come from no landmark at all), within the outlier allowance. The
measurements go through the readers (map YAML document, bearings CSV) and the
constraints builder; the checker's own candidate matrix is made here from the
labels, without the library.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localizer.bearings.constraints import BearingConstraints
from localizer.bearings.guaranteed import SetOptions, pave_bearings
from localizer.bearings.sethypotheses import find_set_hypotheses
from localizer.io.bearingsfile import parse_bearings
from localizer.io.mapfile import map_from_dict
from tests.support.bearingcheck import assert_paving_sound, explained

OFFSETS = (0.0, 0.0, 1000.0, -25000.0)
CLASSES = ["A"] * 6 + ["B"] * 4 + ["", ""]


def _layout(rng: np.random.Generator, size: float, off: float) -> tuple[list[str], np.ndarray, list[str]]:
    ids = [f"L{k}" for k in range(len(CLASSES))]
    return ids, rng.uniform(0, size, (len(CLASSES), 2)) + off, list(CLASSES)


def _allowed(labels: list[str], ids: list[str], classes: list[str]) -> np.ndarray:
    """``(N, K)`` which landmarks a label allows: its id, or every landmark of its class."""
    return np.array(
        [
            [lab == lid or (cls != "" and lab == cls) for lid, cls in zip(ids, classes, strict=True)]
            for lab in labels
        ]
    )


def _through_readers(ids, lm, classes, labels, beta, delta) -> BearingConstraints:
    doc = {
        "landmarks": [
            {"id": lid, "x": float(p[0]), "y": float(p[1]), **({"class": c} if c else {})}
            for lid, p, c in zip(ids, lm, classes, strict=True)
        ]
    }
    m = map_from_dict(doc, "m.yaml")
    text = "landmark,bearing_rad\n" + "".join(
        f"{lab},{float(b)!r}\n" for lab, b in zip(labels, beta, strict=True)
    )
    obs = parse_bearings(text, "b.csv", m.landmark_ids, classes=m.class_members())
    return BearingConstraints.build(m.landmarks, obs.bearings[0], delta, candidate_sets=obs.candidate_sets(0))


def _problem(seed: int, generous: bool = False):
    """A random problem; ``generous`` bounds (6–10°) make inside boxes likely at a coarse precision."""
    rng = np.random.default_rng(seed)
    off = float(OFFSETS[seed % len(OFFSETS)])
    size = float(rng.uniform(8, 20))
    ids, lm, classes = _layout(rng, size, off)
    pose = np.array([*(rng.uniform(0.2 * size, 0.8 * size, 2) + off), rng.uniform(0, 2 * math.pi)])
    delta = math.radians(float(rng.uniform(6.0, 10.0) if generous else rng.uniform(1.0, 5.0)))
    seen = np.flatnonzero(rng.random(len(ids)) < 0.8)
    true_bearing = np.arctan2(lm[seen, 1] - pose[1], lm[seen, 0] - pose[0]) - pose[2]
    beta = list(true_bearing + rng.uniform(-0.999, 0.999, len(seen)) * delta)
    labels = [classes[k] or ids[k] for k in seen]
    bad = int(rng.integers(0, 3))
    for j in rng.choice(len(seen), size=min(bad, len(seen)), replace=False):
        # A misread: the label names a class or id that the true landmark is not.
        k = seen[j]
        # An id already read in the scan would be refused by the reader (seen twice).
        options = ["A", "B", *(lid for lid in ("L10", "L11") if lid not in labels)]
        wrong = [lab for lab in options if lab != classes[k] and lab != ids[k]]
        labels[j] = str(rng.choice(wrong))
    if rng.random() < 0.5:  # and a return from something that is no landmark
        beta.append(float(rng.uniform(-math.pi, math.pi)))
        labels.append("A")
        bad += 1
    c = _through_readers(ids, lm, classes, labels, np.array(beta), delta)
    allowed = _allowed(labels, ids, classes)
    n_o = bad + int(rng.integers(0, 2))
    margin = 0.3 * size
    domain = np.array(
        [off - margin, off + size + margin, off - margin, off + size + margin, 0.0, 2 * math.pi]
    )
    return c, allowed, pose, n_o, domain


def _count(c: BearingConstraints, allowed: np.ndarray, pose: np.ndarray, slack: float) -> int:
    return int(explained(pose, c.landmarks, c.bearings, c.bearing_error, allowed, slack=slack).sum())


@pytest.mark.parametrize(
    ("seed", "generous"), [(s, False) for s in range(14)] + [(s, True) for s in range(14, 22)]
)
def test_truth_covered_and_inside_feasible_with_classes(seed: int, generous: bool) -> None:
    c, allowed, pose, n_o, domain = _problem(seed, generous)
    # The readers gave each bearing exactly the landmarks its label allows.
    assert (c.candidates == allowed).all()
    eps = 0.1 if generous else 0.2
    pav = pave_bearings(
        c, domain, SetOptions(eps=eps, eps_theta=math.radians(3), outliers=n_o, max_boxes=400_000)
    )
    need = len(c) - n_o
    assert _count(c, allowed, pose, 1e-9) >= need  # the truth is feasible, by the checker too
    assert pav.contains(pose)[0], "the true pose is outside inside ∪ boundary"
    rng = np.random.default_rng(500 + seed)
    assert_paving_sound(pav, pose, lambda q, slack: _count(c, allowed, q, slack), need, rng)


def test_the_generous_problems_do_have_inside_boxes_to_check() -> None:
    """Without inside boxes the soundness check above would check nothing."""
    with_inside = 0
    for seed in range(14, 22):
        c, _, _, n_o, domain = _problem(seed, generous=True)
        opts = SetOptions(eps=0.1, eps_theta=math.radians(3), outliers=n_o, max_boxes=400_000)
        with_inside += bool(pave_bearings(c, domain, opts).inside.any())
    assert with_inside >= 4


@pytest.mark.parametrize("seed", range(6))
def test_matching_names_a_landmark_of_the_class_that_explains_the_bearing(seed: int) -> None:
    c, allowed, _, n_o, domain = _problem(seed)
    pav = pave_bearings(c, domain, SetOptions(eps=0.1, eps_theta=math.radians(2), outliers=n_o))
    hyps, _ = find_set_hypotheses(pav, c, n_o)
    assert hyps
    for h in hyps:
        if not h.pose_feasible:
            continue
        for i, k in enumerate(h.landmark):
            if k < 0:
                continue
            assert allowed[i, k], f"bearing {i} matched to landmark {k}, not of its class"
            only = np.zeros_like(allowed)
            only[i, k] = True
            assert explained(h.pose, c.landmarks, c.bearings, c.bearing_error, only, slack=1e-9)[i]


def _square_of_reflectors(offset: float = 0.0):
    ids = ["R1", "R2", "R3", "R4"]
    lm = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]) + offset
    return ids, lm, ["reflector"] * 4


def _rotations(pose: np.ndarray, centre: np.ndarray) -> list[np.ndarray]:
    out = []
    for q in range(4):
        a = q * math.pi / 2
        d = pose[:2] - centre
        xy = centre + np.array(
            [math.cos(a) * d[0] - math.sin(a) * d[1], math.sin(a) * d[0] + math.cos(a) * d[1]]
        )
        out.append(np.array([xy[0], xy[1], (pose[2] + a) % (2 * math.pi)]))
    return out


def test_a_symmetric_layout_of_one_class_gives_one_hypothesis_per_symmetry() -> None:
    ids, lm, classes = _square_of_reflectors()
    pose = np.array([3.0, 2.0, 0.4])
    beta = np.arctan2(lm[:, 1] - pose[1], lm[:, 0] - pose[0]) - pose[2]
    c = _through_readers(ids, lm, classes, ["reflector"] * 4, beta, math.radians(1.0))
    domain = np.array([-2.0, 12.0, -2.0, 12.0, 0.0, 2 * math.pi])
    pav = pave_bearings(c, domain, SetOptions(eps=0.1, eps_theta=math.radians(1)))
    hyps, labels = find_set_hypotheses(pav, c, 0)
    images = _rotations(pose, np.array([5.0, 5.0]))
    allowed = np.ones((4, 4), dtype=bool)
    for q in images:  # the quarter-turn images are feasible by the checker, and covered
        assert _count(c, allowed, q, 1e-9) == 4
    assert pav.contains(np.array(images)).all()
    # Each image lies in a hypothesis of its own.
    which = set()
    for q in images:
        hit = np.flatnonzero(
            (pav.boxes[:, 0] <= q[0])
            & (q[0] <= pav.boxes[:, 1])
            & (pav.boxes[:, 2] <= q[1])
            & (q[1] <= pav.boxes[:, 3])
            & (pav.boxes[:, 4] <= q[2])
            & (q[2] <= pav.boxes[:, 5])
        )
        which.add(int(labels[hit[0]]))
    assert len(which) == 4 and len(hyps) >= 4


def test_a_map_of_one_class_is_the_anonymous_mode_for_that_class() -> None:
    ids, lm, classes = _square_of_reflectors(offset=1000.0)
    pose = np.array([1003.0, 1002.0, 0.4])
    beta = np.arctan2(lm[:, 1] - pose[1], lm[:, 0] - pose[0]) - pose[2] + np.radians([0.3, -0.2, 0.5, 0.1])
    c = _through_readers(ids, lm, classes, ["reflector"] * 4, beta, math.radians(1.0))
    anon = BearingConstraints.build(lm, beta, math.radians(1.0))  # no association at all
    domain = np.array([998.0, 1012.0, 998.0, 1012.0, 0.0, 2 * math.pi])
    opts = SetOptions(eps=0.2, eps_theta=math.radians(2))
    a, b = pave_bearings(c, domain, opts), pave_bearings(anon, domain, opts)
    assert np.array_equal(a.boxes, b.boxes) and np.array_equal(a.inside, b.inside)
