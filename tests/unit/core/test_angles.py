"""One angle wrapped to a turn gives numpy's number for it, to the bit."""

from __future__ import annotations

import math

import numpy as np

from localizer.core.angles import TWO_PI, wrap_turn, wrap_turn_float


def test_one_angle_wraps_as_numpy_wraps_an_array() -> None:
    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**63, 50_000, dtype=np.int64).view(np.float64)
    special = [0.0, -0.0, -1e-17, 1e-300, -1e-300, TWO_PI, -TWO_PI, 2 * TWO_PI, math.pi, -math.pi]
    special += [1e308, -1e308]
    values = np.concatenate([
        rng.normal(0, 10, 50_000),
        rng.normal(0, 1e-15, 5_000),  # tiny negatives: numpy's modulo rounds them to 2π
        rng.uniform(-1e6, 1e6, 5_000),
        bits[np.isfinite(bits)],
        special,
    ])
    want = wrap_turn(values) + 0.0
    got = np.array([wrap_turn_float(v) for v in values.tolist()])
    assert np.array_equal(got.view(np.int64), want.view(np.int64))  # the same bits, signs of zero too
    assert all(0.0 <= g < TWO_PI for g in got.tolist())
    assert math.isnan(wrap_turn_float(math.nan)) and math.isnan(wrap_turn_float(math.inf))
