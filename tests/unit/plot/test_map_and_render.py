"""``map show`` plot and :func:`render`: formats by suffix, deterministic bytes."""

from __future__ import annotations

import pytest

from localizer.errors import OptionError
from localizer.io.load import load_map
from localizer.plot.common import render
from localizer.plot.map import map_figure, map_svg
from tests.support.paths import MAPS
from tests.unit.plot import svgtree


@pytest.fixture(scope="module")
def hall():
    return load_map(str(MAPS / "hall.yaml"))


def test_map_svg_names_the_map_and_its_size(hall) -> None:
    tree = svgtree.groups(svgtree.parse(map_svg(hall)))
    title = " ".join(svgtree.texts(tree["map"]))
    assert "hall: 5 facets" in title and " m" in title


def test_map_figure_follows_the_map_shape(hall) -> None:
    import matplotlib.pyplot as plt

    fig = map_figure(hall)
    w, h = fig.get_size_inches()
    plt.close(fig)
    xmin, xmax, ymin, ymax = hall.bounds
    assert (h > w) == (ymax - ymin > xmax - xmin)


@pytest.mark.parametrize(("suffix", "head"), [(".svg", "<?xml"), (".png", b"\x89PNG"), (".PDF", b"%PDF")])
def test_render_by_suffix_is_deterministic(hall, suffix: str, head) -> None:
    first = render(map_figure(hall), suffix)
    assert first[: len(head)] == head
    assert render(map_figure(hall), suffix) == first


def test_render_refuses_other_suffixes(hall) -> None:
    with pytest.raises(OptionError, match="suffix"):
        render(map_figure(hall), ".jpg")
