"""Writing results: atomically to files, or to standard output with ``-``.

A result file is written to a temporary file in the same folder and renamed
into place, so an interrupted or failed run never leaves a partial file. A
command checks every destination before it starts (:func:`check_destinations`)
and writes all its outputs together at the end (:class:`OutputBatch`), so a
failure leaves nothing new behind.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

from localizer.errors import InputError


def _file_mode() -> int:
    """The mode of a new file under the current umask (mkstemp makes them 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def check_destination(path: str | Path, what: str | None = None) -> None:
    """Fail now, before any work, if ``path`` cannot receive an output; ``-`` always can.

    Parameters
    ----------
    path
        The destination file.
    what
        The option naming it (``--boxes``), for the message.

    Raises
    ------
    InputError
        If the folder does not exist or cannot be written, or ``path`` is a folder.

    Examples
    --------
    >>> check_destination("-")
    >>> check_destination("/no/such/folder/out.json", "--output")
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --output: /no/such/folder/out.json: folder does not exist
    """
    p = str(path)
    if p == "-":
        return
    if not p.strip() or p.endswith(os.sep) or "\x00" in p:
        raise InputError("is not a file name", what, repr(p) if "\x00" in p else p)
    full = os.path.abspath(p)
    folder = os.path.dirname(full)
    if not os.path.isdir(folder):
        raise InputError("folder does not exist", what, p)
    if os.path.isdir(full):
        raise InputError("is a folder, not a file", what, p)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError("folder is not writable", what, p)


def check_destinations(destinations: dict[str, str | Path | None]) -> None:
    """:func:`check_destination` for each option, and no file (or stdout) named twice.

    Examples
    --------
    >>> check_destinations({"--output": "-", "--boxes": "-"})
    Traceback (most recent call last):
    ...
    localizer.errors.InputError: --boxes: -: standard output is already taken by --output
    """
    seen: dict[str, str] = {}
    for what, path in destinations.items():
        if path is None:
            continue
        check_destination(path, what)
        key = "-" if str(path) == "-" else os.path.realpath(str(path))
        if key in seen:
            taken = "standard output" if key == "-" else "the same file"
            raise InputError(f"{taken} is already taken by {seen[key]}", what, str(path))
        seen[key] = what


def _write_temp(folder: str, chunks: Iterable[str], target: str) -> str:
    """Write ``chunks`` to a new temporary file in ``folder``; return its name."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".localize-", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write here ({exc.strerror})", target) from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            for chunk in chunks:
                fh.write(chunk)
        os.chmod(tmp, _file_mode())
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise InputError(f"cannot write ({exc.strerror})", target) from None
        raise
    return tmp


def write_text_atomic(path: str | Path, text: str | Iterable[str]) -> None:
    """Write ``text`` (a string or string chunks) to ``path`` atomically; ``-`` is stdout.

    Raises
    ------
    InputError
        If the folder does not exist or cannot be written.
    """
    with OutputBatch() as batch:
        batch.add(path, text)


class OutputBatch:
    """Outputs that appear together at the end, or not at all.

    :meth:`add` writes each file at once to a temporary file in its destination
    folder (so a large output does not sit in memory); :meth:`commit` renames
    them all into place and only then writes what goes to standard output.
    Leaving the ``with`` block by an exception (a failure, Ctrl-C) deletes the
    temporary files: nothing new appears, and no file is left half-written.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> with OutputBatch() as out:
    ...     out.add(folder / "a.txt", "a")
    ...     (folder / "a.txt").exists()
    False
    >>> sorted(p.name for p in folder.iterdir())
    ['a.txt']
    """

    def __init__(self) -> None:
        self._files: list[tuple[str, str]] = []  # (temporary, destination)
        self._stdout: list[str | Iterable[str]] = []
        self._done = False

    def add(self, path: str | Path, text: str | Iterable[str]) -> None:
        """Stage ``text`` (a string or an iterable of chunks) for ``path`` (``-``: stdout)."""
        p = str(path)
        if p == "-":
            self._stdout.append(text)
            return
        check_destination(p)
        chunks = [text] if isinstance(text, str) else text
        tmp = _write_temp(os.path.dirname(os.path.abspath(p)), chunks, p)
        self._files.append((tmp, p))

    def commit(self) -> None:
        """Move every staged file into place, then write standard output."""
        try:
            for tmp, dest in self._files:
                os.replace(tmp, dest)
        except OSError as exc:
            raise InputError(f"cannot write ({exc.strerror})", dest) from None
        finally:
            self.discard()
        for text in self._stdout:
            for chunk in [text] if isinstance(text, str) else text:
                sys.stdout.write(chunk)
        sys.stdout.flush()
        self._stdout = []
        self._done = True

    def discard(self) -> None:
        """Delete the staged files not yet moved into place."""
        for tmp, _ in self._files:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self._files = []

    def __enter__(self) -> OutputBatch:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
        if exc_type is None and not self._done:
            self.commit()
        else:
            self.discard()
