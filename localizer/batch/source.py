"""The scans of a batch, from a CARMEN log or a ROS bag, as :class:`~localizer.batch.job.ScanItem` values.

A record that cannot be read does not stop a batch: it becomes an item with
its ``error`` (and no scan), reported in its own line. Scans are built as
they are consumed, so that a long log is never held as scans all at once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from localizer.batch.job import ScanItem
from localizer.core.scan import BeamDefaults
from localizer.core.selection import ScanSelection
from localizer.errors import InputError
from localizer.io import carmen
from localizer.io.rosbag import BagScan, iter_scans, laserscan_topics


@dataclass(frozen=True)
class ScanSource:
    """The scans of a batch: which indices, and the items in index order.

    Attributes
    ----------
    indices
        The selected scan indices still to run, increasing.
    total
        How many scans the log or bag has.
    items
        A function giving the items of ``indices``, in that order, built as consumed.
    """

    indices: tuple[int, ...]
    total: int
    items: Callable[[], Iterator[ScanItem]]


def _selected(
    total: int, selection: ScanSelection | None, skip: frozenset[int], source: str
) -> tuple[int, ...]:
    chosen = (selection or ScanSelection()).indices(total)
    if not chosen:
        raise InputError(f"the scan selection is empty: the log has {total} laser records", source)
    return tuple(k for k in chosen if k not in skip)


def _logged_time(line: str) -> float | None:
    """The logger time (last field) of a record that could not be read, if it is a number."""
    try:
        return float(line.split()[-1])
    except (ValueError, IndexError):
        return None


def carmen_source(
    text: str,
    source: str,
    defaults: BeamDefaults,
    selection: ScanSelection | None = None,
    range_max: float | None = None,
    skip: frozenset[int] = frozenset(),
) -> ScanSource:
    """The laser records of a CARMEN log: its ``FLASER`` records, else its ``ROBOTLASER1`` records.

    Each record is read on its own, so that a malformed one is an error item
    naming its line. Readings at or above ``range_max`` are no return; ``None``
    for the log's own maximum, found from the records that can be read (see
    :mod:`localizer.io.carmen`). ``truth`` of each item is the logged laser pose.

    Raises
    ------
    InputError
        For a log without laser records or an empty selection.
    """
    lines = text.splitlines()
    has_flaser = any(ln.startswith("FLASER") and ln.split()[0] == "FLASER" for ln in lines)
    kind = "FLASER" if has_flaser else "ROBOTLASER1"
    laser = [(k + 1, ln) for k, ln in enumerate(lines) if ln.startswith(kind) and ln.split()[0] == kind]
    if not laser:
        raise InputError("no FLASER or ROBOTLASER1 record in this CARMEN log", source)
    records: list[carmen.LaserRecord | InputError] = []
    for lineno, line in laser:
        try:
            rec = carmen.read_carmen_log(line, source).records[0]
            records.append(replace(rec, line=lineno))
        except InputError as exc:
            # Read alone, the record is on line 1: name its line in the log.
            records.append(InputError(exc.message, source, f"line {lineno}"))
    if range_max is None and kind == "FLASER":
        range_max = _log_range_max(
            lines,
            [ln for (_, ln), r in zip(laser, records, strict=True) if not isinstance(r, InputError)],
            source,
            defaults,
        )
    indices = _selected(len(records), selection, skip, source)

    def items() -> Iterator[ScanItem]:
        for k in indices:
            rec = records[k]
            if isinstance(rec, InputError):
                yield ScanItem(k, _logged_time(laser[k][1]), None, str(rec))
                continue
            limit = range_max if range_max is not None or rec.kind == "FLASER" else rec.max_range
            try:
                scan = carmen.record_to_scan(rec, defaults, source, limit)
            except InputError as exc:
                yield ScanItem(k, rec.timestamp, None, str(exc), rec.pose)
                continue
            yield ScanItem(k, rec.timestamp, scan, truth=rec.pose)

    return ScanSource(indices, len(records), items)


def _log_range_max(lines: list[str], good: list[str], source: str, defaults: BeamDefaults) -> float | None:
    """The no-return threshold the log implies, from its parameters and the records that can be read."""
    if not good:
        return None
    params = [ln for ln in lines if ln.startswith("PARAM")]
    text = "\n".join([*params, *good]) + "\n"
    for k in range(len(good)):
        try:
            return carmen.parse_carmen(text, source, defaults, index=k)[0].range_max
        except InputError:
            continue  # a record without a valid reading: the threshold comes from the log all the same
    return None


def bag_source(
    path: str | Path,
    defaults: BeamDefaults,
    selection: ScanSelection | None = None,
    *,
    topic: str | None = None,
    base_frame: str = "base_link",
    skip: frozenset[int] = frozenset(),
    echo: Callable[[BagScan], dict[str, Any]] | None = None,
) -> ScanSource:
    """The LaserScan messages of a bag's topic (the only one when ``topic`` is ``None``).

    ``echo`` gives what each scan's summary echoes about it (topic, stamp, mount).
    Bags have no logged pose: items have no ``truth``.

    Raises
    ------
    InputError
        For a bag without that topic (or with several and none chosen), or an empty selection.
    """
    name = str(path)
    topics = laserscan_topics(path)
    if topic is not None:
        chosen = [t for t in topics if t.name == topic]
        if not chosen:
            raise InputError("no sensor_msgs/LaserScan topic of this name in the bag", name, topic)
    else:
        chosen = topics
        if len(chosen) != 1:
            listed = ", ".join(t.name for t in topics) or "none"
            raise InputError(f"the bag has {len(topics)} LaserScan topics ({listed}): choose one", name)
    total = chosen[0].count
    indices = _selected(total, selection, skip, name)
    wanted = frozenset(indices)

    def items() -> Iterator[ScanItem]:
        for bs in iter_scans(path, defaults, topic=chosen[0].name, base_frame=base_frame, keep_going=True):
            if bs.index not in wanted:
                continue
            t = bs.stamp_ns / 1e9
            if bs.scan is None:
                yield ScanItem(bs.index, t, None, str(bs.error))
            else:
                yield ScanItem(bs.index, t, bs.scan, inputs=echo(bs) if echo else {})

    return ScanSource(indices, total, items)
