"""Running a batch on this machine: in this process, or in worker processes.

The worker pool is a small one of its own rather than
``concurrent.futures.ProcessPoolExecutor``: each worker holds one task at a
time, so when a worker dies the task it held is known exactly and is retried
once (in a fresh worker) before it is reported; and Ctrl-C can stop the
workers at once instead of waiting for their scans to finish.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from localizer.batch.reorder import ReorderBuffer

C = TypeVar("C")
T = TypeVar("T")
R = TypeVar("R")

#: How many results may wait in the reorder buffer per worker.
WINDOW_PER_WORKER = 4


def run_inline(work: Callable[[C, T], R], context: C, items: Iterable[T], emit: Callable[[R], None]) -> None:
    """``emit(work(context, item))`` for each item, in order, in this process."""
    for item in items:
        emit(work(context, item))


def _serve(conn: Connection, work: Callable[[Any, Any], Any], context: Any) -> None:
    """A worker: receive ``(position, item)``, send ``(position, True, result)``, until ``None``."""
    # Ctrl-C is the parent's to handle: it stops the workers itself.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            task = conn.recv()
        except EOFError:  # the parent is gone
            return
        if task is None:
            return
        position, item = task
        try:
            conn.send((position, True, work(context, item)))
        except Exception as exc:  # the work should not raise; if it does, the parent reports it
            conn.send((position, False, f"{type(exc).__name__}: {exc}"))


@dataclass
class _Task:
    position: int
    item: Any
    attempts: int = 0


class _Worker:
    def __init__(self, mp: Any, work: Callable[[Any, Any], Any], context: Any):
        self.conn, child = mp.Pipe()
        # Under fork the context is inherited; under spawn it is pickled once: per worker, never per task.
        self.process = mp.Process(target=_serve, args=(child, work, context), daemon=True)
        self.process.start()
        child.close()
        self.task: _Task | None = None

    def give(self, task: _Task) -> bool:
        """Send ``task``; ``False`` when the worker is already gone."""
        try:
            self.conn.send((task.position, task.item))
        except (BrokenPipeError, ConnectionResetError, EOFError):
            return False
        self.task = task
        return True

    def stop(self, force: bool) -> None:
        if not force:
            with contextlib.suppress(OSError, ValueError):
                self.conn.send(None)
            self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()


def run_processes(
    work: Callable[[C, T], R],
    context: C,
    items: Iterable[T],
    jobs: int,
    emit: Callable[[R], None],
    lost: Callable[[T, str], R],
    window: int | None = None,
) -> None:
    """``work(context, item)`` for each item in ``jobs`` worker processes; ``emit`` in item order.

    Parameters
    ----------
    work
        A picklable function (top-level); it should not raise (a raised
        exception is reported through ``lost``).
    context
        What every item needs (the map, the options): given to each worker once.
    items
        The items, consumed as workers become free (never far ahead of the output).
    jobs
        Worker processes.
    emit
        Called with each result, in item order, as soon as it is next.
    lost
        The result to emit for an item whose worker died twice, or whose work raised.
    window
        Results that may wait for an earlier one (default ``4 × jobs``).
    """
    mp = multiprocessing.get_context()
    buf: ReorderBuffer[R] = ReorderBuffer(emit, window or WINDOW_PER_WORKER * jobs)
    source: Iterator[tuple[int, T]] = enumerate(items)
    upcoming: tuple[int, T] | None = None
    retries: deque[_Task] = deque()
    workers = [_Worker(mp, work, context) for _ in range(max(1, jobs))]
    interrupted = True
    try:
        while True:
            for k, w in enumerate(workers):
                while w.task is None:
                    if retries:
                        task = retries.popleft()
                    else:
                        if upcoming is None:
                            upcoming = next(source, None)
                        if upcoming is None or not buf.admits(upcoming[0]):
                            break
                        task, upcoming = _Task(*upcoming), None
                    if not w.give(task):  # died while idle: replace it, the task is not charged
                        w.stop(force=True)
                        w = workers[k] = _Worker(mp, work, context)
                        retries.appendleft(task)
            busy = [w for w in workers if w.task is not None]
            if not busy:
                break
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for w in busy:
                if w.conn in ready or w.process.sentinel in ready:
                    _collect(w, workers, mp, work, context, buf, retries, lost)
        interrupted = False
    finally:
        for w in workers:
            w.stop(force=interrupted)


def _collect(
    w: _Worker,
    workers: list[_Worker],
    mp: Any,
    work: Callable[[Any, Any], Any],
    context: Any,
    buf: ReorderBuffer[Any],
    retries: deque[_Task],
    lost: Callable[[Any, str], Any],
) -> None:
    """Take a worker's result, or, when it died, retry its task once and then report it."""
    task = w.task
    assert task is not None
    try:
        # A result sent just before the worker died is still in the pipe.
        message = w.conn.recv() if w.conn.poll() else None
    except (EOFError, OSError):
        message = None
    if message is not None:
        position, ok, value = message
        w.task = None
        buf.put(position, value if ok else lost(task.item, value))
        return
    w.process.join()
    code = w.process.exitcode
    w.stop(force=True)
    workers[workers.index(w)] = _Worker(mp, work, context)
    if task.attempts >= 1:
        buf.put(
            task.position, lost(task.item, f"the worker process died twice on this scan (exit code {code})")
        )
    else:
        retries.appendleft(_Task(task.position, task.item, task.attempts + 1))
