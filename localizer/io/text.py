"""Reading text inputs: files or standard input, bounded in size, decoded, YAML parsed safely.

Every reader of the package takes its text from here, so that every input gets
the same treatment: at most :data:`MAX_INPUT_BYTES`, UTF-8 with or without a
byte-order mark, no NUL bytes, and a one-line :class:`InputError` naming the
file for anything else.
"""

from __future__ import annotations

import gzip
import re
import sys
import zlib
from pathlib import Path
from typing import Any

import yaml

from localizer.errors import InputError

#: Largest input read (bytes, after gunzip): far above any map, scan or log a
#: robot produces, and low enough that parsing it stays within a few GB.
MAX_INPUT_BYTES = 256 * 2**20


def decode_text(data: bytes, source: str) -> str:
    """The text of an input's bytes: UTF-8, an optional byte-order mark dropped.

    Raises
    ------
    InputError
        If the input is too large, not UTF-8, or holds NUL bytes (a binary file).

    Examples
    --------
    >>> decode_text("\\ufeffrange,angle_deg\\n".encode("utf-8"), "s.csv")
    'range,angle_deg\\n'
    >>> decode_text(b"\\xff\\xfe", "s.csv")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: s.csv: not a UTF-8 text file (byte 0 is 0xff)
    """
    if len(data) > MAX_INPUT_BYTES:
        raise InputError(f"larger than {MAX_INPUT_BYTES >> 20} MiB: too large an input", source)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        bad = f"byte {exc.start} is 0x{data[exc.start]:02x}"
        raise InputError(f"not a UTF-8 text file ({bad})", source) from None
    if "\x00" in text:
        raise InputError("not a text file (it holds NUL bytes)", source)
    return text


def _stdin_bytes() -> bytes | str:
    buffer = getattr(sys.stdin, "buffer", None)
    if buffer is not None:
        return buffer.read(MAX_INPUT_BYTES + 1)
    return sys.stdin.read(MAX_INPUT_BYTES + 1)


def read_text(path: str | Path, stdin_text: str | None = None) -> tuple[str, str]:
    """Read a whole text input; ``-`` is standard input.

    Parameters
    ----------
    path
        The file, or ``-``.
    stdin_text
        Standard input already read (a caller that looked at it first).

    Returns
    -------
    (text, source)
        The content and the name to use in messages (``<stdin>`` for ``-``).

    Raises
    ------
    InputError
        If the file is missing, a folder, unreadable, too large or not UTF-8 text.
    """
    p = str(path)
    if p == "-":
        source = "<stdin>"
        if stdin_text is None:
            raw = _stdin_bytes()
            stdin_text = decode_text(raw, source) if isinstance(raw, bytes) else raw
        if len(stdin_text) > MAX_INPUT_BYTES:
            raise InputError(f"larger than {MAX_INPUT_BYTES >> 20} MiB: too large an input", source)
        return stdin_text.removeprefix("\ufeff"), source
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise InputError("no such file", p) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", p) from None
    except OSError as exc:
        raise InputError(exc.strerror or "cannot be read", p) from None
    except ValueError:  # a NUL byte in the name
        raise InputError("is not a file name", repr(p)) from None
    return decode_text(data, p), p


# --- YAML -----------------------------------------------------------------------------------------

# libyaml's parser (the C loader) with the pure-Python safe constructor: the
# same safe loading, several times faster. Fall back when libyaml is absent.
_BaseLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class UniqueKeyLoader(_BaseLoader):  # type: ignore[misc, valid-type]
    """The safe loader, refusing a key repeated in one mapping.

    PyYAML keeps the last of repeated keys without a word; in a hand-edited map
    that silently drops a section. Only plain tags are constructed (no Python
    objects). The check runs in the constructor, after libyaml has parsed, so
    it costs one set insertion per key.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # '<<' merges: later keys may override merged ones
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:
                    continue  # an unhashable key: the base constructor says so
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"duplicate key {key!r}",
                        key_node.start_mark,
                    )
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) reads 1e-3 and 2E5, without a dot, as strings; YAML 1.2 and
# every tool that writes maps mean numbers. Tried after PyYAML's own resolvers.
UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def load_yaml(text: str, source: str) -> Any:
    """Parse YAML safely (no object construction), with a located one-line error.

    Examples
    --------
    >>> load_yaml("a: 1\\nb: [2, 3e-2, 1.5]\\n", "m.yaml")
    {'a': 1, 'b': [2, 0.03, 1.5]}
    >>> load_yaml("name: x\\nfacets: []\\nname: y\\n", "m.yaml")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: m.yaml: line 3: invalid YAML: duplicate key 'name'
    >>> load_yaml("a: !!python/object/apply:os.system [ls]", "m.yaml")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: m.yaml: line 1: invalid YAML: could not determine a constructor ...
    """
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(exc, "problem", None) or "not valid YAML"
        raise InputError(f"invalid YAML: {' '.join(str(problem).split())}", source, where) from None
    except (ValueError, OverflowError) as exc:  # e.g. an integer of thousands of digits
        raise InputError(f"invalid YAML: {' '.join(str(exc).split())[:120]}", source) from None
    except RecursionError:
        raise InputError("invalid YAML: nested too deeply", source) from None


def read_gzip_text(path: str) -> str:
    """The text of a gzip-compressed UTF-8 file.

    Raises
    ------
    InputError
        If the file is missing, not gzip, truncated, too large, or not UTF-8 text.
    """
    try:
        with gzip.open(path, "rb") as fh:
            # Bounded: a small file may inflate to gigabytes.
            data = fh.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise InputError("no such file", path) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a file", path) from None
    except (gzip.BadGzipFile, EOFError, zlib.error) as exc:
        raise InputError(f"not a valid gzip file ({exc or type(exc).__name__})", path) from None
    except OSError as exc:
        raise InputError(exc.strerror or "cannot be read", path) from None
    except ValueError:  # a NUL byte in the name
        raise InputError("is not a file name", repr(path)) from None
    return decode_text(data, path)
