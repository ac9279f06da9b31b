"""Package fronts: what a package offers is what its
`__init__.py` exports, and no other package imports its `_private` modules.

Every .py of the library packages, the benchmarks and the examples is parsed with `ast`
(the tests' white-box imports aside, see SCANNED); every import is resolved (absolute and
relative, `import a._b` and `from a import _b`, lazy imports inside functions and
`if TYPE_CHECKING:` imports alike). A name with a private component (one starting with `_`,
dunders such as `__init__`, `__main__` or `__version__` aside) belongs to the package that
holds that component, and only modules of that very package (the same directory: a
subpackage is a package of its own) may import it.

The exports test then checks each package's `__init__`: every name of `__all__` exists, and
every `from pkg import name` from outside `pkg` names something in `pkg.__all__` (or one of
its public submodules).
"""

from __future__ import annotations

import ast
import importlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ("protocol", "robot_agent", "coordinator", "qswarm_net")
# What may import only public names. tests/ is left out of the private-module check: its unit
# tests are white-box tests of the private modules they test (exporting every internal they
# reach would widen the fronts with internals). Its imports of package fronts are checked by
# the exports test below, like everyone's.
SCANNED = (*LIBRARY, "bench", "examples")
EVERYONE = (*SCANNED, "tests")

# (file, private module it imports) pairs tolerated: none. Keep it empty; a pair named here
# must also still occur (the test below), so it cannot outlive its import.
ALLOWED: frozenset[tuple[str, str]] = frozenset()


@dataclass(frozen=True)
class Import:
    """One imported name: `module` is what the statement imports from (or imports), `name`
    the name taken from it (None for `import module`), fully resolved."""

    path: str  # relative to ROOT, with forward slashes
    line: int
    module: str
    name: str | None

    @property
    def target(self) -> str:
        return self.module if self.name is None else f"{self.module}.{self.name}"

    def __str__(self) -> str:
        text = f"import {self.module}" if self.name is None else (
            f"from {self.module} import {self.name}")
        return f"{self.path}:{self.line}: {text}"


def _is_private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def package_of(path: Path, root: Path = ROOT) -> str:
    """The dotted package a file belongs to (its directory), e.g. `protocol.messages` for
    protocol/messages/_status.py and for protocol/messages/__init__.py."""
    return ".".join(path.relative_to(root).parent.parts)


def iter_files(root: Path = ROOT, tops: tuple[str, ...] = SCANNED) -> Iterator[Path]:
    for top in tops:
        base = root / top
        if base.is_file():
            yield base
        elif base.is_dir():
            yield from sorted(p for p in base.rglob("*.py") if "__pycache__" not in p.parts)


def iter_imports(path: Path, root: Path = ROOT) -> Iterator[Import]:
    """Every import statement of the file, wherever it is (module level, functions,
    `if TYPE_CHECKING:` blocks), resolved to absolute names."""
    rel = path.relative_to(root).as_posix()
    package = package_of(path, root)
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(rel, node.lineno, alias.name, None)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".") if package else []
                up = node.level - 1
                if up > len(parts):
                    raise AssertionError(f"{rel}:{node.lineno}: relative import beyond the top")
                base = parts[: len(parts) - up]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            for alias in node.names:
                if alias.name != "*":
                    yield Import(rel, node.lineno, module, alias.name)
                else:
                    yield Import(rel, node.lineno, module, None)


def private_owner(dotted: str) -> str | None:
    """The package whose private module (or name) `dotted` is, or None if it is public:
    `qswarm_net.swarm._ids.new_id` -> `qswarm_net.swarm`."""
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        if _is_private(part):
            return ".".join(parts[:i])
    return None


def private_imports(root: Path = ROOT, tops: tuple[str, ...] = SCANNED,
                    first_party: tuple[str, ...] = LIBRARY) -> list[Import]:
    """Imports of another package's private module or name, in every scanned file."""
    found = []
    for path in iter_files(root, tops):
        package = package_of(path, root)
        for imp in iter_imports(path, root):
            if imp.target.split(".")[0] not in first_party:
                continue  # stdlib and third-party internals, and tests/' own modules
            owner = private_owner(imp.target)
            if owner is not None and owner != package:
                found.append(imp)
    return sorted(found, key=lambda imp: (imp.path, imp.line, imp.target))


def _report(found: list[Import]) -> str:
    """One line per statement: `file:line: from module import a, b`."""
    lines: dict[tuple[str, int, str | None], list[str]] = {}
    for imp in found:
        key = (imp.path, imp.line, imp.module if imp.name is not None else None)
        lines.setdefault(key, []).append(imp.name or imp.module)
    return "imports of another package's private module (export the names from its " \
        "__init__ and import them from there):\n" + "\n".join(
            f"  {path}:{line}: " + (f"from {module} import {', '.join(names)}" if module
                                    else f"import {', '.join(names)}")
            for (path, line, module), names in lines.items())


def _private_module(imp: Import) -> str:
    """The private module (or name) an import reaches: its target up to the first private
    component, e.g. `qswarm_net.swarm._ids` for `from qswarm_net.swarm._ids import new_id`."""
    parts = imp.target.split(".")
    for i, part in enumerate(parts):
        if _is_private(part):
            return ".".join(parts[: i + 1])
    return imp.target


def test_no_package_imports_another_packages_private_modules():
    found = [imp for imp in private_imports()
             if (imp.path, _private_module(imp)) not in ALLOWED]
    if found:
        pytest.fail(_report(found), pytrace=False)


def test_the_allow_list_names_only_violations_that_still_exist():
    seen = {(imp.path, _private_module(imp)) for imp in private_imports()}
    stale = sorted(ALLOWED - seen)
    assert not stale, f"fixed, so drop them from ALLOWED: {stale}"


def _write(root: Path, rel: str, text: str) -> None:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def test_the_check_fails_on_private_imports_across_packages(tmp_path):
    _write(tmp_path, "pkg/__init__.py", "")
    _write(tmp_path, "pkg/_own.py", "X = 1\n")
    _write(tmp_path, "pkg/sub/__init__.py", "")
    _write(tmp_path, "pkg/sub/_inner.py", "Y = 2\n")
    _write(tmp_path, "pkg/ok.py", (
        "from pkg._own import X\n"
        "from . import _own\n"
        "from ._own import X as Z\n"
        "import pkg._own\n"
        "from pkg import __version__\n"
        "from concurrent.futures import _base\n"
    ))
    _write(tmp_path, "pkg/bad.py", (
        "from typing import TYPE_CHECKING\n"
        "from pkg.sub._inner import Y\n"            # 2: absolute, into a subpackage
        "from .sub import _inner\n"                 # 3: relative, `from pkg import _mod`
        "import pkg.sub._inner\n"                   # 4: `import pkg._mod`
        "def lazy():\n"
        "    from pkg.sub._inner import Y\n"        # 6: lazy, inside a function
        "if TYPE_CHECKING:\n"
        "    from .sub._inner import Y\n"           # 8: type-only
    ))
    _write(tmp_path, "pkg/sub/up.py", "from .._own import X\n")  # 1: from the parent
    _write(tmp_path, "tests/test_x.py", "from pkg._own import X\nimport _helpers\n")
    _write(tmp_path, "tests/_helpers.py", "")
    found = private_imports(tmp_path, ("pkg", "tests"), ("pkg",))
    assert sorted(str(imp) for imp in found) == [
        "pkg/bad.py:2: from pkg.sub._inner import Y",
        "pkg/bad.py:3: from pkg.sub import _inner",
        "pkg/bad.py:4: import pkg.sub._inner",
        "pkg/bad.py:6: from pkg.sub._inner import Y",
        "pkg/bad.py:8: from pkg.sub._inner import Y",
        "pkg/sub/up.py:1: from pkg._own import X",
        "tests/test_x.py:1: from pkg._own import X",
    ]
    message = _report(found)
    assert "  pkg/bad.py:6: from pkg.sub._inner import Y\n" in message
    assert "  pkg/bad.py:4: import pkg.sub._inner\n" in message


# --- exports ---------------------------------------------------------------------------

def library_packages(root: Path = ROOT) -> list[str]:
    return sorted(package_of(init, root) for top in LIBRARY
                  for init in (root / top).rglob("__init__.py")
                  if "__pycache__" not in init.parts)


PACKAGES = library_packages()


def _is_submodule(package: str, name: str) -> bool:
    base = ROOT / package.replace(".", "/")
    return (base / f"{name}.py").exists() or (base / name / "__init__.py").exists()


@pytest.mark.parametrize("package", PACKAGES)
def test_every_name_in_all_exists(package):
    module = importlib.import_module(package)
    assert hasattr(module, "__all__"), f"{package} has no __all__: what does it offer?"
    names = module.__all__
    assert len(names) == len(set(names)), f"{package}.__all__ has duplicates"
    missing = [name for name in names if not hasattr(module, name)]
    assert not missing, f"{package}.__all__ names what it does not have: {missing}"


def cross_package_front_imports() -> dict[str, list[Import]]:
    """Per package, the `from package import name` statements of other packages (and of the
    tests, benchmarks and examples) that take a name other than a submodule."""
    uses: dict[str, list[Import]] = {package: [] for package in PACKAGES}
    for path in iter_files(tops=EVERYONE):
        own = package_of(path)
        for imp in iter_imports(path):
            if (imp.module in uses and imp.module != own and imp.name is not None
                    and not _is_submodule(imp.module, imp.name)):
                uses[imp.module].append(imp)
    return uses


_USES = cross_package_front_imports()


@pytest.mark.parametrize("package", PACKAGES)
def test_what_other_packages_import_is_exported(package):
    exported = set(getattr(importlib.import_module(package), "__all__", ()))
    unexported = [str(imp) for imp in _USES[package] if imp.name not in exported]
    if unexported:
        pytest.fail(f"imported from {package} but not in its __all__:\n" + "\n".join(
            f"  {line}" for line in unexported), pytrace=False)
