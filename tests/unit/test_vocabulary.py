"""One home for each word: exit codes only through `ExitCode`, key expressions only from
`protocol.keys`. Each rule is an AST scan of the sources, and each scan is shown to catch a
violation first."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from qswarm_net.errors import ExitCode

REPO = Path(__file__).resolve().parents[2]

# -- exit codes ---------------------------------------------------------------------------

EXIT_CALLS = {"exit", "_exit", "SystemExit"}
"""`sys.exit(n)`, `os._exit(n)`, `exit(n)`, `raise SystemExit(n)`."""
EXIT_NAMES = {"exit_code", "code"}
"""Names that hold one of our exit codes (`child.exit_code`, a launch's `code`)."""
EQUALITY = (ast.Eq, ast.NotEq, ast.In, ast.NotIn)
COMMAND = re.compile(r"_?(run|main|work|watch)(_\w*)?")
"""Functions that return a process's exit code (a subcommand's `run`, a helper's `main`)."""
NOT_SCANNED = {
    # moved and rewritten by another change; its exit codes go with it
    "qswarm_net/testing/channel_load.py",
}


def _int(node: ast.AST | None) -> bool:
    return (isinstance(node, ast.Constant) and type(node.value) is int)


def _ints(node: ast.AST | None) -> bool:
    """An int literal, or a conditional expression with one in a branch."""
    if isinstance(node, ast.IfExp):
        return _ints(node.body) or _ints(node.orelse)
    return _int(node)


def _name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def bare_exit_codes(source: str) -> list[int]:
    """Lines of `source` that give or test an exit code as a bare number."""
    tree = ast.parse(source)
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and _name(node.func) in EXIT_CALLS:
            if any(_ints(a) for a in node.args):
                lines.append(node.lineno)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(_name(t) in EXIT_NAMES for t in targets) and _ints(node.value):
                lines.append(node.lineno)
        elif isinstance(node, ast.Compare):  # == != in: `code < 0` (a signal) is no exit code
            operands = [node.left, *node.comparators]
            if (all(isinstance(op, EQUALITY) for op in node.ops)
                    and any(_name(o) in EXIT_NAMES for o in operands)
                    and any(_int(o) or (isinstance(o, (ast.Tuple, ast.Set))
                                        and any(_int(e) for e in o.elts)) for o in operands)):
                lines.append(node.lineno)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            returns = ast.unparse(node.returns) if node.returns is not None else ""
            if COMMAND.fullmatch(node.name) or "ExitCode" in returns:
                for inner in ast.walk(node):
                    if isinstance(inner, ast.Return) and _ints(inner.value):
                        lines.append(inner.lineno)
    return sorted(set(lines))


@pytest.mark.parametrize("snippet", [
    "def run(args):\n    return 0\n",
    "async def _main(args):\n    return 130 if stop else ExitCode.OK\n",
    "def helper() -> ExitCode:\n    return 1\n",
    "import sys\nsys.exit(2)\n",
    "raise SystemExit(3)\n",
    "class E(Exception):\n    exit_code = 3\n",
    "if child.exit_code == 1:\n    pass\n",
    "if code in (0, 2):\n    pass\n",
])
def test_the_exit_code_scan_catches_a_bare_number(snippet: str) -> None:
    assert bare_exit_codes(snippet)


def test_the_exit_code_scan_lets_the_enum_and_other_numbers_pass() -> None:
    assert not bare_exit_codes(
        "def run(args):\n    return ExitCode.INTERRUPTED if stop else ExitCode.OK\n"
        "class E(Exception):\n    exit_code = ExitCode.UNREACHABLE\n"
        "def count() -> int:\n    return 0\n"
        "sys.exit(main())\n"
        "signalled = child.exit_code < 0\n")


def test_every_command_exits_through_exit_code() -> None:
    found = []
    for path in sorted((REPO / "qswarm_net").rglob("*.py")):
        rel = path.relative_to(REPO).as_posix()
        if rel in NOT_SCANNED:
            continue
        found += [f"{rel}:{line}" for line in bare_exit_codes(path.read_text())]
    assert not found, f"exit codes as bare numbers (use qswarm_net.errors.ExitCode): {found}"


def test_the_exit_codes_are_a_contract() -> None:
    assert {c.name: c.value for c in ExitCode} == {
        "OK": 0, "FAILURE": 1, "CONFIG": 2, "UNREACHABLE": 3, "INTERRUPTED": 130}


def test_docs_table_every_exit_code() -> None:
    text = (REPO / "docs" / "cli.md").read_text()
    rows = dict(re.findall(r"^\| (\d+) \| `([A-Z_]+)` \|", text, flags=re.M))
    assert rows == {str(c.value): c.name for c in ExitCode}


# -- key expressions ----------------------------------------------------------------------

KEY_START = re.compile(r"qswarm(-channel)?/")
KEY_SOURCES = ("protocol", "qswarm_net", "robot_agent", "coordinator", "tests", "bench")
KEYS_HOME = {
    "protocol/keys.py",  # the one module that builds keys
    "tests/unit/test_protocol_keys.py",  # its test: the documented layout, spelled out
}
RAW = "# raw key"
"""A line that must spell a key by hand (a malformed one, to test that it is refused)."""


def _docstrings(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            for stmt in node.body:
                if (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant)
                        and isinstance(stmt.value.value, str)):
                    out.add(id(stmt.value))
    return out


def hand_written_keys(source: str) -> list[int]:
    """Lines of `source` with a string (or f-string) that starts like a key expression."""
    tree = ast.parse(source)
    skip = _docstrings(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            skip.update(id(v) for v in node.values[1:])
    text = source.splitlines()
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            node = node.values[0] if node.values else node
        if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                and id(node) not in skip and KEY_START.match(node.value)
                and RAW not in text[node.lineno - 1]):
            lines.append(node.lineno)
    return sorted(set(lines))


@pytest.mark.parametrize("snippet", [
    'KEY = "qswarm/s/status/1"\n',
    'key = f"qswarm/{swarm}/alive/robot/{robot_id}"\n',
    'key = f"qswarm-channel/{swarm}/job/{client}"\n',
    'prefix = "qswarm/"\n',
])
def test_the_key_scan_catches_a_key_written_by_hand(snippet: str) -> None:
    assert hand_written_keys(snippet)


def test_the_key_scan_lets_docstrings_and_raw_keys_pass() -> None:
    assert not hand_written_keys(
        '"""Keys look like qswarm/<swarm>/status/<id>."""\n'
        'def f():\n    """`qswarm/<s>/**`"""\n'
        'bad = "qswarm/s/status/01"  # raw key: not canonical\n'
        'help = "the key chunk after qswarm/"\n')


def test_only_protocol_keys_builds_key_expressions() -> None:
    found = []
    for top in KEY_SOURCES:
        for path in sorted((REPO / top).rglob("*.py")):
            rel = path.relative_to(REPO).as_posix()
            if rel in KEYS_HOME:
                continue
            found += [f"{rel}:{line}" for line in hand_written_keys(path.read_text())]
    assert not found, f"key expressions written by hand (use protocol.keys): {found}"
