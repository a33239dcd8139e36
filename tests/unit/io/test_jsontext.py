"""The layout of summaries: indented blocks, and a flat list or object on one line."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from localizer.io.jsontext import to_json

FINITE = st.floats(allow_nan=False, allow_infinity=False)
SCALARS = st.none() | st.booleans() | st.integers() | FINITE | st.text(max_size=6)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=4),
    max_leaves=25,
)


def _flat(value: object) -> bool:
    items = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
    return not any(isinstance(v, (dict, list)) for v in items)


@settings(max_examples=200, deadline=None)
@given(doc=VALUES, indent=st.sampled_from([1, 2, 4]))
def test_every_line_is_a_flat_value_or_opens_or_closes_a_block(doc: object, indent: int) -> None:
    text = to_json(doc, indent=indent)
    assert json.loads(text) == json.loads(json.dumps(doc))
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
