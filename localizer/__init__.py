"""localize: guaranteed localization of a mobile robot in a known 2-D map.

The library behind the ``localize`` command. Everything takes and returns plain
data (numpy arrays and dataclasses); nothing here prints.

The public entry points, imported on first use so that ``import localizer``
stays cheap:

- :func:`load_map`, :func:`load_scan`: any supported map or scan file;
- :func:`localize_ranges`: the guaranteed paving and its hypotheses;
- :func:`track`: the set observer over a sequence of (odometry, scan) steps;
- :func:`solve_bearings`: the pose from bearings to known landmarks;
- the errors: :class:`InputError`, :class:`OptionError`, :class:`InconsistentDataError`.

Examples
--------
>>> import localizer
>>> m = localizer.load_map("maps/two-corridors.yaml")
>>> len(m.facets)
12
"""

from __future__ import annotations

import importlib
from typing import Any

from localizer.errors import InconsistentDataError, InputError, LocalizeError, OptionError

# Public name -> the module that defines it.
_ENTRY_POINTS = {
    "load_map": "localizer.io.load",
    "load_scan": "localizer.io.load",
    "localize_ranges": "localizer.ranges.pipeline",
    "track": "localizer.tracking.observer",
    "solve_bearings": "localizer.bearings.solve",
}

__all__ = [
    "InconsistentDataError",
    "InputError",
    "LocalizeError",
    "OptionError",
    "__version__",
    *_ENTRY_POINTS,
]

def __getattr__(name: str) -> Any:
    # Looked up on first use: reading the package metadata costs a command's start-up time.
    if name == "__version__":
        from importlib import metadata

        try:
            return metadata.version("localize")
        except metadata.PackageNotFoundError:  # run from a checkout without installing
            return "0+unknown"
    if name in _ENTRY_POINTS:
        return getattr(importlib.import_module(_ENTRY_POINTS[name]), name)
    raise AttributeError(f"module 'localizer' has no attribute {name!r}")
