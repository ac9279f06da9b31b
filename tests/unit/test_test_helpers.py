"""Test helpers live in tests/testkit.py only: no test or bench file defines one of them
again, starts `qswarm` through its own subprocess wrapper, or hand-picks a port."""

from __future__ import annotations

import ast
from itertools import pairwise
from pathlib import Path

import pytest

import testkit

ROOT = Path(__file__).resolve().parents[2]
HOME = ROOT / "tests" / "testkit.py"

HELPERS = frozenset(testkit.__all__) | {
    # the names the copies had before they moved into testkit
    "_qswarm", "qswarm", "Inbox", "Sink", "random_density", "_free_port",
}
PORT_KEYWORDS = frozenset({"first_port"})  # a sweep binds from there (`port=` may be data)


def _called(node: ast.Call) -> str | None:
    func = node.func
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return None


def _runs_qswarm_module(node: ast.List | ast.Tuple | ast.Call) -> bool:
    """`[..., "-m", "qswarm_net", ...]`: an argv of its own for the qswarm command."""
    items = node.args if isinstance(node, ast.Call) else node.elts
    words = [i.value for i in items if isinstance(i, ast.Constant)]
    return any(a == "-m" and b == "qswarm_net" for a, b in pairwise(words))


def copies(source: str, name: str = "<source>") -> list[str]:
    """What in `source` repeats a testkit helper: a definition with a helper's name, an argv
    that runs `qswarm_net` by hand, `free_port` with a starting port or from elsewhere than
    testkit, a literal `first_port=`. One line per finding."""
    found = []
    for node in ast.walk(ast.parse(source, name)):
        where = f"{name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            if node.name in HELPERS:
                found.append(f"{where}: defines {node.name} (import it from testkit)")
        elif isinstance(node, ast.ImportFrom):
            if node.module != "testkit" and any(a.name == "free_port" for a in node.names):
                found.append(f"{where}: free_port from {node.module} (use testkit's)")
        elif isinstance(node, ast.List | ast.Tuple) and _runs_qswarm_module(node):
            found.append(f"{where}: runs qswarm_net by hand (testkit.run_qswarm or "
                         "qswarm_process, or qswarm_net.swarm.qswarm_command)")
        elif isinstance(node, ast.Call):
            if _runs_qswarm_module(node):
                found.append(f"{where}: runs qswarm_net by hand (testkit.run_qswarm)")
            if _called(node) in ("free_port", "_free_port") and (node.args or node.keywords):
                found.append(f"{where}: free_port with a hand-picked start")
            for keyword in node.keywords:
                value = keyword.value
                if (keyword.arg in PORT_KEYWORDS and isinstance(value, ast.Constant)
                        and isinstance(value.value, int)):
                    found.append(f"{where}: {keyword.arg}={value.value} is hand-picked "
                                 "(testkit.free_port)")
    return found


def _sources() -> list[Path]:
    files = sorted((ROOT / "tests").rglob("*.py")) + sorted((ROOT / "bench").rglob("*.py"))
    return [f for f in files if f != HOME]


def test_no_test_or_bench_file_repeats_a_testkit_helper():
    assert len(_sources()) > 50
    found = [line for path in _sources()
             for line in copies(path.read_text(encoding="utf-8"),
                                str(path.relative_to(ROOT)))]
    assert found == []


@pytest.mark.parametrize("copy", [
    "def run_virtual(coro):\n    pass\n",
    "def random_rho(rng, d):\n    pass\n",
    "def random_states(rng, n, d):\n    pass\n",
    "class Collector:\n    pass\n",
    "def test_x():\n    class Inbox:\n        pass\n",
    "async def qswarm_process(*args):\n    pass\n",
    "def _qswarm(*args):\n    pass\n",
    "def _free_port():\n    pass\n",
    "import subprocess, sys\n"
    "def run(*args):\n"
    "    return subprocess.run([sys.executable, '-m', 'qswarm_net', *args])\n",
    "from qswarm_net.transport import free_port\n",
    "from testkit import free_port\nport = free_port(24000)\n",
    "config = SweepConfig(first_port=17930)\n",
])
def test_each_kind_of_copy_is_found(copy):
    assert copies(copy)


def test_what_testkit_offers_is_not_a_copy():
    assert copies("from testkit import free_port, run_qswarm\n"
                  "proc = run_qswarm('run', '-l', f'tcp/127.0.0.1:{free_port()}')\n") == []
