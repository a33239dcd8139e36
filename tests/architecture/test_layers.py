"""The library's import graph: no circles, no upward imports, no private names across modules.

Layers, lowest first; a module imports only from its own package or from a
package of a lower layer (``errors`` is below everything, the package's
``__init__`` above everything).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests.support import paths

LIB = paths.ROOT / "localizer"
LAYERS = {
    "errors": 0,
    "core": 1,
    "geometry": 2,
    "io": 3,
    "ranges": 4,
    "bearings": 5,
    "simulate": 6,
    "tracking": 6,
    "batch": 6,
    "plot": 7,
    "": 8,
}
#: Modules allowed to import inside a function, and why. The import graph counts
#: those imports too, so a circle through them still fails.
LAZY_IMPORTS = {
    "localizer.io.load": "it picks a file's reader and loads only that one",
    "localizer.io.scanfile": "only a LaserScan-shaped JSON scan needs the LaserScan rules",
    "localizer.ranges.report": "only a run that writes its boxes needs the float formatter",
}


def module_name(path: Path) -> str:
    rel = path.relative_to(LIB.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def package_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return ""
    if len(parts) == 2 and parts[1] == "errors":
        return "errors"
    return parts[1] if (LIB / parts[1]).is_dir() else ""


def imports(path: Path) -> list[tuple[str, list[str], bool]]:
    """``(module, names, at_top_level)`` for every ``localizer`` import of ``path``."""
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "localizer":
            mods = [node.module]
            names = [a.name for a in node.names]
            # ``from localizer.pkg import module`` names a module, not an attribute.
            sub = [n for n in names if (LIB / Path(*node.module.split(".")[1:]) / f"{n}.py").exists()]
            if sub:
                mods = [f"{node.module}.{n}" for n in sub]
                names = [n for n in names if n not in sub]
            for m in mods:
                found.append((m, names, id(node) in top))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "localizer":
                    found.append((a.name, [], id(node) in top))
    return found


def graph() -> dict[str, set[str]]:
    g: dict[str, set[str]] = {}
    for path in sorted(LIB.rglob("*.py")):
        g[module_name(path)] = {m for m, _, _ in imports(path)}
    return g


def levels(g: dict[str, set[str]]) -> dict[str, int]:
    """Import level of each module: 0 imports nothing of the library, else 1 + its deepest import."""
    memo: dict[str, int] = {}

    def level(m: str, stack: tuple[str, ...] = ()) -> int:
        if m in memo:
            return memo[m]
        deps = [d for d in g.get(m, ()) if d in g and d != m and not m.startswith(d + ".")]
        if m in stack:
            raise ValueError(" -> ".join((*stack, m)))
        memo[m] = 1 + max((level(d, (*stack, m)) for d in deps), default=-1)
        return memo[m]

    for m in g:
        level(m)
    return memo


def test_no_import_circles() -> None:
    g = graph()
    try:
        levels(g)
    except ValueError as exc:
        pytest.fail(f"import circle: {exc}")


@pytest.mark.parametrize("path", sorted(LIB.rglob("*.py")), ids=lambda p: str(p.relative_to(LIB)))
def test_imports_go_down_the_layers(path: Path) -> None:
    me = module_name(path)
    mine = package_of(me)
    for target, names, at_top in imports(path):
        theirs = package_of(target)
        if theirs != mine:
            assert LAYERS[theirs] < LAYERS[mine], f"{me} imports {target}: {theirs or 'localizer'} is above"
        assert at_top or me in LAZY_IMPORTS, f"{me} imports {target} inside a function"
        private = [n for n in names if n.startswith("_")]
        assert not private, f"{me} imports private names {private} from {target}"
