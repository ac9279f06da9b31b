"""The transport's modules import each other one way: no cycle, not even a type-only one."""

from __future__ import annotations

import ast
from pathlib import Path

import qswarm_net.transport as transport

PACKAGE = "qswarm_net.transport"


def _imports(path: Path) -> set[str]:
    """Every module of the package that `path` imports, anywhere in the file."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(PACKAGE):
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith(PACKAGE + "."))
    return found


def test_no_module_of_the_transport_imports_one_that_imports_it_back():
    folder = Path(transport.__file__).parent
    graph = {f"{PACKAGE}.{p.stem}": _imports(p) for p in folder.glob("_*.py")}
    assert f"{PACKAGE}._session" in graph and f"{PACKAGE}._bus" in graph

    def cycle_from(start: str) -> list[str] | None:
        stack = [(start, [start])]
        while stack:
            module, path = stack.pop()
            for nxt in graph.get(module, ()):
                if nxt == start:
                    return [*path, nxt]
                if nxt not in path:
                    stack.append((nxt, [*path, nxt]))
        return None

    cycles = [c for m in graph if (c := cycle_from(m)) is not None]
    assert cycles == []
