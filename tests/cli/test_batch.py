"""``localize sivia MAP LOG --all-scans``: JSON Lines, worker processes, Dask, errors, resume, Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.carmenlog import FAST, write_log, write_room
from tests.support.cli import run, stderr_lines


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, str, str]:
    d = tmp_path_factory.mktemp("batch")
    room = str(write_room(d / "room.yaml"))
    return room, str(write_log(d / "run.log", n=6)), str(write_log(d / "bad.log", n=5, bad=(2,)))


def batch(room: str, log: str, *extra: str) -> list[str]:
    return ["-q", "sivia", room, log, "--all-scans", *FAST, "--no-timings", *extra]


@pytest.fixture(scope="module")
def reference(files: tuple[str, str, str]) -> str:
    """The output of one process, the reference of the others."""
    room, log, _ = files
    res = run(batch(room, log, "--jobs", "1", "--truth-from-log"))
    assert res.exit_code == 0, res.stderr
    return res.stdout


def test_one_line_per_scan_each_the_single_scan_summary(files, reference: str) -> None:
    room, log, _ = files
    lines = reference.splitlines()
    assert len(lines) == 6
    for k, line in enumerate(lines):
        rec = json.loads(line)
        assert rec["scan"] == k and rec["t"] == float(k) and rec["status"] == "feasible"
        # The logged pose is the true one: the guarantee says it is covered.
        assert rec["truth"]["covered"] is True and rec["truth"]["distance"] == 0.0
        single = run(["-q", "sivia", room, log, *FAST, "--no-timings", "--scan-index", str(k)])
        assert single.exit_code == 0
        doc = {key: v for key, v in rec.items() if key not in ("scan", "t", "truth")}
        assert doc == json.loads(single.stdout)


def test_two_worker_processes_give_the_same_bytes(files, reference: str, tmp_path: Path) -> None:
    room, log, _ = files
    out = tmp_path / "o.jsonl"
    res = run(batch(room, log, "--jobs", "2", "--truth-from-log", "-o", str(out)))
    assert res.exit_code == 0 and res.stdout == ""
    assert out.read_text() == reference


def test_a_bad_record_is_an_error_line_and_the_batch_goes_on(files, tmp_path: Path) -> None:
    room, _, bad = files
    summary = tmp_path / "s.json"
    res = run(batch(room, bad, "--jobs", "2", "--summary", str(summary)))
    assert res.exit_code == 0
    recs = [json.loads(ln) for ln in res.stdout.splitlines()]
    assert [r["scan"] for r in recs] == [0, 1, 2, 3, 4]
    assert [r["status"] for r in recs] == ["feasible", "feasible", "error", "feasible", "feasible"]
    assert "line 6" in recs[2]["error"] and "needs 27 fields" in recs[2]["error"]
    assert stderr_lines(res) == ["localize: 1 of 5 scans failed (status: error in their lines)"]
    s = json.loads(summary.read_text())
    assert (s["scans"], s["localized"], s["errors"], s["error_scans"], s["complete"]) == (5, 4, 1, [2], 4)
    assert s["times"]["median_s"] > 0 and s["times"]["p90_s"] >= s["times"]["median_s"]


def test_resume_after_a_cut_file_gives_the_uninterrupted_output(
    files, reference: str, tmp_path: Path
) -> None:
    room, log, _ = files
    lines = reference.splitlines(keepends=True)
    out = tmp_path / "o.jsonl"
    out.write_text("".join(lines[:2]) + lines[2][: len(lines[2]) // 2])  # cut in the middle of a line
    res = run(batch(room, log, "--jobs", "2", "--truth-from-log", "-o", str(out), "--resume"))
    assert res.exit_code == 0
    assert out.read_text() == reference


def test_progress_goes_to_stderr_only(files, reference: str) -> None:
    room, log, _ = files
    res = run(batch(room, log, "--jobs", "1", "--truth-from-log")[1:])  # without -q
    assert res.stdout == reference
    assert any("6/6 scans" in ln and "0 failed" in ln for ln in stderr_lines(res))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--boxes", "b.csv"], "--boxes: applies to one scan"),
        (["--scan-index", "1"], "--scan-index: applies to one scan"),
        (["--resume"], "--resume: needs an output file"),
    ],
)
def test_options_of_one_scan_are_refused(files, extra: list[str], message: str) -> None:
    room, log, _ = files
    res = run(batch(room, log, *extra))
    assert res.exit_code == 2 and len(stderr_lines(res)) == 1
    assert stderr_lines(res)[0].startswith(f"localize: error: {message}")


def test_batch_options_need_a_batch(files) -> None:
    room, log, _ = files
    res = run(["sivia", room, log, "--resume"])
    assert res.exit_code == 2 and stderr_lines(res)[0].startswith("localize: error: --resume: needs a batch")


def test_dask_without_dask_installed_says_how_to_install_it(files, monkeypatch) -> None:
    room, log, _ = files
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed now fails
    res = run(batch(room, log, "--dask", "tcp://127.0.0.1:8786"))
    assert res.exit_code == 2
    assert stderr_lines(res) == ["localize: error: --dask: needs Dask: pip install 'localize[dask]'"]


def test_ctrl_c_stops_with_130_and_leaves_only_whole_lines(files, tmp_path: Path) -> None:
    room, _, _ = files
    # About 5 s of work on two cores: interrupted well before the end, however fast the engine.
    log = write_log(tmp_path / "long.log", n=200)
    out = tmp_path / "o.jsonl"
    slow = ["--range-error", "0.02+1%", "--beam-width", "4deg", "--eps", "0.005", "--eps-theta", "0.25deg"]
    localize = str(Path(sys.executable).parent / "localize")
    # A test run started in the background inherits SIGINT ignored: give the child the
    # default disposition, as an interactive shell would.
    proc = subprocess.Popen(
        [localize, "-q", "sivia", room, str(log), "--all-scans", *slow, "--jobs", "2", "-o", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.read_text().count("\n") >= 1:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the batch ended before it could be interrupted"
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "localize: interrupted"
    text = out.read_text()
    assert text.endswith("\n")
    recs = [json.loads(ln) for ln in text.splitlines()]
    assert 1 <= len(recs) < 200 and [r["scan"] for r in recs] == list(range(len(recs)))


def test_a_dask_cluster_gives_the_local_output(files, reference: str, tmp_path: Path) -> None:
    distributed = pytest.importorskip(
        "distributed", reason="Dask is not installed (pip install -e '.[dask]')"
    )
    room, log, _ = files
    out = tmp_path / "o.jsonl"
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        res = run(batch(room, log, "--truth-from-log", "--dask", cluster.scheduler_address, "-o", str(out)))
    assert res.exit_code == 0, res.stderr
    assert out.read_text() == reference


def test_a_ros_bag_batch_gives_each_scan_of_the_topic(files, tmp_path: Path) -> None:
    """The log's scans as LaserScan messages: the same sets as the CARMEN batch, the bag echoed."""
    import numpy as np

    from localizer.io.carmen import read_carmen_log
    from tests.support import bagwriter

    room, log, _ = files
    records = read_carmen_log(Path(log).read_text(), log).records[:3]
    msgs = [
        (
            k * 10**9 + 1,
            bagwriter.laserscan(
                (k + 1) * 10**9, r.ranges, float(r.angles[0]), float(r.angles[1] - r.angles[0]), range_max=6.0
            ),
        )
        for k, r in enumerate(records)
    ]
    bag = bagwriter.write_bag(tmp_path, "run", "ros1", {"/scan": ("sensor_msgs/msg/LaserScan", msgs)})
    res = run(batch(room, str(bag), "--jobs", "1"))
    assert res.exit_code == 0, res.stderr
    recs = [json.loads(ln) for ln in res.stdout.splitlines()]
    assert [(r["scan"], r["t"], r["inputs"]["scan_topic"]) for r in recs] == [
        (0, 1.0, "/scan"),
        (1, 2.0, "/scan"),
        (2, 3.0, "/scan"),
    ]
    carmen = [json.loads(ln) for ln in run(batch(room, log, "--scans", "0:3")).stdout.splitlines()]
    for a, b in zip(recs, carmen, strict=True):
        assert a["stats"]["inside_boxes"] == b["stats"]["inside_boxes"]
        assert np.isclose(a["stats"]["outer_volume"], b["stats"]["outer_volume"])
    res = run(batch(room, str(bag), "--truth-from-log"))
    assert res.exit_code == 2 and "--truth-from-log: ROS bags have no logged pose" in res.stderr
