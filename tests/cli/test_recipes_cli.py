"""Every command block marked runnable in README.md and docs/*.md runs and exits 0, so that
a recipe cannot drift from the commands (docs/testing.md, "Runnable recipes").

A block is runnable when its info string is `sh runnable`, optionally with `timeout=S`
(seconds per command, default 60). Each command (a line; a trailing backslash continues
it) runs in bash in a fresh temporary folder that holds a copy of `examples/`, with
`qswarm` meaning this interpreter's `python -m qswarm_net`."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_TIMEOUT_S = 60.0
_FENCE = re.compile(r"^```sh runnable(?P<options>[^\n]*)\n(?P<body>.*?)^```\s*$", re.M | re.S)


def runnable_commands(text: str) -> list[tuple[str, float]]:
    """(command, timeout) of every runnable block of a Markdown text, in order."""
    found = []
    for block in _FENCE.finditer(text):
        options = dict(opt.split("=", 1) for opt in block["options"].split() if "=" in opt)
        timeout = float(options.get("timeout", DEFAULT_TIMEOUT_S))
        for command in block["body"].replace("\\\n", " ").splitlines():
            if command.strip() and not command.lstrip().startswith("#"):
                found.append((command.strip(), timeout))
    return found


def _recipes() -> list[tuple[str, str, float]]:
    return [(path.relative_to(ROOT).as_posix(), command, timeout)
            for path in (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
            for command, timeout in runnable_commands(path.read_text(encoding="utf-8"))]


RECIPES = _recipes()


def test_the_convention_is_parsed_as_documented():
    text = ("```sh runnable timeout=5\nqswarm links   # x\nqswarm run \\\n  --robots 2\n```\n"
            "```sh\nqswarm launch\n```\n")
    assert runnable_commands(text) == [("qswarm links   # x", 5.0),
                                       ("qswarm run    --robots 2", 5.0)]


def test_the_readme_keeps_its_runnable_recipes():
    readme = [command for where, command, _ in RECIPES if where == "README.md"]
    assert any(c.startswith("qswarm run --file examples/mission.toml") for c in readme)
    assert any(c.startswith("qswarm links") for c in readme)


@pytest.mark.parametrize(("where", "command", "timeout"), RECIPES,
                         ids=[f"{w}: {c.split('#')[0].strip()}" for w, c, _ in RECIPES])
def test_a_runnable_recipe_runs(tmp_path, where, command, timeout):
    assert not command.rstrip().endswith("&"), f"{where}: a recipe in the background"
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    script = f'qswarm() {{ {shlex.quote(sys.executable)} -m qswarm_net "$@"; }}\n{command}\n'
    done = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True,
                          text=True, timeout=timeout, check=False)
    assert done.returncode == 0, (f"{where}: `{command}` exited {done.returncode}\n"
                                  f"{done.stderr[-3000:]}")
