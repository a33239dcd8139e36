"""Compiled extensions: found when the package was built with them, else ``None``."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from functools import cache
from typing import Any


@cache
def compiled_function(module: str, name: str) -> Callable[..., Any] | None:
    """``module.name`` from a compiled extension, or ``None`` when it was not built.

    Examples
    --------
    >>> compiled_function("localizer.no_such_extension", "f") is None
    True
    """
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError:
        return None
