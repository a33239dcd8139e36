"""The local runners: order, bounded buffering, a dying worker retried once then reported."""

from __future__ import annotations

import os
import random
import time
from pathlib import Path

import pytest

from localizer.batch.local import run_inline, run_processes
from localizer.batch.reorder import ReorderBuffer


def slow_square(ctx: dict, item: int) -> int:
    """Finishes out of order: later items are often faster."""
    time.sleep(random.Random(item).uniform(0, ctx["sleep"]))
    return item * item


def dies_once(ctx: dict, item: int) -> int:
    """Kills its worker the first time it sees ``ctx['victim']`` (a marker file remembers)."""
    marker = Path(ctx["marker"])
    if item == ctx["victim"] and not marker.exists():
        marker.write_text("died")
        os._exit(9)
    return item * item


def always_dies(ctx: dict, item: int) -> int:
    if item == ctx["victim"]:
        os._exit(9)
    return item * item


def lost(item: int, message: str) -> str:
    return f"lost {item}: {message}"


def test_reorder_buffer_emits_in_order_and_never_holds_more_than_its_window() -> None:
    out: list[int] = []
    buf: ReorderBuffer[int] = ReorderBuffer(out.append, window=4)
    order = [3, 1, 2, 0, 7, 5, 4, 6]
    most = 0
    for p in order:
        assert buf.admits(p) or p >= buf.next + 4
        buf.put(p, p)
        most = max(most, buf.pending)
    assert out == list(range(8)) and buf.pending == 0 and most <= 3


def test_processes_give_the_inline_results_in_item_order() -> None:
    ctx = {"sleep": 0.02}
    inline: list[int] = []
    run_inline(slow_square, ctx, range(30), inline.append)
    seen: list[int] = []
    run_processes(slow_square, ctx, range(30), 3, seen.append, lost, window=5)
    assert seen == inline == [k * k for k in range(30)]


def test_items_are_consumed_lazily_within_the_window() -> None:
    consumed: list[int] = []

    def items():
        for k in range(20):
            consumed.append(k)
            yield k

    emitted: list[int] = []

    def emit(v: int) -> None:
        # When result k leaves, at most window items past it have been taken from the source.
        emitted.append(v)
        assert len(consumed) <= len(emitted) + 4

    run_processes(slow_square, {"sleep": 0.0}, items(), 2, emit, lost, window=4)
    assert len(emitted) == 20


def test_a_worker_that_dies_is_replaced_and_its_scan_retried(tmp_path: Path) -> None:
    ctx = {"victim": 5, "marker": str(tmp_path / "died")}
    seen: list[object] = []
    run_processes(dies_once, ctx, range(12), 2, seen.append, lost)
    assert (tmp_path / "died").exists()  # it did die once
    assert seen == [k * k for k in range(12)]


def test_a_scan_that_kills_its_worker_twice_is_reported_and_the_rest_goes_on() -> None:
    seen: list[object] = []
    run_processes(always_dies, {"victim": 3}, range(8), 2, seen.append, lost)
    assert seen[:3] == [0, 1, 4] and seen[4:] == [16, 25, 36, 49]
    assert isinstance(seen[3], str) and seen[3].startswith("lost 3: the worker process died twice")


@pytest.mark.parametrize("jobs", [1, 3])
def test_an_empty_batch_runs_nothing(jobs: int) -> None:
    seen: list[int] = []
    if jobs == 1:
        run_inline(slow_square, {"sleep": 0}, [], seen.append)
    else:
        run_processes(slow_square, {"sleep": 0}, [], jobs, seen.append, lost)
    assert seen == []
