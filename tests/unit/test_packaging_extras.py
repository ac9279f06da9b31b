"""The extras of pyproject.toml: `[testing]` for users of the pytest plugin stays small;
`[test]`, this project's own suite, adds the references on top of it."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[<>=!~\[; ]", r, maxsplit=1)[0].lower() for r in requirements}


def test_the_testing_extra_has_what_the_plugin_needs_and_no_references():
    extras = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]
    assert _names(extras["testing"]) == {"pytest", "pytest-asyncio"}
    assert all(re.search(r">=\d", r) for r in extras["testing"])  # lower bounds


def test_the_test_extra_is_testing_plus_the_references():
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    test = project["optional-dependencies"]["test"]
    assert f"{project['name']}[testing]" in test
    assert {"qiskit", "qutip"} <= _names(test)


def test_scipy_is_a_reference_of_the_suite_and_not_a_core_dependency():
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    assert "scipy" not in _names(project["dependencies"])
    assert {"scipy", "jsonschema"} <= _names(project["optional-dependencies"]["test"])


def test_no_shipped_module_imports_scipy():
    root = PYPROJECT.parent
    for package in ("protocol", "qswarm_net", "robot_agent", "coordinator"):
        for path in (root / package).rglob("*.py"):
            text = path.read_text()
            assert not re.search(r"^\s*(import|from)\s+scipy", text, re.M), path


def test_the_docs_and_messages_name_the_testing_extra():
    root = PYPROJECT.parent
    for path in (root / "examples" / "test_my_swarm.py", root / "docs" / "testing.md",
                 root / "qswarm_net" / "testing" / "pytest_plugin.py"):
        text = path.read_text()
        assert "qswarm-net[testing]" in text, path
        assert "qswarm-net[test]" not in text, path
