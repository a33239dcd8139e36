"""JSON text of results: strict, deterministic, readable, and fast where it is large.

A summary is indented two spaces per level, as ``json.dumps(indent=2)`` would
write it, except that a list or object holding only numbers, strings, booleans
and nulls is written on one line (``"pose": {"x": 1.0, "y": 2.0, "theta":
0.5}``). Those one-line parts are most of a large summary (a hypothesis'
matching per beam, bounds, poses) and are written by the C encoder of the
standard library, a list of such rows in one call: the indented encoder of
the standard library is pure Python, value by value, and took a second on a
summary of 800 hypotheses. Values are cleaned (:func:`clean_json`) only in the
containers that hold something to clean.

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
from itertools import chain
from json.encoder import c_make_encoder, encode_basestring_ascii
from typing import Any

#: The types written as they are (after :func:`clean_json`, no other value is left).
_SCALARS = frozenset({str, int, float, bool, type(None)})
#: What a container may hold to be written without cleaning first: scalars and containers.
_PLAIN = _SCALARS | {dict, list}
#: The type of every key written without cleaning (clean_json makes keys strings).
_KEYS = frozenset({str})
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


def _line(value: Any) -> str:
    """One line of a flat container of plain scalars, non-finite floats written as null."""
    try:
        return _one_line(value)
    except ValueError:  # NaN or an infinity (allow_nan=False): rare, so cleaned only then
        return _one_line(clean_json(value))


#: Between two rows of a list of flat objects or of flat lists, as the one-line encoder writes them.
_ROW_BREAK = {dict: "}, {", list: "], ["}


def _rows(value: list, inner: str, pad: str, out: list[str]) -> bool:
    """Append a list of flat objects (or of flat lists) of plain scalars, a row per line, in one
    encoder call; ``False`` (nothing appended) for any other list.

    The rows are found again in the one-line text by the break between two of them; a string
    holding that break would split a row, so then the count tells and the list is left to the
    caller.
    """
    kind = type(value[0])
    if kind not in _ROW_BREAK or not all(type(row) is kind for row in value):
        return False
    scalars = chain.from_iterable(map(dict.values, value)) if kind is dict else chain.from_iterable(value)
    if not _SCALARS.issuperset(map(type, scalars)):
        return False
    if kind is dict and not _KEYS.issuperset(map(type, chain.from_iterable(value))):
        return False
    try:
        text = _one_line(value)
    except ValueError:
        return False
    brk = _ROW_BREAK[kind]
    if text.count(brk) != len(value) - 1:
        return False
    out.append("[" + inner + text[1:-1].replace(brk, brk[0] + "," + inner + brk[-1]) + "\n" + pad + "]")
    return True


def _scalar(value: Any) -> str:
    """The text of a plain scalar as the one-line encoder writes it (non-finite floats: null)."""
    kind = type(value)
    if kind is str:
        return encode_basestring_ascii(value)
    if kind is float:
        return float.__repr__(value) if math.isfinite(value) else "null"
    if kind is int:
        return int.__repr__(value)
    return "null" if value is None else "true" if value else "false"


def _write(value: Any, pad: str, step: str, out: list[str]) -> None:
    """Append the text of the container ``value``, its lines indented by ``pad``, to ``out``: the
    text of ``clean_json(value)``, cleaning only the containers that hold something to clean."""
    is_dict = type(value) is dict
    items = value.values() if is_dict else value
    types = set(map(type, items))
    if not _PLAIN.issuperset(types) or (is_dict and not _KEYS.issuperset(map(type, value))):
        value = clean_json(value)
        items = value.values() if is_dict else value
        types = set(map(type, items))
    if _SCALARS.issuperset(types):
        out.append(_line(value))
        return
    inner = "\n" + pad + step
    if not is_dict and _rows(value, inner, pad, out):
        return
    keyed = (
        ((encode_basestring_ascii(k) + ": ", v) for k, v in value.items())
        if is_dict
        else (("", v) for v in value)
    )
    out.append("{" if is_dict else "[")
    sep = inner
    deeper = pad + step
    for prefix, item in keyed:
        if type(item) in _SCALARS:
            out.append(sep + prefix + _scalar(item))
        else:
            out.append(sep + prefix)
            _write(item, deeper, step, out)
        sep = "," + inner
    out.append("\n" + pad + ("}" if is_dict else "]"))


def to_json(value: Any, indent: int | None = 2) -> str:
    """Strict JSON text with a trailing newline: NaN and infinities as null, keys in insertion order.

    ``indent=None`` gives one line (JSON Lines); otherwise the layout above,
    ``indent`` spaces per level.
    """
    if indent is None:
        return json.dumps(clean_json(value), allow_nan=False) + "\n"
    if type(value) not in (dict, list):  # _write cleans the containers it is given
        value = clean_json(value)
        if type(value) not in (dict, list):
            return _one_line(value) + "\n"
    out: list[str] = []
    _write(value, "", " " * indent, out)
    return "".join(out) + "\n"
