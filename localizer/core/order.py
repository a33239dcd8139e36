"""The lexicographic order of the rows of an array (a paving's canonical order).

``lex_order(rows)`` is ``np.lexsort(rows.T[::-1])``: rows ordered by their
first column, then the second, and so on, equal rows in index order, NaN
after every number. A paving is put in this order so that its boxes, and every
sum over them, do not depend on how the solver cut its work. The compiled
sort (``_order.c``, a merge sort of the row indices, on two threads for large
arrays) takes a third of numpy's time on a paving of 500,000 boxes; without
the extension numpy's ``lexsort`` runs. Either way the order is the same: a
stable sort's order is unique.

Examples
--------
>>> lex_order(np.array([[1.0, 2.0], [0.0, 5.0], [1.0, 1.0], [0.0, 5.0]])).tolist()
[1, 3, 2, 0]
"""

from __future__ import annotations

import numpy as np

from localizer.core.compiled import compiled_function


def lex_order(rows: np.ndarray, threads: int = 1) -> np.ndarray:
    """The indices ``(k,)`` that put the rows of ``rows`` ``(k, c)`` in lexicographic order.

    ``threads``: threads of the compiled sort (the order does not depend on it).
    """
    rows = np.asarray(rows)
    if rows.ndim != 2:
        raise ValueError("rows must be a 2-D array")
    if len(rows) == 0:
        return np.zeros(0, dtype=np.int64)
    if rows.shape[1] == 0:
        return np.arange(len(rows), dtype=np.int64)
    compiled = compiled_function("localizer.core._order", "lex_order")
    if compiled is None or rows.dtype != np.float64:
        return np.lexsort(rows.T[::-1])
    return compiled(np.ascontiguousarray(rows), threads)
