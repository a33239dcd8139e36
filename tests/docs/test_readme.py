"""Every ``sh`` block of the README runs, and ends with the exit code it documents.

Each block runs with ``bash -e -o pipefail`` in a temporary copy of the working
folder (so that the files it writes go nowhere), with ``.venv/bin`` first on
``PATH``. A block preceded by ``<!-- no-test: reason -->`` is skipped (long runs,
real data, ROS bags that need recording); one preceded by ``<!-- exit: N -->``
shows a failure and must end with ``N``. The YAML blocks are maps, and must load.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest

from localizer.io.load import load_map
from tests.support.paths import ROOT

README = ROOT / "README.md"
VENV_BIN = ROOT / ".venv" / "bin"
# Not copied: the environment (linked instead), history and build outputs.
_NOT_COPIED = shutil.ignore_patterns(".venv", ".git", "build", "*.egg-info", "__pycache__", ".pytest_cache")
_MARK = re.compile(r"<!--\s*(no-test|exit):\s*(.*?)\s*-->")
_BLOCK_TIMEOUT_S = 60


@dataclass(frozen=True)
class Block:
    line: int
    lang: str
    text: str
    mark: tuple[str, str] | None


def readme_blocks(text: str) -> list[Block]:
    """The fenced blocks of ``text``, each with the HTML comment mark on the line before it, if any.

    Examples
    --------
    >>> b = readme_blocks("<!-- exit: 2 -->\\n```sh\\nfalse\\n```\\n")
    >>> b[0].line, b[0].lang, b[0].text, b[0].mark
    (2, 'sh', 'false\\n', ('exit', '2'))
    """
    blocks, lines, k = [], text.splitlines(), 0
    while k < len(lines):
        if lines[k].startswith("```"):
            lang, start = lines[k][3:].strip(), k
            k += 1
            body = []
            while k < len(lines) and not lines[k].startswith("```"):
                body.append(lines[k])
                k += 1
            before = next((ln for ln in reversed(lines[:start]) if ln.strip()), "")
            m = _MARK.fullmatch(before.strip())
            blocks.append(Block(start + 1, lang, "\n".join(body) + "\n", (m[1], m[2]) if m else None))
        k += 1
    return blocks


BLOCKS = readme_blocks(README.read_text(encoding="utf-8"))
SH = [b for b in BLOCKS if b.lang == "sh"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    if not (VENV_BIN / "localize").exists():
        pytest.skip(f"{VENV_BIN / 'localize'} not installed (the README's first command makes it)")
    work = tmp_path_factory.mktemp("readme") / "checkout"
    shutil.copytree(ROOT, work, ignore=_NOT_COPIED, symlinks=True)
    (work / ".venv").symlink_to(ROOT / ".venv")
    return work


@pytest.mark.parametrize("block", SH, ids=[f"line{b.line}" for b in SH])
def test_sh_block_runs(block: Block, workdir: Path):
    if block.mark and block.mark[0] == "no-test":
        pytest.skip(block.mark[1])
    expected = int(block.mark[1]) if block.mark else 0
    env = {**os.environ, "PATH": f"{workdir / '.venv' / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}"}
    res = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", block.text],
        cwd=workdir,
        env=env,
        capture_output=True,
        text=True,
        timeout=_BLOCK_TIMEOUT_S,
    )
    tail = res.stderr[-2000:]
    assert res.returncode == expected, f"README line {block.line}: exit {res.returncode}\n{tail}"


def test_every_skip_says_why_and_some_blocks_run():
    assert all(b.mark[1] for b in SH if b.mark)
    assert all(b.mark[0] == "no-test" or b.mark[1].isdigit() for b in SH if b.mark)
    assert sum(b.mark is None or b.mark[0] == "exit" for b in SH) >= 2


def test_commands_are_written_one_way():
    # Every command line calls the environment's localize, as the README says once at the top.
    for b in BLOCKS:
        for ln in b.text.splitlines():
            stripped = re.sub(r"^(\$ |\s*\| )", "", ln.strip())
            assert not stripped.startswith("localize "), f"README line {b.line}: {ln}"


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang == "yaml"], ids=lambda b: f"line{b.line}")
def test_yaml_blocks_are_maps(block: Block, tmp_path: Path):
    path = tmp_path / "map.yaml"
    path.write_text(block.text, encoding="utf-8")
    m = load_map(path)
    assert len(m.facets) and not m.warnings
