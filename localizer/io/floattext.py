"""A paving's rows as text: every float as ``repr`` writes it, millions at a time.

``repr`` of a float (the shortest decimal that reads back as the same double)
costs about 0.4 µs in CPython, most of the time of writing a large paving.
The compiled formatter (``_floattext.c``, Ryu's algorithm) writes the same
characters eight to ten times faster; without the extension the rows are
written by ``repr`` itself. Either way the text is the same.

Examples
--------
>>> import numpy as np
>>> boxes = np.array([[0.1, 0.30000000000000004, -2.0, 1e-05, 0.0, 6.283185307179586]])
>>> print(csv_rows(boxes, np.array([True]), np.array([3])), end="")
0.1,0.30000000000000004,-2.0,1e-05,0.0,6.283185307179586,inside,3
>>> json_rows(np.tile(boxes[:, :2], 3), np.array([False]), np.array([0]))
'[0.1, 0.30000000000000004, 0.1, 0.30000000000000004, 0.1, 0.30000000000000004, "boundary", 0]'
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from localizer.core.compiled import compiled_function

#: The columns of a paving's rows.
BOX_COLUMNS = ("x_lo", "x_hi", "y_lo", "y_hi", "theta_lo", "theta_hi", "status", "component")

#: Bits kept of 5^i and of 2^j / 5^i in the formatter's tables (Ryu's choice for doubles), and
#: the sizes that cover every double's exponent.
_BITS = 125
_INVERSE_SIZE, _POWER_SIZE = 342, 326


def _split(values: list[int]) -> bytes:
    """128-bit integers as (low, high) uint64 pairs."""
    mask = (1 << 64) - 1
    return np.array([[v & mask, v >> 64] for v in values], dtype=np.uint64).tobytes()


def _tables() -> tuple[bytes, bytes]:
    """Ryu's tables: ``⌊2^j / 5^i⌋ + 1`` (``j``: the bits of ``5^i``, − 1, + 125), and the top
    125 bits of ``5^i`` (the C side checks their sizes)."""
    inverse, power = [], []
    for i in range(_INVERSE_SIZE):
        p = 5**i
        inverse.append((1 << (p.bit_length() - 1 + _BITS)) // p + 1)
    for i in range(_POWER_SIZE):
        p = 5**i
        shift = p.bit_length() - _BITS
        power.append(p >> shift if shift >= 0 else p << -shift)
    return _split(inverse), _split(power)


@dataclass(frozen=True)
class _Formatter:
    """The compiled formatter's functions."""

    box_rows: Callable[..., str]  # (boxes, inside, labels, json, suffix)
    reprs: Callable[[np.ndarray], str]


@cache
def _compiled() -> _Formatter | None:
    """The compiled formatter, its tables set; ``None`` when it was not built."""
    set_tables, box_rows, reprs = (
        compiled_function("localizer.io._floattext", name) for name in ("set_tables", "box_rows", "reprs")
    )
    if set_tables is None or box_rows is None or reprs is None:
        return None
    set_tables(*_tables())
    return _Formatter(box_rows, reprs)


def csv_rows(boxes: np.ndarray, inside: np.ndarray, labels: np.ndarray, suffix: str = "") -> str:
    """``x_lo,x_hi,y_lo,y_hi,theta_lo,theta_hi,status,component`` lines, one per box, each ending
    in ``suffix`` (more columns, written as given)."""
    fast = _compiled()
    if fast is not None:
        return fast.box_rows(boxes, inside, labels, False, suffix)
    return "".join(
        f"{b[0]!r},{b[1]!r},{b[2]!r},{b[3]!r},{b[4]!r},{b[5]!r},{s},{c}{suffix}\n"
        for b, s, c in _plain_rows(boxes, inside, labels)
    )


def json_rows(boxes: np.ndarray, inside: np.ndarray, labels: np.ndarray, suffix: str = "") -> str:
    """``[x_lo, ..., theta_hi, "status", component]`` per box, joined by ``", "``; a bound that
    is not finite as ``null``; ``suffix`` (JSON text, ``', "s1"'``) ends each row."""
    fast = _compiled()
    if fast is not None:
        return fast.box_rows(boxes, inside, labels, True, suffix)
    return ", ".join(
        "[" + "".join(f"{v!r}, " if math.isfinite(v) else "null, " for v in b) + f'"{s}", {c}{suffix}]'
        for b, s, c in _plain_rows(boxes, inside, labels)
    )


def _plain_rows(boxes: np.ndarray, inside: np.ndarray, labels: np.ndarray) -> zip:
    """Bounds, status and label of each box as Python values."""
    status = np.where(inside, "inside", "boundary").tolist()
    return zip(np.asarray(boxes, dtype=float).tolist(), status, np.asarray(labels).tolist(), strict=True)


def json_document(columns: Sequence[str], rows: Iterable[str]) -> Iterator[str]:
    """``{"columns": [...], "boxes": [...]}`` around row texts of :func:`json_rows` (empty ones
    skipped), in pieces: the text ``json.dumps`` gives the same document."""
    yield '{"columns": ' + json.dumps(list(columns)) + ', "boxes": ['
    sep = ""
    for text in rows:
        if text:
            yield sep + text
            sep = ", "
    yield "]}\n"


def float_lines(values: np.ndarray) -> str:
    """``repr`` of each float, one per line (the compiled formatter's own, where it is built)."""
    fast = _compiled()
    if fast is not None:
        return fast.reprs(np.ascontiguousarray(values, dtype=float))
    return "".join(f"{v!r}\n" for v in np.asarray(values, dtype=float).tolist())
