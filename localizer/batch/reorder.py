"""A bounded reorder buffer: results that finish out of order leave in order."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class ReorderBuffer(Generic[T]):
    """Hands results to ``emit`` in position order (0, 1, 2, ...), as soon as each is next.

    A runner admits position ``p`` only while :meth:`admits` is true, so at most
    ``window`` results wait here at any time, however late the next one is.

    Examples
    --------
    >>> out = []
    >>> buf = ReorderBuffer(out.append, window=3)
    >>> buf.put(1, "b"); buf.put(2, "c"); out
    []
    >>> buf.admits(3), buf.put(0, "a"), out, buf.admits(5)
    (False, None, ['a', 'b', 'c'], True)
    """

    def __init__(self, emit: Callable[[T], None], window: int):
        self.emit = emit
        self.window = max(1, window)
        self.next = 0
        self.waiting: dict[int, T] = {}

    def admits(self, position: int) -> bool:
        """Whether a result for ``position`` can be started without overflowing the buffer."""
        return position < self.next + self.window

    def put(self, position: int, value: T) -> None:
        """Take the result for ``position``; emit every result that is now next in order."""
        self.waiting[position] = value
        while self.next in self.waiting:
            self.emit(self.waiting.pop(self.next))
            self.next += 1

    @property
    def pending(self) -> int:
        """Results held back, waiting for an earlier one."""
        return len(self.waiting)
