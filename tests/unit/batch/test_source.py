"""Reading a batch's scans from a CARMEN log: every record, bad ones as errors, resume's skips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from localizer.batch.output import LineWriter, resume_records
from localizer.batch.source import carmen_source
from localizer.core.scan import BeamDefaults
from localizer.core.selection import ScanSelection
from localizer.errors import InputError
from localizer.io.carmen import parse_carmen
from tests.support.carmenlog import write_log


def test_items_match_the_single_record_reader(tmp_path: Path) -> None:
    text = write_log(tmp_path / "r.log", n=4).read_text()
    src = carmen_source(text, "r.log", BeamDefaults())
    items = list(src.items())
    assert src.indices == (0, 1, 2, 3) and [it.index for it in items] == [0, 1, 2, 3]
    for it in items:
        scan, pose = parse_carmen(text, "r.log", BeamDefaults(), index=it.index)
        assert np.array_equal(it.scan.ranges, scan.ranges) and it.scan.range_max == scan.range_max == 6.0
        assert it.truth == pose and it.t == float(it.index)


def test_a_bad_record_is_an_error_item_naming_its_line_and_the_others_are_read(tmp_path: Path) -> None:
    text = write_log(tmp_path / "r.log", n=4, bad=(1,)).read_text()
    with pytest.raises(InputError):
        parse_carmen(text, "r.log", BeamDefaults(), index=0)  # the whole-log reader stops at it
    items = list(carmen_source(text, "r.log", BeamDefaults()).items())
    assert [it.scan is None for it in items] == [False, True, False, False]
    assert items[1].error.startswith("r.log: line 4: FLASER with 16 readings needs 27 fields")
    assert items[1].t == 1.0


def test_selection_and_skips(tmp_path: Path) -> None:
    text = write_log(tmp_path / "r.log", n=6).read_text()
    src = carmen_source(text, "r.log", BeamDefaults(), ScanSelection(1, None, 2), skip=frozenset({3}))
    assert src.indices == (1, 5) and src.total == 6 and [it.index for it in src.items()] == [1, 5]
    with pytest.raises(InputError, match="selection is empty"):
        carmen_source(text, "r.log", BeamDefaults(), ScanSelection(10, 12))


def test_resume_drops_a_partial_last_line(tmp_path: Path) -> None:
    out = tmp_path / "o.jsonl"
    w = LineWriter(str(out))
    w.write('{"scan":0,"status":"feasible"}\n')
    w.write('{"scan":2,"status":"error","error":"x"}\n')
    w.close()
    with out.open("a") as fh:
        fh.write('{"scan":3,"sta')
    assert [r["scan"] for r in resume_records(out)] == [0, 2]
    assert out.read_text().endswith('"x"}\n')  # the partial line is gone from the file
    assert resume_records(tmp_path / "none.jsonl") == []
    out.write_text('{"scan":0}\nnot json\n')
    with pytest.raises(InputError, match="line 2"):
        resume_records(out)
