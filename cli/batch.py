"""``localize sivia MAP LOG --all-scans`` / ``--scans A:B``: one localization per scan (JSON Lines)."""

from __future__ import annotations

import logging
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import typer
from localize_cli import ros
from localize_cli.errors import EXIT_BAD_INPUT, state

from localizer.core.bounds import Domain, OutlierAllowance
from localizer.core.selection import ScanSelection
from localizer.errors import InputError

if TYPE_CHECKING:  # names for annotations; the modules load when a command runs
    from localizer.batch.job import ScanItem
    from localizer.batch.source import ScanSource
    from localizer.core.scan import BeamDefaults
    from localizer.ranges.options import SiviaOptions

log = logging.getLogger("localizer")


@dataclass(frozen=True)
class BatchRequest:
    """What the ``sivia`` command hands over for a batch (typed values of its options)."""

    map_file: str
    scan_file: str
    selection: ScanSelection
    defaults: BeamDefaults
    outliers: OutlierAllowance
    domain: Domain | None
    options: SiviaOptions
    inputs: dict[str, Any]
    topic: str | None
    base_frame: str
    output: str
    summary: str | None
    jobs: int | None
    dask: str | None
    resume: bool
    truth_from_log: bool
    timings: bool


class _Progress:
    """``scans done / total``, rate, ETA and failures on stderr, about once a second."""

    def __init__(self, total: int, enabled: bool, every_s: float = 1.0):
        self.total, self.enabled, self.every_s = total, enabled, every_s
        self.start = time.perf_counter()
        self.last = -math.inf
        self.done = self.failed = 0

    def __call__(self, record: dict[str, Any]) -> None:
        self.done += 1
        from localizer.batch.job import ERROR

        self.failed += record.get("status") == ERROR
        now = time.perf_counter()
        if self.enabled and (now - self.last >= self.every_s or self.done == self.total):
            self.last = now
            rate = self.done / max(now - self.start, 1e-9)
            eta = (self.total - self.done) / rate
            sys.stderr.write(
                f"localize: {self.done}/{self.total} scans  {rate:.2f} scans/s  "
                f"ETA {eta:.0f} s  {self.failed} failed\n"
            )
            sys.stderr.flush()


def _source(req: BatchRequest, skip: frozenset[int]) -> ScanSource:
    from localizer.batch.source import bag_source, carmen_source
    from localizer.io.kinds import is_bag, looks_like_carmen
    from localizer.io.text import read_gzip_text, read_text

    if req.scan_file == "-":
        raise InputError("a batch reads a log or bag file, not standard input", "SCAN")
    if is_bag(req.scan_file):
        if req.truth_from_log:
            raise InputError("ROS bags have no logged pose: it needs a CARMEN log", "--truth-from-log")
        return bag_source(
            req.scan_file,
            req.defaults,
            req.selection,
            topic=req.topic,
            base_frame=req.base_frame,
            skip=skip,
            echo=ros.bag_inputs,
        )
    if req.topic is not None:
        raise InputError("selects a LaserScan topic of a ROS bag only", "--topic", req.scan_file)
    name = req.scan_file
    text, source = (read_gzip_text(name), name) if name.endswith(".gz") else read_text(name)
    if not looks_like_carmen(text) and not name.endswith((".log", ".log.gz")):
        raise InputError("a batch needs a CARMEN log or a ROS bag", source)
    return carmen_source(text, source, req.defaults, req.selection, req.options.range_max, skip)


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_batch(req: BatchRequest) -> None:
    """Localize every selected scan; lines in scan order; exit 0 when any scan was localized."""
    from localizer.batch.cluster import connect, dask_available, run_dask
    from localizer.batch.job import ERROR, BatchContext, error_record, localize_scan, record_line
    from localizer.batch.local import run_inline, run_processes
    from localizer.batch.output import LineWriter, resume_records
    from localizer.batch.totals import totals
    from localizer.io.jsontext import to_json
    from localizer.io.load import load_map
    from localizer.io.outputs import check_destinations, write_text_atomic

    if req.resume and req.output == "-":
        raise InputError("needs an output file (-o FILE) to resume", "--resume")
    if req.dask is not None and req.jobs is not None:
        raise InputError("a Dask cluster has its own workers: give --jobs or --dask, not both", "--jobs")
    if req.dask is not None and not dask_available():
        raise InputError("needs Dask: pip install 'localize[dask]'", "--dask")
    check_destinations({"--output": req.output, "--summary": req.summary})
    m = load_map(req.map_file)
    earlier = resume_records(req.output) if req.resume else []
    source = _source(req, frozenset(r["scan"] for r in earlier))
    if earlier:
        log.info("resuming: %d scans already done, %d to go", len(earlier), len(source.indices))
    ctx = BatchContext(
        m, req.domain, req.options, req.outliers, req.inputs, req.scan_file, req.timings, req.truth_from_log
    )
    # Connected before the output is opened: a scheduler out of reach leaves the file as it was.
    client = connect(req.dask) if req.dask is not None and source.indices else None
    progress = _Progress(len(source.indices), not state.get("quiet", False))
    records: list[dict[str, Any]] = []
    writer = LineWriter(req.output, append=req.resume)

    def emit(record: dict[str, Any]) -> None:
        writer.write(record_line(record, req.timings))
        records.append(record)
        progress(record)

    def lost(item: ScanItem, message: str) -> dict[str, Any]:
        return error_record(item, message)

    try:
        if not source.indices:
            pass
        elif client is not None:
            run_dask(client, localize_scan, ctx, source.items(), emit, lost)
        else:
            jobs = min(req.jobs or _cores(), len(source.indices))
            if jobs == 1:
                run_inline(localize_scan, ctx, source.items(), emit)
            else:
                run_processes(localize_scan, ctx, source.items(), jobs, emit, lost)
    finally:
        writer.close()
        if client is not None:
            client.close()
    everything = earlier + records
    if req.summary is not None:
        write_text_atomic(req.summary, to_json({**totals(everything), "resumed": len(earlier)}))
    failed = sum(1 for r in records if r.get("status") == ERROR)
    if failed:
        log.error("%d of %d scans failed (status: error in their lines)", failed, len(records))
    if everything and all(r.get("status") == ERROR for r in everything):
        raise typer.Exit(EXIT_BAD_INPUT)
