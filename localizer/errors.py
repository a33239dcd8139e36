"""Exceptions raised by the library, each with a fixed meaning for the CLI.

The command-line layer maps them to exit codes at a single boundary:
:class:`InputError` → 2, :class:`InconsistentDataError` → 1.
"""

from __future__ import annotations


class LocalizeError(Exception):
    """Base class of every error the library raises on purpose."""

    exit_code = 2


class InputError(LocalizeError, ValueError):
    """Malformed input: a file, a line or item of it, or an option value.

    Parameters
    ----------
    message
        What is wrong, in a few words.
    source
        The file name (``"<stdin>"`` for standard input) or option name.
    item
        Where in the source: ``"line 4"``, ``"facets[2]"``, ``"column range"``.

    Examples
    --------
    >>> str(InputError("range is negative", source="scan.csv", item="line 3"))
    'scan.csv: line 3: range is negative'
    >>> str(InputError("not a number"))
    'not a number'
    """

    exit_code = 2

    def __init__(self, message: str, source: str | None = None, item: str | None = None):
        self.message = message
        self.source = source
        self.item = item
        super().__init__(self.__str__())

    def __str__(self) -> str:
        parts = [p for p in (self.source, self.item, self.message) if p]
        return ": ".join(parts)

    def located(self, source: str | None = None, item: str | None = None) -> InputError:
        """Return a copy with the source and/or item filled in where missing."""
        return InputError(self.message, self.source or source, self.item or item)


class InconsistentDataError(LocalizeError):
    """The data cannot be explained by the map (an empty feasible set)."""

    exit_code = 1
