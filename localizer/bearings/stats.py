"""The χ² survival function of the bearing solvers' consistency test, in both back ends.

The batch path tests many scans at once (:func:`chi2_sf` on arrays); a single
scan uses :func:`chi2_sf_float` in Python floats, whose ``math.erfc`` is exact
where the batch's rational approximation is within 1.2e-7.
"""

from __future__ import annotations

import math

import numpy as np


def chi2_sf(x: np.ndarray, dof: np.ndarray) -> np.ndarray:
    """Survival function ``P(χ²_dof > x)`` for integer ``dof ≥ 1`` (NaN for ``dof < 1``).

    Closed forms of the regularised upper incomplete gamma function for
    integer and half-integer order, summed in log space.

    Examples
    --------
    >>> x = np.array([3.841459, 5.991465, 7.814728, 18.307038])
    >>> chi2_sf(x, np.array([1, 2, 3, 10])).round(5).tolist()
    [0.05, 0.05, 0.05, 0.05]
    >>> bool(np.isnan(chi2_sf(np.array([1.0]), np.array([0]))[0]))
    True
    """
    x = np.maximum(np.asarray(x, dtype=float), 0.0)
    k = np.asarray(dof)
    x, k = np.broadcast_arrays(x, k.astype(int))
    half = 0.5 * x
    odd = (k % 2) == 1
    # Odd dof: erfc(√(x/2)) + Σ_{j<m} (x/2)^(j+½) e^(−x/2) / Γ(j + 3/2), m = (k−1)/2.
    # Even dof: Σ_{j<m} (x/2)^j e^(−x/2) / j!, m = k/2.
    m = np.where(odd, (k - 1) // 2, k // 2)
    shift = np.where(odd, 0.5, 0.0)
    total = np.where(odd, _erfc(np.sqrt(half)), 0.0)
    with np.errstate(divide="ignore"):
        log_half = np.log(half)
    for j in range(int(m.max(initial=0))):
        lg = np.where(odd, math.lgamma(j + 1.5), math.lgamma(j + 1.0))
        power = j + shift
        with np.errstate(invalid="ignore"):
            term = np.where(half > 0, np.exp(power * log_half - half - lg), np.where(power == 0, 1.0, 0.0))
        total = total + np.where(j < m, term, 0.0)
    return np.where(k >= 1, np.clip(total, 0.0, 1.0), np.nan)


def chi2_sf_float(x: float, k: int) -> float:
    """:func:`chi2_sf` for one value, in Python floats.

    Examples
    --------
    >>> round(chi2_sf_float(3.841459, 1), 5), chi2_sf_float(1.0, 0)
    (0.05, nan)
    """
    if k < 1 or math.isnan(x):
        return math.nan
    half = 0.5 * max(x, 0.0)
    odd = k % 2 == 1
    m = (k - 1) // 2 if odd else k // 2
    total = math.erfc(math.sqrt(half)) if odd else 0.0
    for j in range(m):
        power = j + (0.5 if odd else 0.0)
        lg = math.lgamma(j + 1.5) if odd else math.lgamma(j + 1.0)
        if half > 0:
            total += math.exp(power * math.log(half) - half - lg)
        elif power == 0:
            total += 1.0
    return min(max(total, 0.0), 1.0)


def _erfc(z: np.ndarray) -> np.ndarray:
    """Complementary error function for ``z ≥ 0`` (relative error < 1.2e-7, Numerical Recipes)."""
    t = 1.0 / (1.0 + 0.5 * z)
    c = (-0.82215223, 1.48851587, -1.13520398, 0.27886807, -0.18628806, 0.09678418, 0.37409196, 1.00002368)
    poly: np.ndarray | float = 0.17087277
    for coef in c:
        poly = coef + t * poly
    return t * np.exp(-z * z - 1.26551223 + t * poly)
