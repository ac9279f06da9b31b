"""The layering contract of pyproject.toml ([tool.importlinter]) holds, and it bites.

The contracts are docs/architecture.md's arrows: layers that only import downwards,
`robot_agent` and `coordinator` as peers that never import each other, and no import cycle
between sibling modules, type-only imports included. CI runs this test, so a crossed layer
or a new cycle fails the suite.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("protocol", "qswarm_net", "robot_agent", "coordinator")
TIMEOUT = 120
_LINT = ("import sys; from importlinter.cli import lint_imports; "
         "sys.exit(lint_imports(no_cache=True))")


def _lint(cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    return subprocess.run([sys.executable, "-c", _LINT], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT)


def _copy_tree(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in PACKAGES:
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    shutil.copy(ROOT / "pyproject.toml", dest / "pyproject.toml")


def test_the_layering_contract_is_kept():
    proc = _lint(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout


def test_a_robot_importing_the_coordinator_breaks_the_contract(tmp_path):
    _copy_tree(tmp_path)
    state = tmp_path / "robot_agent" / "_state.py"
    state.write_text(state.read_text() + "\nfrom coordinator.rounds import ReportTable  # noqa\n")
    proc = _lint(tmp_path)
    assert proc.returncode != 0
    assert "robot_agent._state -> coordinator.rounds" in proc.stdout


def test_a_type_only_cycle_breaks_the_contract(tmp_path):
    _copy_tree(tmp_path)
    quantum = tmp_path / "qswarm_net" / "quantum" / "_validate.py"
    quantum.write_text(quantum.read_text() + "\nfrom typing import TYPE_CHECKING\n"
                       "if TYPE_CHECKING:\n    from qswarm_net.quantum._states import Position\n")
    proc = _lint(tmp_path)
    assert proc.returncode != 0
    assert "No cycles are allowed in qswarm_net.quantum" in proc.stdout
