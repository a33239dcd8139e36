"""The same inputs and options give byte-identical outputs: summary, boxes (CSV and JSON), SVG.

Runs are repeated in the same process and in fresh interpreters with different
hash seeds (set and dict order must not leak into an output), with
``--no-timings`` so that the summary holds no wall time.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from localize_cli.app import app
from typer.testing import CliRunner

from tests.support import paths

MAPS = paths.MAPS
DATASETS = paths.DATASETS
ROOM = str(MAPS / "two-corridors-equal.yaml")
SCAN = str(DATASETS / "two-corridors-equal.csv")


def sivia_outputs(folder: Path, invoke) -> dict[str, bytes]:
    """Run one sivia with every output; return the bytes of each."""
    folder.mkdir()
    args = [
        "sivia",
        ROOM,
        SCAN,
        "--no-timings",
        "--truth",
        "1,1.2,20deg",
        "--boxes",
        str(folder / "boxes.csv"),
        "--plot",
        str(folder / "plot.svg"),
        "-o",
        str(folder / "out.json"),
    ]
    invoke(args)
    json_args = ["sivia", ROOM, SCAN, "--no-timings", "--boxes", str(folder / "boxes.json"), "-o", "-"]
    stdout = invoke(json_args)
    text = invoke(["sivia", ROOM, SCAN, "--no-timings", "--format", "text"])
    out = {p.name: p.read_bytes() for p in sorted(folder.iterdir())}
    out["stdout.json"], out["stdout.txt"] = stdout, text
    return out


def in_process(args: list[str]) -> bytes:
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.stderr
    return res.stdout_bytes


def test_sivia_outputs_are_byte_identical_in_process(tmp_path: Path) -> None:
    first = sivia_outputs(tmp_path / "a", in_process)
    second = sivia_outputs(tmp_path / "b", in_process)
    assert set(first) == {"boxes.csv", "boxes.json", "out.json", "plot.svg", "stdout.json", "stdout.txt"}
    for name in first:
        assert first[name] == second[name], name
    assert first["out.json"].replace(b"\n", b"") and b"solver_time_s" not in first["out.json"]
    svg = first["plot.svg"]
    assert b"<dc:date>" not in svg  # fixed metadata: no date, a fixed creator, hashed ids salted
    assert b"localize" in svg


def localize_command() -> list[str]:
    script = Path(sys.executable).parent / "localize"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "from localize_cli.app import main; main()"]


def digest_run(folder: Path, hash_seed: str) -> dict[str, str]:
    folder.mkdir()
    env = {**os.environ, "PYTHONHASHSEED": hash_seed}
    outputs = ["--boxes", str(folder / "boxes.csv"), "--plot", str(folder / "plot.svg")]
    cmd = [*localize_command(), "sivia", ROOM, SCAN, "--no-timings", *outputs, "-o", str(folder / "out.json")]
    subprocess.run(cmd, check=True, env=env, capture_output=True, timeout=120)
    sim = [*localize_command(), "simulate", ROOM, "--pose", "2,1,0.3", "--seed", "7"]
    sim += ["-o", str(folder / "s.csv")]
    subprocess.run(sim, check=True, env=env, capture_output=True, timeout=120)
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_outputs_do_not_depend_on_the_hash_seed(tmp_path: Path) -> None:
    a = digest_run(tmp_path / "a", "1")
    b = digest_run(tmp_path / "b", "4242")
    assert set(a) == {"boxes.csv", "out.json", "plot.svg", "s.csv"}
    assert a == b


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", ROOM, "--pose", "2,1,0.3", "--seed", "11", "--outliers", "3"],
        ["simulate", str(MAPS / "landmarks.yaml"), "--pose", "4,3,1", "--bearings", "--seed", "5"],
        ["map", "show", str(MAPS / "office.yaml")],
        ["map", "import", str(MAPS / "office.yaml")],
    ],
    ids=["simulate ranges", "simulate bearings", "map show", "map import"],
)
def test_other_commands_are_deterministic(args: list[str]) -> None:
    runs = [CliRunner().invoke(app, ["-q", *args]) for _ in range(2)]
    assert all(r.exit_code == 0 for r in runs), runs[0].stderr
    assert runs[0].stdout_bytes == runs[1].stdout_bytes
    assert runs[0].stdout_bytes


def test_a_different_seed_gives_a_different_scan() -> None:
    """The determinism above is not the output of a constant: the seed matters."""
    one, two = (
        CliRunner().invoke(app, ["simulate", ROOM, "--pose", "2,1,0.3", "--seed", s]).stdout
        for s in ("1", "2")
    )
    assert one != two
