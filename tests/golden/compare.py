"""Compare a produced output with its recorded one, up to the last bits of its decimals.

libm's and numpy's loops (sin, cos, arctan, sums) pick their code by the CPU
they run on, and may differ in the last bit from one machine to the next; a
bound or a mean printed in full then differs in its last digits. Everything
else must be the same: the text between the numbers, the integers, and how
many numbers there are.
"""

from __future__ import annotations

import math
import re

# A decimal number as the outputs print them (JSON, CSV, repr): sign, digits, fraction, exponent.
NUMBER = re.compile(r"-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
#: Relative and absolute differences allowed between two decimals (1e-9 is millions of ulps,
#: far below any change of behaviour: those move results by 1e-6 and more, or change the text).
REL_TOL, ABS_TOL = 1e-9, 1e-12


def difference(expected: str, produced: str) -> str | None:
    """``None`` when the two texts agree up to rounding, else where they first differ.

    Examples
    --------
    >>> difference('{"x": 0.1, "n": 3}', '{"x": 0.10000000000000002, "n": 3}') is None
    True
    >>> print(difference('{"n": 3}', '{"n": 4}'))
    integer 3 != 4 after '{"n": '
    """
    a, b = NUMBER.split(expected), NUMBER.split(produced)
    na, nb = NUMBER.findall(expected), NUMBER.findall(produced)
    if len(na) != len(nb):
        return f"{len(na)} numbers recorded, {len(nb)} produced"
    for k, (ta, tb) in enumerate(zip(a, b, strict=True)):
        if ta != tb:
            return f"text {ta[-60:]!r} != {tb[-60:]!r}"
        if k == len(na):
            break
        x, y = na[k], nb[k]
        if x == y:
            continue
        if not any(c in x + y for c in ".eE"):
            return f"integer {x} != {y} after {ta[-40:]!r}"
        if not math.isclose(float(x), float(y), rel_tol=REL_TOL, abs_tol=ABS_TOL):
            return f"{x} != {y} after {ta[-40:]!r}"
    return None
