"""Safety: YAML never constructs objects; no input names a file to write; outputs are all or nothing.

- YAML is loaded by the safe loader: a tag that would build a Python object
  (and so run code) is an error, and a key repeated in a mapping is refused.
- Nothing is written beside the inputs, nor to a path read from an input (the
  image of a ROS map is only ever read).
- Outputs go through a temporary file in their folder and a rename, all at the
  end: a failing or interrupted run leaves no new file, no half file and no
  temporary file, and an existing file keeps its content.
- Ctrl-C during a long paving stops it with exit 130 and one line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from localize_cli.app import app
from typer.testing import CliRunner

from localizer.errors import InputError
from localizer.io.outputs import OutputBatch
from localizer.io.text import UniqueKeyLoader, load_yaml
from tests.support import paths

MAPS = paths.MAPS
DATASETS = paths.DATASETS
ROOM = str(MAPS / "two-corridors.yaml")
SCAN = str(DATASETS / "two-corridors.csv")


def run(args: list[str], input: str | None = None):
    return CliRunner().invoke(app, args, input=input)


def stderr_lines(res) -> list[str]:
    return [ln for ln in res.stderr.splitlines() if ln.strip()]


def temporaries(folder: Path) -> list[Path]:
    return sorted(folder.glob(".localize-*"))


# --- YAML -------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "payload",
    [
        "!!python/object/apply:os.system ['touch {marker}']",
        "!!python/object/new:subprocess.Popen [['touch', '{marker}']]",
        "!!python/name:os.system",
        "!!python/module:os",
    ],
)
def test_yaml_tags_never_construct_objects(tmp_path: Path, payload: str) -> None:
    marker = tmp_path / "pwned"
    p = tmp_path / "m.yaml"
    p.write_text(f"name: x\nfacets: {payload.format(marker=marker)}\n")
    res = run(["map", "show", str(p)])
    assert res.exit_code == 2
    assert stderr_lines(res) == [stderr_lines(res)[0]] and "could not determine a constructor" in res.stderr
    assert not marker.exists()


def test_the_loader_is_the_safe_one() -> None:
    assert issubclass(UniqueKeyLoader, yaml.SafeLoader) or issubclass(UniqueKeyLoader, yaml.CSafeLoader)
    assert not issubclass(UniqueKeyLoader, (yaml.FullLoader, yaml.UnsafeLoader))


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("facets: [[0, 0, 1, 0]]\nname: a\nname: b\n", "line 3"),
        ("landmarks:\n  - {id: A, x: 1, x: 2, y: 0}\n", "line 2"),
        (
            "free_space:\n  - exterior: [[0, 0], [1, 0], [0, 1]]\n    exterior: [[0, 0], [2, 0], [0, 2]]\n",
            "line 3",
        ),
    ],
)
def test_duplicate_keys_are_refused_with_their_line(text: str, where: str) -> None:
    with pytest.raises(InputError) as info:
        load_yaml(text, "m.yaml")
    assert str(info.value).startswith(f"m.yaml: {where}: invalid YAML: duplicate key")


def test_merge_keys_may_be_overridden() -> None:
    """'<<' merges are not duplicates: a later key overrides a merged one, as YAML says."""
    doc = load_yaml("base: &b {x: 1, y: 2}\npoint:\n  <<: *b\n  y: 3\n", "m.yaml")
    assert doc["point"] == {"x": 1, "y": 3}


# --- nothing written beside the inputs, nor where an input points --------------------------------


def listing(folder: Path) -> dict[str, bytes]:
    """Every file of ``folder`` with its content (folders as ``b"/"``)."""
    return {p.name: b"/" if p.is_dir() else p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_run_writes_nothing_beside_its_inputs(tmp_path: Path) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    (inputs / "room.yaml").write_bytes(Path(ROOM).read_bytes())
    (inputs / "scan.csv").write_bytes(Path(SCAN).read_bytes())
    before = listing(inputs)
    res = run(["sivia", str(inputs / "room.yaml"), str(inputs / "scan.csv"), "--max-boxes", "500"])
    assert res.exit_code == 0, res.stderr
    assert listing(inputs) == before


def test_the_image_a_ros_map_names_is_only_read(tmp_path: Path) -> None:
    image = tmp_path / "grid.pgm"
    image.write_text("P2\n4 3\n255\n0 0 0 0\n0 254 254 0\n0 0 0 0\n")
    (tmp_path / "grid.yaml").write_text(
        f"image: {image}\nresolution: 0.5\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    before, mtime = listing(tmp_path), image.stat().st_mtime_ns
    out = tmp_path / "out"
    out.mkdir()
    res = run(["-q", "map", "import", str(tmp_path / "grid.yaml"), "-o", str(out / "m.yaml")])
    assert res.exit_code == 0, res.stderr
    assert listing(tmp_path) == {**before, "out": b"/"}
    assert image.stat().st_mtime_ns == mtime
    assert [p.name for p in out.iterdir()] == ["m.yaml"]


# --- all outputs or none ------------------------------------------------------------------------------


def test_a_bad_destination_is_refused_before_the_solve(tmp_path: Path) -> None:
    boxes, summary = tmp_path / "boxes.csv", tmp_path / "summary.json"
    t0 = time.perf_counter()
    bad = tmp_path / "no" / "p.svg"
    res = run(["sivia", ROOM, SCAN, "--boxes", str(boxes), "-o", str(summary), "--plot", str(bad)])
    assert res.exit_code == 2
    assert stderr_lines(res) == [f"localize: error: --plot: {bad}: folder does not exist"]
    assert time.perf_counter() - t0 < 5  # no solve happened
    assert not boxes.exists() and not summary.exists() and not temporaries(tmp_path)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--boxes", "-"], "standard output is already taken by --output"),
        (["--boxes", "{d}/x.svg", "--plot", "{d}/x.svg"], "the same file is already taken by --boxes"),
        (["--boxes", "{d}"], "is a folder, not a file"),
    ],
)
def test_clashing_destinations_are_refused(tmp_path: Path, extra: list[str], message: str) -> None:
    res = run(["sivia", ROOM, SCAN, *[a.format(d=tmp_path) for a in extra]])
    assert res.exit_code == 2
    assert len(stderr_lines(res)) == 1 and message in res.stderr
    assert not list(tmp_path.iterdir())


def test_a_failure_while_rendering_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The plot fails after the boxes are rendered: neither file appears, no temporary is left."""
    import localizer.plot.paving

    def broken(*_args: object, **_kwargs: object) -> str:
        raise RuntimeError("renderer broke")

    monkeypatch.setattr(localizer.plot.paving, "localization_svg", broken)
    boxes, out = tmp_path / "boxes.csv", tmp_path / "summary.json"
    res = run(["sivia", ROOM, SCAN, "--boxes", str(boxes), "--plot", str(tmp_path / "p.svg"), "-o", str(out)])
    assert res.exit_code == 3
    assert stderr_lines(res) == [
        "localize: internal error: RuntimeError: renderer broke (rerun with --debug for the traceback)"
    ]
    assert list(tmp_path.iterdir()) == []


def test_an_existing_file_keeps_its_content_when_a_run_fails(tmp_path: Path) -> None:
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("precious\n")
    res = run(["sivia", ROOM, str(tmp_path / "missing.csv"), "--boxes", str(boxes)])
    assert res.exit_code == 2
    assert boxes.read_text() == "precious\n" and not temporaries(tmp_path)


def test_an_interrupted_batch_removes_its_temporaries(tmp_path: Path) -> None:
    def chunks():
        yield "x_lo,x_hi\n"
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt), OutputBatch() as out:
        out.add(tmp_path / "first.txt", "written first\n")
        out.add(tmp_path / "second.txt", chunks())
    assert list(tmp_path.iterdir()) == []


def test_a_committed_file_has_the_usual_mode(tmp_path: Path) -> None:
    with OutputBatch() as out:
        out.add(tmp_path / "f.txt", "x\n")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "f.txt").stat().st_mode & 0o777 == 0o666 & ~umask


# --- Ctrl-C ------------------------------------------------------------------------------------------


def localize_command() -> list[str]:
    script = Path(sys.executable).parent / "localize"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "from localize_cli.app import main; main()"]


def test_ctrl_c_stops_a_long_paving_with_130_and_no_file(tmp_path: Path) -> None:
    """A run that takes tens of seconds, interrupted once its progress shows: exit 130 at once."""
    boxes, out = tmp_path / "boxes.csv", tmp_path / "summary.json"
    cmd = [*localize_command(), "sivia", str(MAPS / "hall.yaml"), str(DATASETS / "hall.csv")]
    # Finer than the default: the paving alone takes tens of seconds, so the interrupt lands in it.
    cmd += ["--outliers", "16", "--domain=-0.5:5,-0.5:6", "--eps", "0.01"]
    cmd += ["--boxes", str(boxes), "-o", str(out)]
    # A test run started in the background inherits SIGINT ignored, and Python then keeps
    # ignoring it: give the child the default disposition, as an interactive shell would.
    proc = subprocess.Popen(
        cmd,
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        first = proc.stderr.readline()  # the first progress line: the paving is under way
        assert "boxes processed" in first, first
        proc.send_signal(signal.SIGINT)
        t0 = time.perf_counter()
        _, rest = proc.communicate(timeout=30)
        stopped_in = time.perf_counter() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    lines = [ln for ln in rest.splitlines() if ln.strip()]
    assert lines[-1] == "localize: interrupted" and "Traceback" not in rest
    assert stopped_in < 10
    assert list(tmp_path.iterdir()) == []
