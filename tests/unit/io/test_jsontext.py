"""The layout of summaries: indented blocks, and a flat list or object on one line."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from localizer.io.jsontext import clean_json, to_json

FINITE = st.floats(allow_nan=False, allow_infinity=False)
# Strings that hold the text between two rows of a list of objects or lists, as one line writes it.
TEXT = st.text(max_size=6) | st.sampled_from(["}, {", "], [", 'a"}, {"b', "\\"])
SCALARS = st.none() | st.booleans() | st.integers() | FINITE | TEXT
ROWS = st.lists(
    st.dictionaries(st.sampled_from("abc"), SCALARS, max_size=3), min_size=1, max_size=4
) | st.lists(st.lists(SCALARS, max_size=3), min_size=1, max_size=4)
VALUES = st.recursive(
    SCALARS | ROWS,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(TEXT, inner, max_size=4),
    max_leaves=25,
)
# What a summary may hold before it is cleaned: numpy numbers, tuples, non-finite floats, keys
# that are not strings.
RAW_SCALARS = (
    SCALARS
    | st.floats()
    | st.integers(-(2**40), 2**40).map(np.int64)
    | FINITE.map(np.float64)
    | st.booleans().map(np.bool_)
)
RAW = st.recursive(
    RAW_SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.lists(inner, max_size=3).map(tuple)
        | st.dictionaries(TEXT | st.integers() | st.booleans() | st.none(), inner, max_size=4)
    ),
    max_leaves=25,
)


def _flat(value: object) -> bool:
    items = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
    return not any(isinstance(v, (dict, list)) for v in items)


@settings(max_examples=300, deadline=None)
@given(doc=VALUES, indent=st.sampled_from([1, 2, 4]))
def test_every_line_is_a_flat_value_or_opens_or_closes_a_block(doc: object, indent: int) -> None:
    text = to_json(doc, indent=indent)
    assert json.loads(text) == json.loads(json.dumps(doc))
    _check_layout(text, indent)


@settings(max_examples=300, deadline=None)
@given(doc=RAW)
def test_a_value_to_clean_is_written_as_its_cleaned_form(doc: object) -> None:
    text = to_json(doc)
    assert text == to_json(clean_json(doc))
    assert json.loads(text) == json.loads(json.dumps(clean_json(doc), allow_nan=False))
    _check_layout(text, 2)


def _check_layout(text: str, indent: int) -> None:
    depth = 0
    for line in text.splitlines():
        body = line.lstrip(" ")
        if body.startswith(("}", "]")):
            depth -= 1
        assert len(line) - len(body) == indent * depth, line  # indented by depth
        body = body.rstrip(",")
        if body.endswith(("{", "[")):
            depth += 1
            continue
        if body in ("}", "]"):
            continue
        # "key": value or a value alone, the value complete and flat on this line
        value = json.loads("{" + body + "}") if body.startswith('"') and '": ' in body else None
        if value is not None and len(value) == 1:
            (value,) = value.values()
        else:
            value = json.loads(body)
        assert _flat(value), line
    assert depth == 0


def test_a_nested_block_is_indented_and_a_flat_one_is_on_one_line() -> None:
    doc = {"pose": {"x": 1.0, "y": -2}, "beams": [{"beam": 0, "facet": None}], "n": 3}
    assert to_json(doc) == (
        '{\n  "pose": {"x": 1.0, "y": -2},\n  "beams": [\n    {"beam": 0, "facet": null}\n  ],\n  "n": 3\n}\n'
    )
    assert to_json(doc, indent=None) == json.dumps(doc) + "\n"


def test_rows_whose_strings_hold_the_break_between_rows_stay_one_per_line() -> None:
    rows = [{"label": "a}, {b"}, {"label": "c"}]
    assert to_json({"rows": rows}) == '{\n  "rows": [\n    {"label": "a}, {b"},\n    {"label": "c"}\n  ]\n}\n'
    lists = [["x], [y"], [float("nan")]]
    assert to_json(lists) == '[\n  ["x], [y"],\n  [null]\n]\n'
