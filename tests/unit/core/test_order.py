"""The rows' lexicographic order: the compiled sort against numpy's lexsort."""

from __future__ import annotations

import numpy as np
import pytest

from localizer.core import order
from localizer.core.compiled import compiled_function
from localizer.ranges.paving import Paving, sorted_paving

compiled = pytest.mark.skipif(
    compiled_function("localizer.core._order", "lex_order") is None, reason="localizer.core._order not built"
)


def _tied_rows(rng: np.random.Generator, k: int, cols: int) -> np.ndarray:
    """Rows drawn from a few values per column (most rows share their first columns with others),
    with signed zeros, infinities and NaN among them."""
    values = np.array([-np.inf, -1.5, -0.0, 0.0, 0.25, 1e-300, 3.0, np.inf, np.nan])
    return values[rng.integers(0, len(values), size=(k, cols))]


@compiled
@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("k", [1, 2, 17, 1000, 70_001])
def test_the_compiled_order_is_numpys_lexsort(k: int, threads: int) -> None:
    rng = np.random.default_rng(k + threads)
    for cols in (1, 3, 6):
        rows = _tied_rows(rng, k, cols)
        assert np.array_equal(order.lex_order(rows, threads), np.lexsort(rows.T[::-1]))
        # Distinct values too (no ties: the order of the first column alone).
        rows = rng.normal(size=(k, cols))
        assert np.array_equal(order.lex_order(rows, threads), np.lexsort(rows.T[::-1]))


@compiled
def test_sorted_input_keeps_its_order_and_equal_rows_their_indices() -> None:
    rows = np.repeat(np.array([[0.0, 1.0], [0.0, 2.0], [1.0, 0.0]]), 50_000, axis=0)
    assert np.array_equal(order.lex_order(rows, 2), np.arange(len(rows)))
    assert np.array_equal(order.lex_order(rows[::-1].copy(), 2), np.lexsort(rows[::-1].T[::-1]))


def test_without_the_extension_numpy_gives_the_order(monkeypatch: pytest.MonkeyPatch) -> None:
    rows = _tied_rows(np.random.default_rng(5), 500, 6)
    monkeypatch.setattr(order, "compiled_function", lambda module, name: None)
    assert np.array_equal(order.lex_order(rows), np.lexsort(rows.T[::-1]))


def test_other_shapes_and_types() -> None:
    assert order.lex_order(np.zeros((0, 6))).tolist() == []
    assert order.lex_order(np.zeros((3, 0))).tolist() == [0, 1, 2]
    big = np.array([[2**60 + 1], [2**60]], dtype=np.int64)  # not exact as doubles: numpy sorts them
    assert order.lex_order(big).tolist() == [1, 0]
    strided = _tied_rows(np.random.default_rng(2), 300, 12)[:, ::2]
    assert np.array_equal(order.lex_order(strided), np.lexsort(strided.T[::-1]))
    with pytest.raises(ValueError, match="2-D"):
        order.lex_order(np.zeros(4))


def test_a_sorted_paving_has_the_same_boxes_in_order() -> None:
    rng = np.random.default_rng(9)
    corners = rng.integers(0, 4, size=(2000, 3, 2)).astype(float)
    boxes = np.sort(corners, axis=2).reshape(2000, 6)
    inside = rng.random(2000) < 0.3
    pav = sorted_paving(Paving(boxes, inside, np.array([0, 4, 0, 4, 0, 4.0]), False), threads=2)
    want = np.lexsort(boxes.T[::-1])
    assert np.array_equal(pav.boxes, boxes[want]) and np.array_equal(pav.inside, inside[want])
