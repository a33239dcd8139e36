"""Batch localization over the Radish logs (ACES, Freiburg 101): jobs 1 vs 2, a Dask cluster, kills.

Every scan of a log is far too slow with the numpy engine, so a subset is run
(``--scans``, default 20 scans spread over each log) with fast bounds and a
per-scan ``--time-limit`` (the pavings stay guaranteed, flagged incomplete):
range ``0.2 m + 1 %``, beam ``±0.5°`` (``--beam-width 1deg``), 30 % outliers,
``--eps 0.25 --eps-theta 3deg``, against the segment map.

Printed per log: wall time of ``--jobs 1``, ``--jobs 2`` and ``--dask`` on a
2-worker ``LocalCluster`` (processes), with ratios to ``--jobs 1`` measured in
the same process; then two kill tests, each completed with ``--resume``:
SIGKILL of a Dask worker mid-batch (the nanny restarts it, Dask reschedules
its tasks), and Ctrl-C (SIGINT) of the local batch. Outputs are compared by
scan indices, and byte for byte on the scans that are complete in both runs
(a time limit makes the others depend on the machine's load).

Data: Radish / University of Freiburg corrected CARMEN logs (../shared/data/README.md).
Run:  python benchmarks/batch_radish.py --env aces --scans ::22 --time-limit 2
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "radish"
LOCALIZE = str(Path(sys.executable).parent / "localize")
STEP = {"aces": 22, "freiburg-101": 15}  # 20 scans of 440 and of 292
FAST = ["--range-error", "0.2+1%", "--beam-width", "1deg", "--outliers", "30%"]
FAST += ["--eps", "0.25", "--eps-theta", "3deg", "--no-timings"]


def command(env: str, scans: str, limit: float, out: Path, *extra: str) -> list[str]:
    return [
        LOCALIZE,
        "-q",
        "sivia",
        str(DATA / f"{env}_segments.csv"),
        str(DATA / f"{env}-corrected.log.gz"),
        "--scans",
        scans,
        "--time-limit",
        str(limit),
        *FAST,
        "-o",
        str(out),
        *extra,
    ]


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def records(path: Path) -> dict[int, dict]:
    return {r["scan"]: r for r in map(json.loads, path.read_text().splitlines())}


def compare(a: Path, b: Path) -> str:
    ra, rb = records(a), records(b)
    both = [
        k for k in ra if k in rb and ra[k].get("stats", {}).get("complete") and rb[k]["stats"]["complete"]
    ]
    same = sum(ra[k] == rb[k] for k in both)
    lines = b.read_text().splitlines()
    order = [json.loads(ln)["scan"] for ln in lines]
    return (
        f"scans {'equal' if ra.keys() == rb.keys() else 'DIFFER'}, "
        f"each once: {len(order) == len(set(order))}, "
        f"complete in both {len(both)}, identical {same}"
    )


def wait_lines(path: Path, n: int, proc: subprocess.Popen, timeout: float = 300) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if path.exists() and path.read_text().count("\n") >= n:
            return
        time.sleep(0.05)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=["aces", "freiburg-101", "both"], default="both")
    p.add_argument("--scans", help="START:STOP[:STEP] of the log's laser records [20 spread over it]")
    p.add_argument("--time-limit", type=float, default=2.0, help="per scan (s)")
    p.add_argument("--no-kill", action="store_true", help="skip the kill tests")
    a = p.parse_args()
    if not DATA.is_dir():
        print(f"radish data not found at {DATA}: nothing to run", file=sys.stderr)
        return
    from distributed import Client, LocalCluster

    envs = ["aces", "freiburg-101"] if a.env == "both" else [a.env]
    print(f"cores: {os.cpu_count()} (shared machine); time limit {a.time_limit} s per scan")
    with (
        TemporaryDirectory() as tmp,
        LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster,
    ):
        d = Path(tmp)
        addr = cluster.scheduler_address
        print(
            "| log | scans | jobs 1 (s) | jobs 2 (s) | dask 2 (s) | jobs 2 / jobs 1 | dask / jobs 1 |"
        )
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for env in envs:
            scans = a.scans or f"::{STEP[env]}"
            ref = d / f"{env}-1.jsonl"
            t1 = timed(command(env, scans, a.time_limit, ref, "--jobs", "1"))
            t2 = timed(command(env, scans, a.time_limit, d / f"{env}-2.jsonl", "--jobs", "2"))
            td = timed(command(env, scans, a.time_limit, d / f"{env}-d.jsonl", "--dask", addr))
            n = len(records(ref))
            print(f"| {env} | {n} | {t1:.1f} | {t2:.1f} | {td:.1f} | {t2 / t1:.2f} | {td / t1:.2f} |")
            print(f"  jobs 2 vs 1: {compare(ref, d / f'{env}-2.jsonl')}")
            print(f"  dask vs 1:   {compare(ref, d / f'{env}-d.jsonl')}")
            if a.no_kill:
                continue
            # A Dask worker killed mid-batch.
            out = d / f"{env}-dk.jsonl"
            proc = subprocess.Popen(
                command(env, scans, a.time_limit, out, "--dask", addr), stderr=subprocess.PIPE
            )
            wait_lines(out, 2, proc)
            with Client(addr) as c:
                pids = c.run(os.getpid)
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            _, err = proc.communicate()
            print(
                f"  dask worker {victim} SIGKILLed after 2 lines: exit {proc.returncode}, "
                f"{len(records(out))} lines; {err.decode().strip()[-200:]}"
            )
            subprocess.run(command(env, scans, a.time_limit, out, "--dask", addr, "--resume"), check=False)
            print(f"  after --resume: {compare(ref, out)}")
            # Ctrl-C of the local batch.
            out = d / f"{env}-ck.jsonl"
            proc = subprocess.Popen(
                command(env, scans, a.time_limit, out, "--jobs", "2"), stderr=subprocess.PIPE
            )
            wait_lines(out, 3, proc)
            os.kill(proc.pid, signal.SIGINT)
            _, err = proc.communicate()
            text = out.read_text()
            print(
                f"  Ctrl-C after 3 lines: exit {proc.returncode}, {text.count(chr(10))} whole lines, "
                f"ends with a newline: {text.endswith(chr(10))}"
            )
            subprocess.run(command(env, scans, a.time_limit, out, "--jobs", "2", "--resume"), check=True)
            print(f"  after --resume: {compare(ref, out)}")


if __name__ == "__main__":
    main()
