"""Where the tests find the shipped examples and the shared real data."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAPS = ROOT / "maps"
DATASETS = ROOT / "datasets"
#: Real data recorded by others, beside the checkout (never copied into it).
SHARED_DATA = ROOT.parent / "shared" / "data"
RADISH = SHARED_DATA / "radish"
MRCLAM = SHARED_DATA / "mrclam"


def require(path: Path) -> Path:
    """``path``, or skip the test when the shared data folder does not have it."""
    if not path.exists():
        pytest.skip(f"{path} not available (the shared data folder ../shared/data is absent)")
    return path
