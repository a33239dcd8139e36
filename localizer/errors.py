"""Exceptions raised by the library, and the helpers that keep their messages one line.

Each exception type has one meaning (bad input, data the map cannot explain);
callers decide what that means for them (the command line maps them to exit
statuses in one place).
"""

from __future__ import annotations

# What str.splitlines() breaks a line at: a message with one of these (from a
# file name, a value quoted from the input) would no longer be one line.
_LINE_BREAKS = {c: repr(c)[1:-1] for c in "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"}


def one_line(text: str) -> str:
    r"""``text`` with every line break escaped (``\n``), so that it prints as one line.

    Examples
    --------
    >>> print(one_line("a.csv\nb: not found"))
    a.csv\nb: not found
    """
    if not any(c in text for c in _LINE_BREAKS):
        return text
    return "".join(_LINE_BREAKS.get(c, c) for c in text)


def short(value: object, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters for a one-line message.

    Examples
    --------
    >>> short("x" * 50, limit=10)
    "'xxxxxx..."
    """
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class LocalizeError(Exception):
    """Base class of every error the library raises on purpose."""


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

    def __init__(self, message: str, source: str | None = None, item: str | None = None):
        self.message = message
        self.source = source
        self.item = item
        super().__init__(self.__str__())

    def __str__(self) -> str:
        parts = [p for p in (self.source, self.item, self.message) if p]
        return one_line(": ".join(parts))

    def located(self, source: str | None = None, item: str | None = None) -> InputError:
        """Return a copy with the source and/or item filled in where missing."""
        return InputError(self.message, self.source or source, self.item or item)


class InconsistentDataError(LocalizeError):
    """The data cannot be explained by the map (an empty feasible set)."""
