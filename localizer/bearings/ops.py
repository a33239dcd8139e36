"""The two back ends of the per-scan algebra: numpy arrays for a batch, Python floats for one scan.

The bearing solvers write their algebra once, against :class:`Ops`. In
:data:`ARRAY_OPS` a per-scan value is a ``(B,)`` array and a per-bearing value
a ``(B, N)`` array; in :data:`SCALAR_OPS` a per-scan value is a Python float
(or bool) and a per-bearing value an ``(N,)`` array. The scalar back end exists
because numpy's cost per call dominates the closed forms of one scan.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from operator import itemgetter
from typing import Any, Protocol, TypeAlias

import numpy as np

from localizer.core.angles import TWO_PI, wrap_turn

#: A per-scan value: a Python float or bool (scalar back end), a ``(B,)`` array (batch).
PerScan: TypeAlias = Any
#: Per-bearing values set up for weighted sums (:meth:`Ops.features`, :meth:`Ops.gram_setup`).
Features: TypeAlias = Any

#: Picks the upper triangle, row-major, out of a flattened k×k matrix (the Gram sums).
_UPPER = {k: itemgetter(*(i * k + j for i in range(k) for j in range(i, k))) for k in (3, 4)}


class Ops(Protocol):
    """Element-wise and per-scan operations shared by both back ends."""

    #: ``True`` for the Python-float back end (where a branch must differ).
    scalar: bool

    def sqrt(self, x: PerScan) -> PerScan:
        """Square root (NaN for a negative argument)."""

    def cos(self, x: PerScan) -> PerScan:
        """Cosine."""

    def sin(self, x: PerScan) -> PerScan:
        """Sine."""

    def acos(self, x: PerScan) -> PerScan:
        """``arccos`` of ``x`` clipped to ``[−1, 1]``."""

    def atan2(self, y: PerScan, x: PerScan) -> PerScan:
        """Angle of ``(x, y)``."""

    def hypot(self, x: PerScan, y: PerScan) -> PerScan:
        """``√(x² + y²)``."""

    def where(self, c: PerScan, a: Any, b: Any) -> Any:
        """``a`` where ``c``, else ``b``."""

    def isfinite(self, x: PerScan) -> PerScan:
        """Neither infinite nor NaN."""

    def logical_not(self, c: PerScan) -> PerScan:
        """Negation of a mask."""

    def minimum(self, a: PerScan, b: PerScan) -> PerScan:
        """Smaller of the two."""

    def maximum(self, a: PerScan, b: PerScan) -> PerScan:
        """Larger of the two."""

    def div(self, a: PerScan, b: PerScan) -> PerScan:
        """``a / b`` with numpy's inf/NaN for a zero divisor."""

    def col(self, v: PerScan) -> Any:
        """``v`` shaped to broadcast against per-bearing values."""

    def features(self, arrays: list[np.ndarray]) -> Features:
        """Per-bearing arrays set up for :meth:`wsum`."""

    def wsum(self, w: np.ndarray, feats: Features) -> tuple[PerScan, ...]:
        """``Σ_k w_k a_k`` of each feature ``a``."""

    def gram_setup(self, rows: list[np.ndarray]) -> Features:
        """Per-bearing rows set up for :meth:`gram`."""

    def gram(self, w: np.ndarray, setup: Features) -> tuple[PerScan, ...]:
        """Upper triangle, row-major, of ``Σ_k w_k a_k a_kᵀ`` over the rows ``a``."""

    def dot(self, w: np.ndarray, a: np.ndarray) -> PerScan:
        """``Σ_k w_k a_k``."""

    def rowmin(self, a: np.ndarray) -> PerScan:
        """Smallest over the bearings."""

    def rowany(self, a: np.ndarray) -> PerScan:
        """Any over the bearings."""

    def rowsum(self, a: np.ndarray) -> PerScan:
        """Sum over the bearings."""

    def wrap_turn(self, theta: PerScan) -> PerScan:
        """``theta`` modulo ``2π``, in ``[0, 2π)``."""

    def stack(self, values: Sequence[PerScan]) -> np.ndarray:
        """Per-scan values side by side: ``(B, k)`` or ``(k,)``."""

    def blank(self, a: np.ndarray, c: PerScan) -> np.ndarray:
        """``a`` (one block per scan) with the scans in ``c`` set to NaN, in place."""

    def labels(self, names: PerScan) -> PerScan:
        """Per-scan names as the result holds them (object array, or ``str``)."""


class ArrayOps:
    """Per-scan values are ``(B,)`` arrays, per-bearing values ``(B, N)``."""

    scalar = False
    sqrt = staticmethod(np.sqrt)
    cos = staticmethod(np.cos)
    sin = staticmethod(np.sin)
    atan2 = staticmethod(np.arctan2)
    hypot = staticmethod(np.hypot)
    where = staticmethod(np.where)
    isfinite = staticmethod(np.isfinite)
    logical_not = staticmethod(np.logical_not)
    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    wrap_turn = staticmethod(wrap_turn)

    @staticmethod
    def acos(x: np.ndarray) -> np.ndarray:
        return np.arccos(np.clip(x, -1.0, 1.0))

    @staticmethod
    def div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return a / b

    @staticmethod
    def col(v: np.ndarray) -> np.ndarray:
        return v[:, None]

    @staticmethod
    def features(arrays: list[np.ndarray]) -> list[np.ndarray]:
        return arrays

    @staticmethod
    def wsum(w: np.ndarray, feats: list[np.ndarray]) -> tuple[np.ndarray, ...]:
        return tuple(np.einsum("bn,bn->b", w, a) for a in feats)

    @staticmethod
    def gram_setup(rows: list[np.ndarray]) -> list[np.ndarray]:
        k = len(rows)
        return [rows[i] * rows[j] for i in range(k) for j in range(i, k)]

    @staticmethod
    def gram(w: np.ndarray, products: list[np.ndarray]) -> tuple[np.ndarray, ...]:
        return tuple(np.einsum("bn,bn->b", w, p) for p in products)

    @staticmethod
    def dot(w: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.einsum("bn,bn->b", w, a)

    @staticmethod
    def rowmin(a: np.ndarray) -> np.ndarray:
        return a.min(axis=-1)

    @staticmethod
    def rowany(a: np.ndarray) -> PerScan:
        return a.any(axis=-1)

    @staticmethod
    def rowsum(a: np.ndarray) -> np.ndarray:
        return a.sum(axis=-1)

    @staticmethod
    def stack(values: Sequence[np.ndarray]) -> np.ndarray:
        return np.stack(np.broadcast_arrays(*values), axis=1)

    @staticmethod
    def blank(a: np.ndarray, c: np.ndarray) -> np.ndarray:
        a[c] = np.nan
        return a

    @staticmethod
    def labels(names: np.ndarray) -> np.ndarray:
        return np.asarray(names).astype(object)


def _nan_on_error(fn: Callable[[float], float]) -> Callable[[float], float]:
    """``fn`` returning NaN where ``math`` raises (numpy's answer for a domain error)."""

    def wrapped(x: float) -> float:
        try:
            return fn(x)
        except (ValueError, OverflowError):
            return math.nan

    return wrapped


class ScalarOps:
    """Per-scan values are Python floats, per-bearing values ``(N,)`` arrays."""

    scalar = True
    sqrt = staticmethod(_nan_on_error(math.sqrt))
    cos = staticmethod(_nan_on_error(math.cos))
    sin = staticmethod(_nan_on_error(math.sin))
    atan2 = staticmethod(math.atan2)
    hypot = staticmethod(math.hypot)
    isfinite = staticmethod(math.isfinite)
    minimum = staticmethod(min)
    maximum = staticmethod(max)

    @staticmethod
    def where(c: Any, a: Any, b: Any) -> Any:
        return a if c else b

    @staticmethod
    def logical_not(c: Any) -> bool:
        return not c

    @staticmethod
    def acos(x: float) -> float:
        return math.acos(min(max(x, -1.0), 1.0)) if x == x else math.nan

    @staticmethod
    def div(a: float, b: float) -> float:
        if b == 0 or b != b:
            return math.nan if (a == 0 or a != a or b != b) else math.copysign(math.inf, a)
        return a / b

    @staticmethod
    def col(v: Any) -> Any:
        return v

    @staticmethod
    def features(arrays: list[np.ndarray]) -> np.ndarray:
        return np.array(arrays)

    @staticmethod
    def wsum(w: np.ndarray, feats: np.ndarray) -> tuple[float, ...]:
        return tuple((feats @ w).tolist())

    @staticmethod
    def gram_setup(rows: list[np.ndarray]) -> np.ndarray:
        return np.array(rows)

    @staticmethod
    def gram(w: np.ndarray, a: np.ndarray) -> tuple[float, ...]:
        return _UPPER[len(a)](((a * w) @ a.T).ravel().tolist())

    @staticmethod
    def dot(w: np.ndarray, a: np.ndarray) -> float:
        return float(np.dot(w, a))

    @staticmethod
    def rowmin(a: np.ndarray) -> float:
        return float(a.min())

    @staticmethod
    def rowany(a: np.ndarray) -> bool:
        return bool(a.any())

    @staticmethod
    def rowsum(a: np.ndarray) -> float:
        return float(a.sum())

    @staticmethod
    def wrap_turn(theta: float) -> float:
        t = theta % TWO_PI
        return 0.0 if t >= TWO_PI else t

    @staticmethod
    def stack(values: Sequence[float]) -> np.ndarray:
        return np.array(values, dtype=float)

    @staticmethod
    def blank(a: np.ndarray, c: Any) -> np.ndarray:
        if c:
            a[...] = np.nan
        return a

    @staticmethod
    def labels(names: str) -> str:
        return names


#: The batch back end.
ARRAY_OPS: Ops = ArrayOps()
#: The single-scan back end.
SCALAR_OPS: Ops = ScalarOps()
