"""Where a result came from: versions, the checkout's commit, the host and the command line.

Recorded with results (MCAP metadata of `qswarm record`), so that a file found later says
what produced it.
"""

from __future__ import annotations

import platform
import shlex
import socket
import subprocess
import sys
from functools import cache
from importlib import metadata
from pathlib import Path

__all__ = ["git_commit", "provenance"]

_ROOT = Path(__file__).resolve().parent.parent


@cache
def git_commit() -> str | None:
    """The commit of the checkout this package runs from, None when installed elsewhere
    (or git is missing)."""
    if not (_ROOT / ".git").exists():
        return None
    try:
        done = subprocess.run(["git", "-C", str(_ROOT), "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = done.stdout.strip()
    return commit if done.returncode == 0 and commit else None


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "unknown"


def provenance() -> dict[str, str]:
    """{"version" (of qswarm-net), "git_commit" (when run from a checkout), "python",
    "zenoh", "host", "command"} as strings."""
    from qswarm_net import __version__

    entries = {
        "version": __version__,
        "python": platform.python_version(),
        "zenoh": _version("eclipse-zenoh"),
        "host": socket.gethostname(),
        "command": shlex.join(sys.argv),
    }
    commit = git_commit()
    if commit is not None:
        entries["git_commit"] = commit
    return entries
