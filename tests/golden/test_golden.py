"""Shipped examples and fixed simulated problems give the recorded outputs: the same text, the
same integers, the same decimals up to their last bits (``compare.difference``: libm's and
numpy's loops differ between CPUs in the last bit).

The expected outputs live in ``tests/golden/expected``; a deliberate change of
behaviour rewrites them with ``python -m tests.golden.run_cases --record`` in a
commit of its own.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.golden.cases import CASES
from tests.golden.compare import difference
from tests.golden.run_cases import EXPECTED, run_case


@pytest.mark.parametrize("name", sorted(CASES))
def test_outputs_match_the_recorded_ones(name: str, tmp_path: Path) -> None:
    expected_dir = EXPECTED / name
    expected = {p.name: p.read_text() for p in sorted(expected_dir.iterdir())}
    produced = run_case(name, tmp_path)
    assert sorted(produced) == sorted(expected)
    for fname, text in expected.items():
        diff = difference(text, produced[fname])
        assert diff is None, f"{name}/{fname} differs from the recorded output: {diff}"
