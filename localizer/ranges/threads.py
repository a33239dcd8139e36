"""A helper thread for the solver: it evaluates one batch while the calling thread evaluates another.

The compiled core releases the GIL, so two batches evaluated on two threads
overlap, and so does one thread's Python work with the other's kernel calls:
on the small batches of a global search this scales better than splitting each
batch's loops over threads. The thread is a daemon, so an interrupted run
(Ctrl-C) exits at once rather than after the batch in hand.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any


class Helper:
    """One daemon thread that runs the callables given to :meth:`submit`, one at a time, in order.

    Examples
    --------
    >>> with Helper() as h:
    ...     h.submit(lambda: 6 * 7)
    ...     h.result()
    42
    """

    def __init__(self) -> None:
        self._todo: queue.SimpleQueue[Callable[[], Any] | None] = queue.SimpleQueue()
        self._done: queue.SimpleQueue[tuple[bool, Any]] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name="localize-solver", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while (work := self._todo.get()) is not None:
            try:
                self._done.put((True, work()))
            except BaseException as exc:  # handed to the caller, raised there
                self._done.put((False, exc))

    def submit(self, work: Callable[[], Any]) -> None:
        """Start ``work`` on the thread (after the work given before)."""
        self._todo.put(work)

    def result(self) -> Any:
        """The value of the oldest work not yet collected; its exception if it raised one."""
        ok, value = self._done.get()
        if not ok:
            raise value
        return value

    def close(self) -> None:
        """Let the thread end once its work is done."""
        self._todo.put(None)

    def __enter__(self) -> Helper:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
