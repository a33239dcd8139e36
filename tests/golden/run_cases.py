"""Run the golden cases in-process and collect what each one produced.

``python -m tests.golden.run_cases --record`` rewrites ``expected/`` (do it in a
commit of its own, saying why the outputs changed).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from tests.golden.cases import CASES

ROOT = Path(__file__).resolve().parents[2]
EXPECTED = Path(__file__).resolve().parent / "expected"


def _write_room_grid(folder: Path) -> None:
    """A small ROS map_server grid (room, pillar, a diagonal wall), written byte for byte."""
    px = np.full((40, 60), 254, dtype=np.uint8)
    px[0, :] = px[-1, :] = px[:, 0] = px[:, -1] = 0
    px[15:21, 20:26] = 0
    for k in range(12):
        px[25 + k, 35 + k] = 0
    px[30:35, 5:10] = 205
    header = b"P5\n60 40\n255\n"
    (folder / "room.pgm").write_bytes(header + px.tobytes())
    (folder / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [-0.5, -0.25, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )


def run_case(name: str, tmp: Path) -> dict[str, str]:
    """Outputs of one case: ``step<k>.stdout`` (with the exit code) and every file it wrote."""
    from localize_cli.app import app

    _write_room_grid(tmp)
    before = {p.name for p in tmp.iterdir()}
    subs = {"{tmp}": str(tmp), "{maps}": str(ROOT / "maps"), "{datasets}": str(ROOT / "datasets")}
    produced: dict[str, str] = {}
    for k, step in enumerate(CASES[name]):
        args = []
        for a in step:
            for key, val in subs.items():
                a = a.replace(key, val)
            args.append(a)
        res = CliRunner().invoke(app, args)
        # Paths differ between machines: only the part below the case folder is kept.
        out = res.stdout.replace(str(tmp), "{tmp}").replace(str(ROOT), "{root}")
        err = res.stderr.replace(str(tmp), "{tmp}").replace(str(ROOT), "{root}")
        produced[f"step{k}.out"] = f"exit {res.exit_code}\n--- stdout\n{out}--- stderr\n{err}"
    for p in sorted(tmp.iterdir()):
        if p.name not in before:
            produced[p.name] = p.read_text().replace(str(tmp), "{tmp}").replace(str(ROOT), "{root}")
    return produced


def record() -> None:
    """Rewrite ``expected/`` from the current code."""
    if EXPECTED.exists():
        shutil.rmtree(EXPECTED)
    for name in CASES:
        with tempfile.TemporaryDirectory() as d:
            outputs = run_case(name, Path(d))
        folder = EXPECTED / name
        folder.mkdir(parents=True)
        for fname, text in outputs.items():
            (folder / fname).write_text(text)
        print(f"{name}: {len(outputs)} files", file=sys.stderr)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--record", action="store_true", help="rewrite expected/")
    if parser.parse_args().record:
        record()
