"""Fixtures shared by every test folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.support import paths


@pytest.fixture
def radish() -> Path:
    """The Radish logs and maps folder; the test skips when it is absent."""
    return paths.require(paths.RADISH)


@pytest.fixture
def mrclam() -> Path:
    """The MR.CLAM folder; the test skips when it is absent."""
    return paths.require(paths.MRCLAM)
