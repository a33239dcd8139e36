"""Running a batch on an existing Dask distributed cluster.

The context (the map and options) is scattered to every worker once; items
are submitted with a bounded number in flight and their records come back
through the same reorder buffer as a local run, so the output is the same.
Dask itself reschedules the tasks of a worker that dies (up to the
scheduler's ``allowed-failures``); a task that still fails is reported
through ``lost`` and the batch goes on.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from localizer.batch.reorder import ReorderBuffer
from localizer.errors import InputError

C = TypeVar("C")
T = TypeVar("T")
R = TypeVar("R")

#: Tasks in flight per worker thread of the cluster.
IN_FLIGHT_PER_THREAD = 2


def dask_available() -> bool:
    """Whether Dask distributed can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def connect(address: str, timeout_s: float = 10.0) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``.

    Raises
    ------
    InputError
        When the scheduler cannot be reached within ``timeout_s``.
    """
    from distributed import Client

    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"cannot reach the Dask scheduler: {exc}", address) from None


def run_dask(
    client: Any,
    work: Callable[[C, T], R],
    context: C,
    items: Iterable[T],
    emit: Callable[[R], None],
    lost: Callable[[T, str], R],
    window: int | None = None,
) -> None:
    """``work(context, item)`` for each item on the cluster of ``client``; ``emit`` in item order.

    Parameters
    ----------
    client
        A ``distributed.Client``, or the scheduler's address (``tcp://host:8786``): then a
        client is opened and closed here.
    work, context, items, emit, lost
        As in :func:`localizer.batch.local.run_processes`.
    window
        Tasks in flight (default: twice the cluster's worker threads, at least 4).
    """
    from distributed import as_completed

    own = isinstance(client, str)
    if own:
        client = connect(client)
    futures: dict[Any, tuple[int, T]] = {}
    try:
        threads = sum(client.nthreads().values())
        limit = window or max(4, IN_FLIGHT_PER_THREAD * threads)
        buf: ReorderBuffer[R] = ReorderBuffer(emit, limit)
        shared = client.scatter(context, broadcast=True)
        source = enumerate(items)
        upcoming: tuple[int, T] | None = next(source, None)
        done = as_completed()

        def fill() -> None:
            nonlocal upcoming
            while upcoming is not None and len(futures) < limit and buf.admits(upcoming[0]):
                position, item = upcoming
                f = client.submit(work, shared, item, pure=False)
                futures[f] = (position, item)
                done.add(f)
                upcoming = next(source, None)

        fill()
        for f in done:
            position, item = futures.pop(f)
            if f.status == "finished":
                value = f.result()
            else:
                exc = f.exception()
                value = lost(item, f"{type(exc).__name__}: {exc}")
            f.release()
            buf.put(position, value)
            fill()
    except BaseException:
        if futures:
            client.cancel(list(futures))
        raise
    finally:
        if own:
            client.close()
