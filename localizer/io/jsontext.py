"""JSON text of results: strict, deterministic, readable, and fast where it is large.

A summary is indented two spaces per level, as ``json.dumps(indent=2)`` would
write it, except that a list or object holding only numbers, strings, booleans
and nulls is written on one line (``"pose": {"x": 1.0, "y": 2.0, "theta":
0.5}``). Those one-line parts are most of a large summary (a hypothesis'
matching per beam, bounds, poses) and are written by the C encoder of the
standard library in one call each: the indented encoder of the standard
library is pure Python, value by value, and took a second on a summary of 800
hypotheses.

Examples
--------
>>> print(to_json({"pose": {"x": 1.0, "y": 2}, "boxes": [[0, 1], [2, 3]], "empty": []}), end="")
{
  "pose": {"x": 1.0, "y": 2},
  "boxes": [
    [0, 1],
    [2, 3]
  ],
  "empty": []
}
"""

from __future__ import annotations

import json
import math
from json.encoder import c_make_encoder, encode_basestring_ascii
from typing import Any

#: The types written as they are (after :func:`clean_json`, no other value is left).
_SCALARS = frozenset({str, int, float, bool, type(None)})
#: One line, ``", "`` and ``": "`` between items: the C encoder (it is used when there is no indent).
_STANDARD = json.JSONEncoder(separators=(", ", ": "), allow_nan=False)
if c_make_encoder is not None:
    # The encoder that JSONEncoder.encode builds on every call, built once (half its cost on a
    # small object); no circular-reference markers, which nothing cleaned can need.
    _C_one_line = c_make_encoder(
        None, _STANDARD.default, encode_basestring_ascii, None, ": ", ", ", False, False, False
    )

    def _one_line(value: Any) -> str:
        return "".join(_C_one_line(value, 0))
else:  # pragma: no cover (CPython always has the C encoder)
    _one_line = _STANDARD.encode


def clean_json(value: Any) -> Any:
    """Make ``value`` JSON-safe: numpy scalars to Python, non-finite floats to ``None``."""
    kind = type(value)
    if kind is str or kind is int or kind is bool or value is None:
        return value
    if kind is float:
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): clean_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_json(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return clean_json(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value


def _flat(items: Any) -> bool:
    return _SCALARS.issuperset(map(type, items))


def _write(value: Any, pad: str, step: str, out: list[str]) -> None:
    """Append the text of a cleaned ``value``, its lines indented by ``pad``, to ``out``."""
    is_dict = type(value) is dict
    if not (is_dict or type(value) is list) or _flat(value.values() if is_dict else value):
        out.append(_one_line(value))
        return
    inner = "\n" + pad + step
    items = ((_one_line(k) + ": ", v) for k, v in value.items()) if is_dict else (("", v) for v in value)
    out.append("{" if is_dict else "[")
    sep = inner
    for prefix, item in items:
        out.append(sep + prefix)
        _write(item, pad + step, step, out)
        sep = "," + inner
    out.append("\n" + pad + ("}" if is_dict else "]"))


def to_json(value: Any, indent: int | None = 2) -> str:
    """Strict JSON text with a trailing newline: NaN and infinities as null, keys in insertion order.

    ``indent=None`` gives one line (JSON Lines); otherwise the layout above,
    ``indent`` spaces per level.
    """
    clean = clean_json(value)
    if indent is None:
        return json.dumps(clean, allow_nan=False) + "\n"
    out: list[str] = []
    _write(clean, "", " " * indent, out)
    return "".join(out) + "\n"
