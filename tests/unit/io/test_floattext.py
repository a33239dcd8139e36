"""The paving's floats as text: the compiled formatter writes what ``repr`` writes, character for
character, and the rows are the same with it or without it."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from localizer.io import floattext

COMPILED = floattext._compiled() is not None
needs_compiled = pytest.mark.skipif(not COMPILED, reason="the _floattext extension is not built")


def _doubles(rng: np.random.Generator, n: int) -> np.ndarray:
    """Doubles of every kind: random bit patterns (every exponent, subnormals), short decimals,
    integers, small mantissas at any exponent (ties and trailing zeros), decimal powers and their
    neighbours, the edges of repr's plain notation."""
    bits = rng.integers(0, 2**63, n, dtype=np.int64).view(np.float64)
    bits = bits[np.isfinite(bits)]
    decimals = np.round(rng.uniform(-1e3, 1e3, n), rng.integers(0, 9))
    integers = rng.integers(-(2**53), 2**53, n).astype(float)
    with np.errstate(over="ignore"):
        small = np.ldexp(rng.integers(1, 2**12, n).astype(float), rng.integers(-1074, 1000, n))
    powers = np.array([float(f"{m}e{e}") for m in (1, 2, 5, 9, 17, 99) for e in range(-325, 309)])
    edges = np.array(
        [
            0.0,
            -0.0,
            np.inf,
            -np.inf,
            np.nan,
            5e-324,
            2.2250738585072014e-308,
            1.7976931348623157e308,
            1e16,
            1e15,
            9999999999999998.0,
            1e-4,
            1e-5,
            0.1 + 0.2,
            2.0**53,
            2.0**54 + 2,
        ]
    )
    near = np.concatenate([np.nextafter(powers, np.inf), np.nextafter(powers, -np.inf)])
    x = np.concatenate([bits, -bits, decimals, integers, small[np.isfinite(small)], powers, near, edges])
    return x


@needs_compiled
@pytest.mark.parametrize("seed", range(4))
def test_each_double_is_written_as_repr_writes_it(seed: int) -> None:
    x = _doubles(np.random.default_rng(seed), 250_000)
    got = floattext.float_lines(x).split("\n")
    assert got.pop() == ""
    wrong = [(g, w) for g, w in zip(got, map(repr, x.tolist()), strict=True) if g != w]
    assert not wrong, wrong[:5]


@needs_compiled
@settings(max_examples=500, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True))
def test_any_float_reads_back(x: float) -> None:
    text = floattext.float_lines(np.array([x]))
    assert text == repr(x) + "\n"
    back = float(text)
    assert back == x or (back != back and x != x)
    if back == x:
        assert np.array(back).tobytes() == np.array(x).tobytes()  # the sign of a zero too


def _rows(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    boxes = _doubles(rng, n)[: 6 * n]
    boxes = rng.permutation(np.resize(boxes, 6 * n)).reshape(n, 6)
    return boxes, rng.random(n) < 0.5, rng.integers(-3, 2000, n)


@needs_compiled
@pytest.mark.parametrize("seed", range(3))
def test_rows_are_the_same_with_and_without_the_extension(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    boxes, inside, labels = _rows(np.random.default_rng(seed), 3000)
    csv_suffix, json_suffix = [("", ""), (",scan 7", ', "scan 7"'), (",é→", ', "\\u00e9"')][seed]

    def rows() -> tuple[str, str]:
        return (
            floattext.csv_rows(boxes, inside, labels, csv_suffix),
            floattext.json_rows(boxes, inside, labels, json_suffix),
        )

    fast = rows()
    monkeypatch.setattr(floattext, "_compiled", lambda: None)
    assert fast == rows()


def test_json_rows_are_strict_json() -> None:
    boxes = np.array([[0.5, np.inf, -np.inf, np.nan, -0.0, 1e300], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]])
    rows = json.loads("[" + floattext.json_rows(boxes, np.array([True, False]), np.array([0, 7])) + "]")
    assert rows == [
        [0.5, None, None, None, -0.0, 1e300, "inside", 0],
        [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, "boundary", 7],
    ]


def test_csv_rows_keep_every_bit() -> None:
    boxes, inside, labels = _rows(np.random.default_rng(9), 2000)
    lines = floattext.csv_rows(boxes, inside, labels).splitlines()
    back = np.array([[float(v) for v in line.split(",")[:6]] for line in lines])
    same = (back == boxes) | (np.isnan(back) & np.isnan(boxes))
    assert same.all()
    assert np.array_equal(np.signbit(back), np.signbit(boxes))
    assert [line.split(",")[6] == "inside" for line in lines] == inside.tolist()
    assert [int(line.split(",")[7]) for line in lines] == labels.tolist()
