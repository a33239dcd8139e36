"""The JSON Lines file of a batch: whole lines only, and what a resumed batch finds in it.

Lines are appended one at a time, each written whole and flushed with
Ctrl-C held off, so an interrupted batch leaves every finished line and no
partial one. A file cut short another way (a killed process, a full disk) may
end in a partial line: :func:`resume_records` drops it.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

from localizer.errors import InputError


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """Hold Ctrl-C back (delivered on exit) so that a write is not cut in the middle."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class LineWriter:
    """Appends lines to a file (``-``: standard output), each one whole and flushed.

    Parameters
    ----------
    path
        The file, or ``-``.
    append
        Keep what the file holds (a resumed batch); otherwise it starts empty.
    """

    def __init__(self, path: str, append: bool = False):
        self.path = path
        self.fh: TextIO
        if path == "-":
            self.fh = sys.stdout
        else:
            try:
                self.fh = open(path, "a" if append else "w", encoding="utf-8", newline="")  # noqa: SIM115
            except OSError as exc:
                raise InputError(f"cannot write ({exc.strerror})", path) from None

    def write(self, line: str) -> None:
        """Write one newline-terminated line, whole, and flush it."""
        with _sigint_held():
            self.fh.write(line)
            self.fh.flush()

    def close(self) -> None:
        """Close the file (standard output stays open)."""
        if self.fh is not sys.stdout:
            self.fh.close()


def resume_records(path: str | Path) -> list[dict[str, Any]]:
    """The records already in a batch's output file; a partial last line is cut off the file.

    A missing or empty file has none.

    Raises
    ------
    InputError
        For a whole line that is not a batch record (naming the line).
    """
    p = Path(path)
    if not p.exists():
        return []
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror})", str(path)) from None
    end = data.rfind(b"\n") + 1
    if end < len(data):
        # The line an interrupted writer left unfinished: drop it, the scan runs again.
        os.truncate(p, end)
    records = []
    for k, line in enumerate(data[:end].decode("utf-8", errors="replace").splitlines()):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            raise InputError("is not a JSON line of a batch", str(path), f"line {k + 1}") from None
        if not isinstance(rec, dict) or not isinstance(rec.get("scan"), int):
            raise InputError("is not a batch record (no scan index)", str(path), f"line {k + 1}")
        records.append(rec)
    return records
