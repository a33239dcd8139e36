"""The sivia plot: an overview with numbered hypotheses and the legend outside, one panel per
hypothesis shown (with its zoom when its boxes are small), deterministic."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from localizer.core.scan import BeamDefaults
from localizer.io.load import load_map, load_scan
from localizer.plot import paving
from localizer.plot.paving import MAX_NUMBERED, MAX_PANELS, label_groups, localization_svg
from localizer.ranges.pipeline import RangeLocalization, localize_ranges
from tests.support.paths import DATASETS, MAPS
from tests.unit.plot import svgtree

TRUTH = (1.0, 1.2, np.radians(20.0))


@pytest.fixture(scope="module")
def corridors() -> tuple[RangeLocalization, object, object]:
    m = load_map(str(MAPS / "two-corridors-equal.yaml"))
    scan = load_scan(str(DATASETS / "two-corridors-equal.csv"), BeamDefaults())
    return localize_ranges(m, scan), m, scan


def _numbers(tree: dict) -> list[int]:
    found = []
    for gid, g in tree.items():
        if gid.startswith("hyp-label-"):
            for text in svgtree.texts(g):
                found += [int(v) for v in re.findall(r"\d+", text)]
    return found


def test_one_panel_and_zoom_per_hypothesis(corridors) -> None:
    result, m, scan = corridors
    assert len(result.hypotheses) == 2
    tree = svgtree.groups(svgtree.parse(localization_svg(result, m, scan, TRUTH)))
    panels = sorted(g for g in tree if g.startswith("panel-"))
    assert panels == ["panel-0", "panel-1"]
    for k in range(2):
        # A corridor hypothesis is centimetres wide in a metres-wide panel: it gets a zoom, inside its panel.
        assert any(g.get("id") == f"zoom-{k}" for g in tree[f"panel-{k}"].iter())
        title = " ".join(svgtree.texts(tree[f"panel-{k}"]))
        assert f"hypothesis {k}:" in title and "m²·rad" in title and "outlier" in title


def test_every_hypothesis_numbered_and_legend_outside(corridors) -> None:
    result, m, scan = corridors
    tree = svgtree.groups(svgtree.parse(localization_svg(result, m, scan, TRUTH)))
    assert sorted(_numbers(tree)) == [0, 1]
    legend = svgtree.extent_of_paths([tree["legend"]])
    assert not svgtree.overlaps(legend, svgtree.frame(tree["overview"]))
    assert "truth" in svgtree.texts(tree["legend"])


def test_many_hypotheses_largest_few_get_panels(corridors) -> None:
    result, m, scan = corridors
    # Forty hypotheses at distinct places (shifted copies): the plot only reads them.
    many = [
        replace(h, pose=h.pose + np.array([0.07 * k, 0.0, 0.0])) for k in range(20) for h in result.hypotheses
    ]
    big = replace(result, hypotheses=many)
    tree = svgtree.groups(svgtree.parse(localization_svg(big, m, scan)))
    assert len([g for g in tree if g.startswith("panel-")]) == MAX_PANELS
    assert sorted(_numbers(tree)) == list(range(MAX_NUMBERED))
    assert f"{40 - MAX_NUMBERED} smaller hypotheses not numbered" in svgtree.texts(tree["legend"])


def test_empty_paving_draws_the_overview_alone(corridors) -> None:
    result, m, scan = corridors
    pav = result.paving
    empty = replace(
        result,
        paving=replace(pav, boxes=pav.boxes[:0], inside=pav.inside[:0]),
        hypotheses=[],
        labels=result.labels[:0],
    )
    tree = svgtree.groups(svgtree.parse(localization_svg(empty, m, scan)))
    assert "overview" in tree and not [g for g in tree if g.startswith("panel-")]
    assert "0 hypotheses" in " ".join(svgtree.texts(tree["overview"]))


def test_many_beams_are_end_points_not_rays(corridors, monkeypatch) -> None:
    result, m, scan = corridors
    few = localization_svg(result, m, scan)
    monkeypatch.setattr(paving, "MAX_RAYS", len(scan) - 1)
    many = localization_svg(result, m, scan)
    # Rays and crown arcs are line collections; without them the panels hold fewer paths.
    assert many.count("<path") < few.count("<path")


def test_deterministic(corridors) -> None:
    result, m, scan = corridors
    assert localization_svg(result, m, scan, TRUTH) == localization_svg(result, m, scan, TRUTH)


def test_label_groups_merge_only_near_points() -> None:
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [0.02, 0.01], [3.0, 0.5]])
    assert label_groups(pts, 0.1) == [[0, 2], [1], [3]]
