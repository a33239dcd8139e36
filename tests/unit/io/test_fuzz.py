"""Every parser, fed mutated and random files through the CLI: exit 0 or 2, one line, never a traceback.

Each parser has a valid seed file; hypothesis mutates it (characters and tokens
deleted, inserted, replaced or repeated, lines swapped or cut, a byte-order
mark, NUL bytes, numbers far out of range) or replaces it by random text and
bytes. Whatever comes in, the command must either succeed or fail with exit 2
and a single ``localize: error: ...`` line on stderr; an internal error (exit
3), a traceback or a multi-line message is a bug. A fixed corpus of malformed
files per parser checks that the message names the file, the line or item, and
the problem.

``LOCALIZE_FUZZ_EXAMPLES`` raises the number of examples per test (the
default keeps the file fast).
"""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from localize_cli.app import app
from typer.testing import CliRunner

from tests.support import paths

MAPS = paths.MAPS
EXAMPLES = int(os.environ.get("LOCALIZE_FUZZ_EXAMPLES", "100"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    derandomize=True,  # the same examples on every run: a CI failure reproduces
)

# --- seeds: one valid file per parser ---------------------------------------------------------------

MAP_YAML = """name: fuzz-room
units: m
free_space:
  - exterior: [[0, 0], [4, 0], [4, 3], [0, 3]]
    holes: [[[1, 1], [1.5, 1], [1.5, 1.5], [1, 1.5]]]
facets:
  - [0, 3.5, 4, 3.5]
walls:
  - [[2.5, 0], [2.5, 1.2]]
landmarks:
  - {id: L1, x: 0.5, y: 2.0}
  - {id: L2, x: 3.5, y: 0.5}
  - {id: L3, x: 3.5, y: 2.5}
"""
SEGMENTS_CSV = "x1,y1,x2,y2,rms_m\n0,0,4,0,0.01\n4,0,4,3,0.01\n4,3,0,3,0.02\n0,3,0,0,0.01\n"
SCAN_CSV = (
    "range,angle_deg,x,y,beam_width_deg,range_error,sensor\n"
    "1.0,0,0.1,0,20,0.05,front\n2.0,90,0,0.1,20,0.05,left\n1.0,180,-0.1,0,20,,back\n"
    "inf,270,0,-0.1,10,,right\n"
)
SCAN_JSON = json.dumps(
    {
        "beams": [
            {"range": 1.0, "angle_deg": 0, "sensor": "a"},
            {"range": 2.0, "angle_rad": 1.5708, "range_error": 0.04},
            {"range": None, "angle_deg": 180, "beam_width_deg": 10},
        ]
    }
)
LASERSCAN = json.dumps(
    {
        "angle_min": -1.5,
        "angle_max": 1.5,
        "angle_increment": 0.75,
        "range_min": 0.1,
        "range_max": 8.0,
        "ranges": [1.0, 2.5, float("inf"), float("nan"), 3.0],
    }
)
CARMEN_LOG = (
    "# CARMEN log\nPARAM robot_front_laser_max 8.0 host 0\n"
    "FLASER 4 1.5 2.0 8.0 2.25 0.5 0.2 0.1 0 0 0 10.0 host 10.0\n"
    "ODOM 0 0 0 0 0 0 10.5 host 10.5\n"
    "FLASER 4 1.6 2.1 8.0 2.2 0.5 0.2 0.1 0 0 0 11.0 host 11.0\n"
)
ROBOTLASER = "ROBOTLASER1 0 -1.57 3.14 1.57 8.0 0.01 0 3 1.0 2.0 3.0 0 0 0 0 0 0 0 0 0 0 0 0 1.0 host 1.0\n"
ROS_YAML = (
    "image: grid.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)
PGM_P2 = (
    "P2\n# grid\n6 5\n255\n0 0 0 0 0 0\n0 254 254 254 254 0\n0 254 0 254 254 0\n"
    "0 254 254 254 254 0\n0 0 0 0 0 0\n"
)
PGM_P5 = b"P5\n4 3\n255\n" + bytes([0, 0, 0, 0, 0, 254, 254, 0, 0, 0, 0, 0])
BEARINGS_CSV = "landmark,bearing_deg,sigma_deg\nL1,150,0.5\nL2,-60,0.5\nL3,20,0.5\n"
BEARINGS_JSON = json.dumps(
    {"bearings": [{"landmark": "L1", "bearing_deg": 150}, {"landmark": "L2", "bearing_rad": -1.0}]}
)

# --- running the CLI --------------------------------------------------------------------------------


def run(args: list[str], input: str | bytes | None = None):
    """Invoke the CLI; the result carries the Python warnings raised meanwhile (``caught``)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = CliRunner().invoke(app, args, input=input)
    res.caught = [w for w in caught if not issubclass(w.category, DeprecationWarning)]
    return res


def assert_clean_outcome(res, allowed: tuple[int, ...] = (0, 2)) -> None:
    """Exit in ``allowed``; on 2, exactly one line on stderr, a located message; never a traceback.

    No floating-point warning either: a NaN or an infinity that reaches the
    arithmetic is a value the parser should have refused.
    """
    text = res.stdout + res.stderr
    assert "Traceback" not in text, text
    assert not res.caught, [str(w.message) + f" ({w.filename}:{w.lineno})" for w in res.caught]
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    assert res.exit_code in allowed, (res.exit_code, res.stderr)
    if res.exit_code == 2:
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, res.stderr
        assert lines[0].startswith("localize: error: "), lines[0]


@pytest.fixture(scope="module")
def room(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("fuzz") / "room.yaml"
    p.write_text(MAP_YAML)
    return p


# --- mutations ----------------------------------------------------------------------------------------

TOKENS = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "-1",
    "0",
    "-0",
    "1e308",
    "1e309",
    "-1e400",
    "9" * 400,
    "1e-320",
    ",",
    ",,",
    ";",
    ":",
    "\n",
    "\r\n",
    "\t",
    " ",
    "#",
    '"',
    "'",
    "[",
    "]",
    "{",
    "}",
    "null",
    "true",
    "- ",
    ": ",
    "&a ",
    "*a",
    "!!python/object:os.system",
    "\ufeff",
    "\x00",
    "é",
    "°",
    "deg",
    "rad",
    "%",
    "m",
    "x1",
    "range",
    "angle_deg",
    "FLASER",
    "ROBOTLASER1",
    "PARAM",
    "P5",
    "P2",
    "image:",
    "<<: ",
    "? ",
    "|",
    ">",
    "...",
    "---",
]


NUMBERS = [
    "-1",
    "-0.5",
    "0",
    "0.0",
    "-0",
    "1e-300",
    "5e-324",
    "1e-9",
    "3.5",
    "360",
    "1e4",
    "1e6",
    "1e7",
    "2e7",
    "1e300",
    "-1e300",
    "1e309",
    "nan",
    "inf",
    "-inf",
    "9" * 400,
    "-" + "9" * 30,
    "1.5.2",
    "0x10",
]
NUMBER_RE = re.compile(r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@st.composite
def mutated(draw: st.DrawFn, seed: str) -> str:
    """``seed`` with a few random edits; or, now and then, random text instead.

    Half of the edits replace a number of the seed by one far out of range,
    the rest edit characters and lines anywhere.
    """
    if draw(st.integers(0, 9)) == 0:
        return draw(st.text(max_size=200))
    text = seed
    for _ in range(draw(st.integers(1, 4))):
        numbers = list(NUMBER_RE.finditer(text))
        if numbers and draw(st.booleans()):
            m = draw(st.sampled_from(numbers))
            text = text[: m.start()] + draw(st.sampled_from(NUMBERS)) + text[m.end() :]
            continue
        op = draw(st.sampled_from(["delete", "insert", "replace", "repeat", "swap", "cut", "bom"]))
        n = len(text)
        i = draw(st.integers(0, max(n - 1, 0)))
        j = min(n, i + draw(st.integers(0, 12)))
        token = draw(st.sampled_from(TOKENS) | st.text(min_size=1, max_size=4))
        if op == "delete":
            text = text[:i] + text[j:]
        elif op == "insert":
            text = text[:i] + token + text[i:]
        elif op == "replace":
            text = text[:i] + token + text[j:]
        elif op == "repeat":
            text = text[:j] + text[i:j] * draw(st.integers(1, 3)) + text[j:]
        elif op == "swap":
            lines = text.split("\n")
            a, b = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            lines[a], lines[b] = lines[b], lines[a]
            text = "\n".join(lines)
        elif op == "cut":
            text = text[:i]
        else:
            text = "\ufeff" + text
    return text


@st.composite
def mutated_bytes(draw: st.DrawFn, seed: bytes) -> bytes:
    """``seed`` with random byte edits (for images), or random bytes."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=200))
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, max(len(data) - 1, 0)))
        op = draw(st.sampled_from(["flip", "delete", "insert", "cut"]))
        if op == "flip" and data:
            data[i] = draw(st.integers(0, 255))
        elif op == "delete":
            del data[i : i + draw(st.integers(1, 8))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        else:
            del data[i:]
    return bytes(data)


# --- maps -----------------------------------------------------------------------------------------------


@FUZZ
@given(text=mutated(MAP_YAML))
def test_fuzz_map_yaml(text: str) -> None:
    assert_clean_outcome(run(["map", "show", "-"], input=text.encode("utf-8", "surrogatepass")))


@FUZZ
@given(text=mutated(SEGMENTS_CSV))
def test_fuzz_segments_csv(text: str, tmp_path: Path) -> None:
    p = tmp_path / "walls.csv"
    p.write_bytes(text.encode("utf-8", "surrogatepass"))
    assert_clean_outcome(run(["map", "show", str(p)]))


@FUZZ
@given(text=mutated(ROS_YAML), image=mutated(PGM_P2))
def test_fuzz_ros_map_yaml_and_ascii_image(text: str, image: str, tmp_path: Path) -> None:
    (tmp_path / "grid.pgm").write_bytes(image.encode("utf-8", "surrogatepass"))
    p = tmp_path / "grid.yaml"
    p.write_bytes(text.encode("utf-8", "surrogatepass"))
    assert_clean_outcome(run(["map", "show", str(p)]))


@FUZZ
@given(image=mutated_bytes(PGM_P5))
def test_fuzz_ros_binary_image(image: bytes, tmp_path: Path) -> None:
    (tmp_path / "grid.pgm").write_bytes(image)
    p = tmp_path / "grid.yaml"
    p.write_text(ROS_YAML)
    assert_clean_outcome(run(["map", "import", str(p), "-o", str(tmp_path / "out.yaml")]))


# --- scans ----------------------------------------------------------------------------------------------

# A tiny solve: the scan goes through the parser and into the solver, in milliseconds.
QUICK = ["--max-boxes", "64", "--eps", "0.5", "--eps-theta", "30deg"]


@FUZZ
@given(text=mutated(SCAN_CSV))
def test_fuzz_scan_csv(text: str, room: Path) -> None:
    data = text.encode("utf-8", "surrogatepass")
    assert_clean_outcome(run(["-q", "sivia", str(room), "-", *QUICK], input=data), allowed=(0, 1, 2))


@FUZZ
@given(text=mutated(SCAN_JSON))
def test_fuzz_scan_json(text: str, room: Path) -> None:
    data = text.encode("utf-8", "surrogatepass")
    assert_clean_outcome(run(["-q", "sivia", str(room), "-", *QUICK], input=data), allowed=(0, 1, 2))


@FUZZ
@given(text=mutated(LASERSCAN))
def test_fuzz_laserscan(text: str, room: Path) -> None:
    data = text.encode("utf-8", "surrogatepass")
    assert_clean_outcome(run(["-q", "sivia", str(room), "-", *QUICK], input=data), allowed=(0, 1, 2))


@FUZZ
@given(text=mutated(CARMEN_LOG + ROBOTLASER), index=st.sampled_from([[], ["--scan-index", "1"]]))
def test_fuzz_carmen_log(text: str, index: list[str], room: Path, tmp_path: Path) -> None:
    p = tmp_path / "run.log"
    p.write_bytes(text.encode("utf-8", "surrogatepass"))
    assert_clean_outcome(run(["-q", "sivia", str(room), str(p), *index, *QUICK]), allowed=(0, 1, 2))


@FUZZ
@given(text=mutated(SCAN_CSV))
def test_fuzz_sensor_layout(text: str, room: Path, tmp_path: Path) -> None:
    """``simulate --sensors FILE`` reads a scan as a sensor layout."""
    p = tmp_path / "layout.csv"
    p.write_bytes(text.encode("utf-8", "surrogatepass"))
    assert_clean_outcome(run(["simulate", str(room), "--pose", "2,2,0", "--sensors", str(p)]))


# --- bearings ------------------------------------------------------------------------------------------


@FUZZ
@given(text=mutated(BEARINGS_CSV) | mutated(BEARINGS_JSON))
def test_fuzz_bearings(text: str, room: Path) -> None:
    data = text.encode("utf-8", "surrogatepass")
    # Exit 1: parsed, but no pose explains the bearings.
    assert_clean_outcome(run(["bearings", str(room), "-"], input=data), allowed=(0, 1, 2))


def test_bearings_with_a_tiny_sigma_are_refused_or_solved_cleanly(room: Path) -> None:
    text = "landmark,bearing_deg,sigma_deg\nL1,150,1e-200\nL2,-60,1e-200\nL3,20,1e-200\n"
    res = run(["bearings", str(room), "-"], input=text)
    assert_clean_outcome(res, allowed=(0, 1, 2))
    if res.exit_code == 0:
        cov = json.loads(res.stdout)["covariance"]
        assert all(isinstance(v, float) for row in cov for v in row)


def test_bearings_with_a_huge_integer_bearing_are_refused(room: Path) -> None:
    text = json.dumps({"bearings": [{"landmark": "L1", "bearing_deg": 10**400}]})
    res = run(["bearings", str(room), "-"], input=text)
    assert_clean_outcome(res, allowed=(2,))


# --- option values -------------------------------------------------------------------------------------

OPTION_ATOMS = st.sampled_from(
    [
        "0",
        "1",
        "-1",
        "0.5",
        "2",
        "1e9",
        "1e400",
        "nan",
        "inf",
        "deg",
        "rad",
        "°",
        "%",
        "m",
        "s",
        ":",
        ",",
        "+",
        "-",
        " ",
        "e",
        "x",
        "",
        "360deg",
        "10deg",
        "0.03",
        "2%",
        "9" * 30,
    ]
)
OPTION_TEXT = st.lists(OPTION_ATOMS, max_size=7).map("".join) | st.text(max_size=12)


@FUZZ
@given(
    name=st.sampled_from(
        [
            "--range-error",
            "--beam-width",
            "--angle-error",
            "--outliers",
            "--domain",
            "--eps",
            "--eps-theta",
            "--max-boxes",
            "--time-limit",
            "--truth",
            "--model",
            "--format",
            "--range-max",
        ]
    ),
    value=OPTION_TEXT,
)
def test_fuzz_sivia_option_values(name: str, value: str, room: Path) -> None:
    res = run(["-q", "sivia", str(room), "-", *QUICK, f"{name}={value}"], input=SCAN_CSV)
    assert_clean_outcome(res, allowed=(0, 1, 2))


@FUZZ
@given(
    name=st.sampled_from(
        [
            "--pose",
            "--sensors",
            "--ring-radius",
            "--range-error",
            "--beam-width",
            "--max-range",
            "--noise",
            "--outliers",
            "--outlier-kind",
            "--model",
            "--seed",
        ]
    ),
    value=OPTION_TEXT,
)
def test_fuzz_simulate_option_values(name: str, value: str, room: Path) -> None:
    args = ["simulate", str(room), f"{name}={value}"]
    if name != "--pose":
        args.append("--pose=2,2,0.3")
    if name == "--sensors" and value.strip().isdigit() and int(value) > 10_000:
        return  # a valid but large ring: exercised elsewhere, slow here
    assert_clean_outcome(run(args))


# --- the malformed corpus: each case must name the file, the line or item, and the problem ---------

MAP_CASES = [
    ("", "file is empty"),
    ("facets: [[0, 0, 1, 0]]\nfacets: [[0, 1, 1, 1]]\n", "line 2: invalid YAML: duplicate key 'facets'"),
    ("name: [1]\nfacets: [[0, 0, 1, 0]]\n", "name: must be a string"),
    ("facets: [[0, 0, 0, 0]]\n", "facets[0]: facet has zero length"),
    ("facets: [[0, 0, 1e-9, 0]]\n", "facets[0]: facet is shorter than"),
    ("facets: [[0, 0, .nan, 0]]\n", "facets[0]: nan is not a finite number"),
    ("facets: [[0, 0, .inf, 0]]\n", "facets[0]: inf is not a finite number"),
    ("facets: [[0, 0, 1e300, 0]]\n", "facets[0]: 1e+300 is too large"),
    (f"facets: [[0, 0, {'9' * 400}, 0]]\n", "facets[0]: 999"),
    ("facets: [[0, 0, '1', 0]]\n", "facets[0]: '1' is not a number"),
    ("facets: [[0, 0, 1]]\n", "facets[0]: a facet must be [ax, ay, bx, by]"),
    ("free_space: [[[0, 0], [1, 1], [1, 0], [0, 1]]]\n", "free_space[0].exterior: ring is self-intersecting"),
    ("free_space: [[[0, 0], [1, 0], [2, 0]]]\n", "free_space[0].exterior: ring encloses no area"),
    ("free_space: [[[0, 0], [1, 0]]]\n", "free_space[0].exterior: a ring needs at least 3 distinct points"),
    ("walls: [[[0, 0], [0, 0]]]\n", "walls[0][0]: wall segment has zero length"),
    ("landmarks: [{id: A, x: 0, y: 0}, {id: A, x: 1, y: 1}]\n", "landmarks[1]: duplicate landmark id 'A'"),
    ("landmarks: [{id: A, x: 0}]\n", "landmarks[0]: a landmark needs id, x and y"),
    ("facets: [[0, 0, 1, 0]]\ncolour: red\n", "unknown section 'colour'"),
    ("facets: [[0, 0, 1, 0]]\nunits: ft\n", "units: units 'ft' not supported"),
    ("name: x\n", "map has neither facets nor landmarks"),
    ("- [0, 0, 1, 0]\n", "a map must be a YAML mapping"),
    ("facets: !!python/object/apply:os.system [echo]\n", "could not determine a constructor"),
    ("facets: [[0, 0, 1, 0]\n", "invalid YAML"),
    ("[" * 2000 + "]" * 2000, "invalid YAML"),
]


@pytest.mark.parametrize(("text", "expected"), MAP_CASES, ids=[c[1][:40] for c in MAP_CASES])
def test_malformed_map_corpus(text: str, expected: str, tmp_path: Path) -> None:
    p = tmp_path / "m.yaml"
    p.write_text(text)
    res = run(["map", "show", str(p)])
    assert_clean_outcome(res, allowed=(2,))
    assert res.stderr.startswith(f"localize: error: {p}: ")
    assert expected in res.stderr, res.stderr


SCAN_CASES = [
    ("", "file is empty"),
    ("range,angle_deg\n", "no beams (only a header)"),
    ("range,angle\n1,0\n", "line 1: unknown column 'angle'"),
    ("range,range,angle_deg\n1,1,0\n", "line 1: a column name is repeated"),
    ("angle_deg\n0\n", "line 1: column 'range' is required"),
    ("range\n1\n", "line 1: column angle_deg or angle_rad is required"),
    ("range,angle_deg\n1,0,5\n", "line 2: 3 fields, header has 2"),
    ("range,angle_deg\n1\n", "line 2: 1 fields, header has 2"),
    ("range,angle_deg\n-1,0\n", "line 2: range '-1' is negative"),
    ("range,angle_deg\n1e9,0\n", "line 2: range '1e9' is too large"),
    ("range,angle_deg\nabc,0\n", "line 2: range 'abc' is not a number"),
    ("range,angle_deg\n1,nan\n", "line 2: angle_deg 'nan' is not a finite angle"),
    ("range,angle_deg\n1,\n", "line 2: angle_deg is missing"),
    ("range,angle_deg,angle_rad\n1,0,0\n", "line 2: give exactly one of angle_deg and angle_rad"),
    ("range,angle_deg,range_error\n1,0,-0.1\n", "line 2: range_error '-0.1' is negative"),
    ("range,angle_deg,x\n1,0,inf\n", "line 2: x 'inf' is not a finite number"),
    ("range,angle_deg,beam_width_deg\n1,0,200\n", "line 2: beam width must be in [0, 180) degrees"),
    ('range,angle_deg\n"1,0\n', "line 2: 1 fields, header has 2"),
    ("[1, 2]", "a JSON scan must be an object"),
    ('{"beams": []}', "beams: 'beams' must be a non-empty list"),
    ('{"beams": [{"range": 1, "angle_deg": 0, "colour": 1}]}', "beams[0]: unknown field 'colour'"),
    ('{"beams": [{"range": true, "angle_deg": 0}]}', "beams[0]: range True is not a number"),
    ('{"beams": [1]}', "beams[0]: a beam must be an object"),
    ('{"beams": [{"range": 1, "angle_deg": 0}]', "line 1: invalid JSON"),
    ('{"angle_min": 0, "angle_increment": 0.1}', "LaserScan field 'ranges' is missing"),
    ('{"angle_min": 0, "angle_increment": 0, "ranges": [1]}', "angle_increment: angle_increment is zero"),
    ('{"angle_min": 0, "angle_increment": 0.1, "angle_max": 1, "ranges": [1, 2]}', "ranges: 2 ranges, but"),
    ('{"angle_min": 0, "angle_increment": 0.1, "ranges": ["x"]}', "ranges[0]: 'x' is not a number"),
    ('{"angle_min": "a", "angle_increment": 0.1, "ranges": [1]}', "angle_min: 'a' is not a finite number"),
    ('{"angle_min": 0, "angle_increment": 0.1, "ranges": [NaN]}', "ranges: no valid readings"),
    (
        '{"angle_min": 0, "angle_increment": 0.1, "range_min": 2, "range_max": 1, "ranges": [1]}',
        "range_max: range_max must exceed range_min",
    ),
    ("FLASER 3 1.0 2.0 0 0 0 0 0 0 1 h 1\n", "line 1: FLASER with 3 readings needs 14 fields"),
    ("FLASER x 1.0\n", "line 1: number of readings 'x' is not a whole number"),
    ("FLASER 2 1.0 abc 0 0 0 0 0 0 1 h 1\n", "line 1: reading 'abc' is not a number"),
    ("FLASER 2 1.0 2.0 nan 0 0 0 0 0 1 h 1\n", "line 1: the pose must be finite numbers"),
    (
        "PARAM robot_front_laser_max -1 h 0\nFLASER 1 1 0 0 0 0 0 0 1 h 1\n",
        "line 1: robot_front_laser_max '-1' is not a positive number",
    ),
    ("ODOM 0 0 0 0 0 0 1 h 1\n", "no FLASER or ROBOTLASER1 record"),
]


@pytest.mark.parametrize(("text", "expected"), SCAN_CASES, ids=[c[1][:40] for c in SCAN_CASES])
def test_malformed_scan_corpus(text: str, expected: str, room: Path, tmp_path: Path) -> None:
    p = tmp_path / "scan.txt"
    p.write_text(text)
    res = run(["-q", "sivia", str(room), str(p), *QUICK])
    assert_clean_outcome(res, allowed=(2,))
    assert res.stderr.startswith(f"localize: error: {p}: ")
    assert expected in res.stderr, res.stderr


SEGMENT_CASES = [
    ("x1,y1,x2\n0,0,1\n", "line 1: a segment CSV needs columns x1,y1,x2,y2 (missing y2)"),
    ("x1,y1,x2,y2\n0,0,1\n", "line 2: 3 fields, need at least 4"),
    ("x1,y1,x2,y2\n0,0,0,0\n", "line 2: segment has zero length"),
    ("x1,y1,x2,y2\n0,0,nan,0\n", "line 2: x2 'nan' is not a finite number"),
    ("x1,y1,x2,y2\n0,0,1e99,0\n", "line 2: x2 '1e99' is too large"),
    ("x1,y1,x2,y2\n", "no segments (only a header)"),
    ('x1,y1,x2,y2\n0,0,"1\n1",0\n', "line 2: a quoted field runs over several lines"),
]


@pytest.mark.parametrize(("text", "expected"), SEGMENT_CASES, ids=[c[1][:40] for c in SEGMENT_CASES])
def test_malformed_segments_corpus(text: str, expected: str, tmp_path: Path) -> None:
    p = tmp_path / "walls.csv"
    p.write_text(text)
    res = run(["map", "show", str(p)])
    assert_clean_outcome(res, allowed=(2,))
    assert res.stderr.startswith(f"localize: error: {p}: ")
    assert expected in res.stderr, res.stderr


ROS_CASES = [
    (ROS_YAML.replace("resolution: 0.5", "resolution: -1"), PGM_P2, "resolution: -1 must be positive"),
    (ROS_YAML.replace("origin: [0.0, 0.0, 0.0]", "origin: [0, 0]"), PGM_P2, "grid.yaml: origin: must be"),
    (ROS_YAML.replace("free_thresh: 0.196", "free_thresh: 0.9"), PGM_P2, "free_thresh: 0.9 is above"),
    (ROS_YAML.replace("negate: 0", "negate: 2"), PGM_P2, "negate: 2 is not 0 or 1"),
    (ROS_YAML.replace("image: grid.pgm", "image: [1]"), PGM_P2, "image: must be the image file name"),
    (ROS_YAML.replace("image: grid.pgm", "image: none.pgm"), PGM_P2, "image: image file"),
    (ROS_YAML, "P2\n6 5\n255\n0 0 0\n", "grid.pgm: image data truncated: 3 of 30 values"),
    (ROS_YAML, "P2\n6 5\n100\n" + "255 " * 30, "grid.pgm: image holds a value above maxval 100"),
    (ROS_YAML, "P7\n1 1\n255\n0\n", "not a PGM/PPM image"),
    (ROS_YAML, "P2\n0 5\n255\n", "grid.pgm: unusable image size 0x5"),
    (ROS_YAML, "P2\n6 5\n255\n" + "254 " * 30, "the grid has no occupied cells"),
]


@pytest.mark.parametrize(("text", "image", "expected"), ROS_CASES, ids=[c[2][:40] for c in ROS_CASES])
def test_malformed_ros_map_corpus(text: str, image: str, expected: str, tmp_path: Path) -> None:
    (tmp_path / "grid.pgm").write_text(image)
    p = tmp_path / "grid.yaml"
    p.write_text(text)
    res = run(["map", "show", str(p)])
    assert_clean_outcome(res, allowed=(2,))
    assert expected in res.stderr, res.stderr


OPTION_CASES = [
    (["--beam-width", "20"], "--beam-width: '20' needs a unit: write 20deg or 20rad"),
    (["--beam-width", "200deg"], "--beam-width: '200deg' must be in [0, 180) degrees"),
    (["--range-error", "-2%"], "--range-error: '-2%' must not be negative"),
    (["--range-error", "100%"], "a relative error of 100% or more bounds nothing"),
    (["--range-error", "2%%"], "--range-error"),
    (["--eps", "nan"], "--eps: 'nan' is not a finite number"),
    (["--eps", "0"], "--eps: '0' must be positive"),
    (["--eps-theta", "1"], "--eps-theta: '1' needs a unit"),
    (["--outliers", "1.5"], "--outliers: '1.5' is not a whole number"),
    (["--outliers", "-1"], "--outliers: '-1' must be at least 0"),
    (["--max-boxes", "0"], "--max-boxes: '0' must be at least 1"),
    (["--domain", "1:0,0:1"], "--domain: '1:0': lower bound is not below upper bound"),
    (["--domain", "0:1,0:1,0:1"], "--domain: '0:1' needs a unit: write 0:1deg or 0:1rad"),
    (["--domain", "0:1,0:1,0:400deg"], "spans more than a full turn"),
    (["--domain", "0:1e9,0:1"], "--domain: '0:1e9' is out of range"),
    (["--domain", "0:1"], "is not x0:x1,y0:y1[,t0:t1]"),
    (["--truth", "1,2"], "--truth: '1,2' is not X,Y,THETA"),
    (["--truth", "1e300,2,0"], "--truth: '1e300,2,0' is out of range"),
    (["--time-limit", "-1"], "--time-limit: '-1' must be positive"),
    (["--model", "laser"], "--model: 'laser' is not sector or cone"),
    (["--format", "xml"], "--format: 'xml' is not json or text"),
    (["--bogus"], "sivia: No such option: --bogus"),
    (["--eps"], "Option '--eps' requires an argument"),
]


@pytest.mark.parametrize(("args", "expected"), OPTION_CASES, ids=[c[1][:40] for c in OPTION_CASES])
def test_malformed_option_corpus(args: list[str], expected: str, room: Path) -> None:
    res = run(["-q", "sivia", str(room), "-", *QUICK, *args], input=SCAN_CSV)
    assert_clean_outcome(res, allowed=(2,))
    assert expected in res.stderr, res.stderr


BEARINGS_CASES = [
    ("", "file is empty"),
    ("landmark,bearing_deg\n", "no bearings (only a header)"),
    ("landmark,bearing_deg\nL9,10\n", "line 2: unknown landmark 'L9'"),
    ("landmark,bearing_deg\nL1,\n", "line 2: give exactly one of bearing_deg and bearing_rad"),
    ("landmark,bearing_deg,bearing_rad\nL1,10,0.1\n", "line 2: give exactly one of bearing_deg and"),
    ("landmark,bearing_deg,sigma_deg\nL1,10,-1\n", "line 2: sigma must be positive"),
    ("landmark,bearing_deg\nL1,10\nL1,20\n", "line 3: landmark 'L1' appears twice (first at line 2)"),
    ("landmark,bearing,x\nL1,10,1\n", "line 1: unknown column 'bearing'"),
    ("landmark,bearing_deg\nL1,nan\n", "line 2: bearing_deg 'nan' is not a finite number"),
    ('{"bearings": 3}', "bearings: 'bearings' must be a non-empty list"),
    ('{"bearings": [{"landmark": "L1"}]}', "bearings[0]: give exactly one of bearing_deg and bearing_rad"),
]


@pytest.mark.parametrize(("text", "expected"), BEARINGS_CASES, ids=[c[1][:40] for c in BEARINGS_CASES])
def test_malformed_bearings_corpus(text: str, expected: str, room: Path, tmp_path: Path) -> None:
    p = tmp_path / "b.txt"
    p.write_text(text)
    res = run(["bearings", str(room), str(p)])
    assert_clean_outcome(res, allowed=(2,))
    assert res.stderr.startswith(f"localize: error: {p}: ")
    assert expected in res.stderr, res.stderr


def test_bearings_json_list_is_reported_as_json(room: Path) -> None:
    res = run(["bearings", str(room), "-"], input='[{"landmark": "L1", "bearing_deg": 10}]')
    assert res.exit_code == 2
    assert "object" in res.stderr or "JSON" in res.stderr


def test_seeds_are_valid(room: Path, tmp_path: Path) -> None:
    """The mutations start from files the commands accept."""
    assert run(["map", "show", "-"], input=MAP_YAML).exit_code == 0
    for seed in (SCAN_CSV, SCAN_JSON, LASERSCAN):
        res = run(["-q", "sivia", str(room), "-", *QUICK], input=seed)
        assert res.exit_code == 0, res.stderr
    log = tmp_path / "run.log"
    log.write_text(CARMEN_LOG)
    assert run(["-q", "sivia", str(room), str(log), *QUICK]).exit_code == 0
    robot = tmp_path / "robot.log"
    robot.write_text(ROBOTLASER)
    assert run(["-q", "sivia", str(room), str(robot), *QUICK]).exit_code == 0
    (tmp_path / "grid.pgm").write_text(PGM_P2)
    (tmp_path / "grid.yaml").write_text(ROS_YAML)
    assert run(["map", "show", str(tmp_path / "grid.yaml")]).exit_code == 0
    walls = tmp_path / "walls.csv"
    walls.write_text(SEGMENTS_CSV)
    assert run(["map", "show", str(walls)]).exit_code == 0
    for seed in (BEARINGS_CSV, BEARINGS_JSON):
        assert run(["bearings", str(room), "-"], input=seed).exit_code in (0, 1)
    assert math.isfinite(float(json.loads(run(["map", "show", "-"], input=MAP_YAML).stdout)["facets"]))
