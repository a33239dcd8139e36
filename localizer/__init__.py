"""localize: guaranteed localization of a mobile robot in a known 2-D map.

The library behind the ``localize`` command. Everything takes and returns plain
data (numpy arrays and dataclasses); nothing here prints.
"""

from localizer.errors import InconsistentDataError, InputError, LocalizeError

__all__ = ["InconsistentDataError", "InputError", "LocalizeError", "__version__"]

__version__ = "0.1.0"
