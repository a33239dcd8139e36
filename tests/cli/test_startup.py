"""What a command loads, and option values converted without typer's schema library.

A small localization's whole command is mostly start-up, so a command loads
what it uses and nothing else: ``sivia`` on a YAML map and a CSV scan loads
neither the bearing readers nor the ROS bag reader, the CARMEN and LaserScan
readers, the batch runner or the box writer (nor shapely, on a map of
facets or of small rings without holes, which are checked without it), and no command loads
pydantic, which typer would otherwise import to convert plain option values.
The direct conversion must agree with typer's own on every value.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.support import paths

_PROBE = """
import io, json, sys
from localize_cli.app import main
sys.argv = ["localize", *json.loads(sys.argv[1])]
out = sys.stdout
sys.stdout = io.StringIO()
try:
    main()
except SystemExit as exc:
    code = exc.code
sys.stdout = out
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def loaded_by(args: list[str]) -> tuple[int, set[str]]:
    """Exit status and the modules loaded by ``localize ARGS`` in a fresh interpreter."""
    res = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(args)],
        capture_output=True,
        text=True,
        cwd=paths.ROOT,
        check=True,
    )
    doc = json.loads(res.stdout.strip().splitlines()[-1])
    return doc["code"], set(doc["modules"])


def _heavy(modules: set[str], prefixes: tuple[str, ...]) -> list[str]:
    return sorted(m for m in modules if m.startswith(prefixes))


def test_sivia_loads_neither_bearings_nor_bags_nor_pydantic() -> None:
    code, modules = loaded_by(["sivia", "maps/two-corridors.yaml", "datasets/two-corridors.csv"])
    assert code == 0
    assert "localizer.ranges.solver" in modules  # the probe saw a real run
    unused = ("pydantic", "localizer.bearings", "localizer.io.bearing", "localizer.io.rosbag")
    assert not _heavy(modules, unused)
    # nor the readers of scan formats it was not given, the batch runner, the ROS pose messages,
    # or the box writer when no box is written
    readers = (
        "localizer.io.carmen",
        "localizer.io.laserscan",
        "localizer.ranges.rospose",
        "localizer.io.floattext",
    )
    assert not _heavy(modules, (*readers, "localize_cli.batch"))
    # nor the other subcommands: each is built when the command line names it
    others = ("localize_cli.bearings", "localize_cli.track", "localize_cli.simulate", "localize_cli.mapcmd")
    assert not _heavy(modules, others)


def test_a_map_of_facets_or_small_rings_does_not_load_shapely() -> None:
    """shapely validates free-space polygons with holes, and rings too large or too close to call;
    the hall's map lists facets and the corridors' is one small ring: their runs never need it."""
    coarse = ["--outliers", "10", "--eps", "0.2", "--eps-theta", "10deg"]
    code, modules = loaded_by(["sivia", "maps/hall.yaml", "datasets/hall.csv", *coarse])
    assert code == 0 and "localizer.ranges.solver" in modules
    assert not _heavy(modules, ("shapely",))
    code, modules = loaded_by(["sivia", "maps/two-corridors.yaml", "datasets/two-corridors.csv"])
    assert code == 0 and "localizer.ranges.solver" in modules
    assert not _heavy(modules, ("shapely",))
    code, modules = loaded_by(["map", "show", "maps/office.yaml"])
    assert code == 0 and "shapely" in modules  # the office has holes: the probe sees the import


def test_help_lists_every_subcommand_in_order() -> None:
    from localize_cli.app import SUBCOMMANDS

    probe = "import sys; sys.argv = ['localize', '--help']; from localize_cli.app import main; main()"
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=paths.ROOT)
    listed = [line.split()[0] for line in res.stdout.split("Commands:")[1].splitlines() if line.strip()]
    assert listed == list(SUBCOMMANDS) == ["sivia", "bearings", "simulate", "track", "map"]


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        ["-v", "map", "show", "maps/hall.yaml"],
        ["simulate", "maps/hall.yaml", "--pose", "1,1,0", "--seed", "7", "--sensors", "8"],
        ["bearings", "maps/landmarks.yaml", "datasets/landmarks_bearings.csv", "--outliers", "1"],
    ],
    ids=["help", "map-show", "simulate", "bearings"],
)
def test_no_command_loads_pydantic(args: list[str]) -> None:
    code, modules = loaded_by(args)
    assert code == 0
    assert not _heavy(modules, ("pydantic",))


def _typer_and_ours(annotation: type) -> tuple[object, object, object]:
    """typer's own coercion and ours for an option of ``annotation``, and the parameter."""
    from localize_cli.coercion import _PlainRuntimeParam
    from typer._coercion import build_runtime_param, resolve_type_descriptor
    from typer.core import TyperOption
    from typer.models import OptionInfo

    info = OptionInfo()
    descriptor = resolve_type_descriptor(annotation, info)
    param = TyperOption(param_decls=["--value"], type_descriptor=descriptor)
    return build_runtime_param(descriptor), _PlainRuntimeParam(descriptor, build_runtime_param), param


def _outcome(runtime: object, value: str, param: object) -> tuple[str, object]:
    import typer

    try:
        got = runtime.coerce(value, param=param, ctx=None)  # type: ignore[attr-defined]
    except typer.BadParameter:
        return ("refused", None)
    return (type(got).__name__, got)


_NUMBER_TEXT = st.one_of(
    st.integers(-(10**20), 10**20).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.from_regex(r"[+-]?[0-9]{0,4}(\.[0-9]{0,3})?([eE][+-]?[0-9]{1,4})?", fullmatch=True),
    st.text("0123456789.eE+-_x ", max_size=8),
)


@pytest.mark.parametrize("annotation", [int, float, str])
@settings(max_examples=300, deadline=None)
@given(text=_NUMBER_TEXT)
def test_direct_conversion_agrees_with_typer(annotation: type, text: str) -> None:
    try:
        theirs, ours, param = _typer_and_ours(annotation)
    except (ImportError, TypeError) as exc:  # typer's internals changed: ours is not installed
        pytest.skip(f"typer's coercion is not the one this converts for: {exc}")
    a, b = _outcome(theirs, text, param), _outcome(ours, text, param)
    if a[0] == "float" and b[0] == "float" and a[1] != a[1]:
        assert b[1] != b[1]  # both nan
    else:
        assert a == b


_THREADS = """
import os, sys
import localize_cli  # noqa: F401  (what the installed command imports first)
import numpy  # noqa: F401
print(len(os.listdir("/proc/self/task")), os.environ.get("OPENBLAS_NUM_THREADS"))
"""


def _threads_after_numpy(env_value: str | None) -> tuple[int, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    if env_value is not None:
        env["OPENBLAS_NUM_THREADS"] = env_value
    out = subprocess.run(
        [sys.executable, "-c", _THREADS], capture_output=True, text=True, cwd=paths.ROOT, env=env, check=True
    ).stdout.split()
    return int(out[0]), out[1]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="threads counted in /proc")
def test_the_command_starts_no_blas_threads_unless_asked() -> None:
    import numpy as np

    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: OpenBLAS starts no threads here either way")
    blas = np.__config__.CONFIG.get("Build Dependencies", {}).get("blas", {}).get("name", "")
    if "openblas" not in blas:
        pytest.skip(f"numpy is built with {blas or 'an unknown BLAS'}, not OpenBLAS")
    assert _threads_after_numpy(None) == (1, "1")
    # A value the user gave is kept (and OpenBLAS then starts its threads).
    threads, value = _threads_after_numpy("2")
    assert value == "2" and threads >= 2
