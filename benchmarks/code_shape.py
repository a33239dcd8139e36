"""The shape of the library: import levels and circles, largest modules and functions.

Run on any checkout (``--root``) to compare a restructuring's before and after::

    python benchmarks/code_shape.py
    git worktree add /tmp/before <commit> && python benchmarks/code_shape.py --root /tmp/before
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path


def module_name(lib: Path, path: Path) -> str:
    parts = list(path.relative_to(lib.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def library_imports(lib: Path, path: Path) -> set[str]:
    """Modules of the library that ``path`` imports (anywhere in the file)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == lib.name:
            base = node.module
            for a in node.names:
                sub = lib.parent / Path(*base.split(".")) / f"{a.name}.py"
                found.add(f"{base}.{a.name}" if sub.exists() else base)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == lib.name}
    return found


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def levels(graph: dict[str, set[str]]) -> dict[str, int]:
    """Longest import chain below each module (circles collapsed)."""
    memo: dict[str, int] = {}

    def level(v: str, seen: frozenset[str]) -> int:
        if v in memo:
            return memo[v]
        deps = [
            w
            for w in graph.get(v, ())
            if w in graph and w not in seen and w != v and not v.startswith(w + ".")
        ]
        memo[v] = 1 + max((level(w, seen | {v}) for w in deps), default=-1)
        return memo[v]

    return {v: level(v, frozenset()) for v in graph}


def largest_functions(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text())
    return [
        (n.end_lineno - n.lineno + 1, n.name)
        for n in ast.walk(tree)
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    a = ap.parse_args()
    lib = a.root / "localizer"
    files = sorted(lib.rglob("*.py"))
    graph = {module_name(lib, p): library_imports(lib, p) for p in files}
    lv = levels(graph)
    sizes = sorted(((len(p.read_text().splitlines()), module_name(lib, p)) for p in files), reverse=True)
    funcs = sorted(
        ((n, f"{module_name(lib, p)}.{name}") for p in files for n, name in largest_functions(p)),
        reverse=True,
    )
    print(f"modules: {len(files)}, packages: {sum(1 for p in files if p.name == '__init__.py')}")
    print(f"import levels: {max(lv.values()) + 1} (deepest: {max(lv, key=lv.get)})")
    groups = cycles(graph)
    print(f"import circles: {len(groups)}" + "".join(f"\n  {' <-> '.join(g)}" for g in groups))
    print("largest modules (lines):")
    for n, name in sizes[:5]:
        print(f"  {n:5d}  {name}")
    print("largest functions (lines):")
    for n, name in funcs[:5]:
        print(f"  {n:5d}  {name}")


if __name__ == "__main__":
    main()
