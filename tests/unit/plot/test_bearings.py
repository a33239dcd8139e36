"""The bearings plot: the legend beside the map, a zoom on the one estimate with its ellipse,
the truth in its own colour, outlier rays labelled with the landmark they claimed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localizer.bearings.robust import solve_robust_batch
from localizer.io.bearingsfile import parse_bearings
from localizer.io.load import load_map
from localizer.plot.bearings import bearings_svg, ellipse_scale, landmark_names
from localizer.plot.common import TRUTH_COLOR
from tests.support.paths import MAPS
from tests.unit.plot import svgtree

POSE = (3.5, 2.5, math.radians(30.0))


@pytest.fixture(scope="module")
def room():
    return load_map(str(MAPS / "landmarks.yaml"))


def _csv(m, swap: tuple[str, str] | None = None) -> str:
    """Exact bearings from POSE to every landmark; ``swap`` gives the first's bearing the second's id."""
    x, y, t = POSE
    rows = ["landmark,bearing_deg,sigma_deg"]
    for lid, (lx, ly) in zip(m.landmark_ids, m.landmarks, strict=True):
        name = swap[1] if swap and lid == swap[0] else swap[0] if swap and lid == swap[1] else lid
        rows.append(f"{name},{math.degrees(math.atan2(ly - y, lx - x) - t)},0.5")
    return "\n".join(rows) + "\n"


def _solve(m, text: str, outliers: int):
    obs = parse_bearings(text, "test.csv", m.landmark_ids)
    pos = obs.landmark_positions(m)
    batch = solve_robust_batch(pos, obs.bearings, obs.mask, obs.sigmas, "shimshoni", outliers)
    return [(batch.scan(i), pos[i][obs.mask[i]], obs.bearings[i][obs.mask[i]]) for i in range(len(batch))]


def test_legend_off_the_map_and_zoom_on_the_estimate(room) -> None:
    text = bearings_svg(room, _solve(room, _csv(room), 0), truth=POSE, title="room")
    tree = svgtree.groups(svgtree.parse(text))
    legend = svgtree.extent_of_paths([tree["legend"]])
    assert not svgtree.overlaps(legend, svgtree.frame(tree["map"]))
    assert "truth" in svgtree.texts(tree["legend"])
    assert "zoom" in tree and "zoom-scale" in tree
    assert TRUTH_COLOR in text.lower()


def test_outlier_rays_name_the_landmark_they_claimed(room) -> None:
    # The bearing towards L2 is reported as L5's, and L5's as L2's: two wrong identifications.
    items = _solve(room, _csv(room, ("L2", "L5")), 2)
    sol = items[0][0]
    assert int(np.sum(~sol.inliers)) == 2
    tree = svgtree.groups(svgtree.parse(bearings_svg(room, items)))
    labels = {gid: svgtree.texts(g) for gid, g in tree.items() if gid.startswith("outlier-label-")}
    assert labels == {"outlier-label-L2": ["claimed L2"], "outlier-label-L5": ["claimed L5"]}


def test_several_scans_scale_their_ellipses_and_say_so(room) -> None:
    one = _csv(room)
    body = one.splitlines()[1:]
    text = "scan,landmark,bearing_deg,sigma_deg\n" + "".join(f"{s},{row}\n" for s in (1, 2) for row in body)
    tree = svgtree.groups(svgtree.parse(bearings_svg(room, _solve(room, text, 0))))
    legend = " ".join(svgtree.texts(tree["legend"]))
    assert "95 % position ellipse, drawn ×" in legend
    assert "zoom" not in tree


def test_deterministic(room) -> None:
    items = _solve(room, _csv(room), 0)
    assert bearings_svg(room, items, truth=POSE) == bearings_svg(room, items, truth=POSE)


def test_landmark_names_and_scale(room) -> None:
    assert landmark_names(room, room.landmarks[[2, 0]]) == [room.landmark_ids[2], room.landmark_ids[0]]
    assert landmark_names(room, np.array([[-100.0, -100.0]])) == ["?"]
    assert ellipse_scale([0.001], 12.0) >= 100.0
    assert ellipse_scale([5.0], 12.0) == 1.0
