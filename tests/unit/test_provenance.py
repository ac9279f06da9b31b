"""Provenance entries: versions, the checkout's commit, host and command line."""

from __future__ import annotations

import platform
import socket
import subprocess
import sys
from pathlib import Path

import qswarm_net
from qswarm_net.provenance import provenance

ROOT = Path(qswarm_net.__file__).resolve().parent.parent


def test_provenance_names_the_versions_host_and_command():
    entries = provenance()
    assert entries["version"] == qswarm_net.__version__
    assert entries["python"] == platform.python_version()
    assert entries["host"] == socket.gethostname()
    assert entries["command"].split()[0] == sys.argv[0]
    assert entries["zenoh"][0].isdigit()
    assert all(isinstance(v, str) for v in entries.values())


def test_the_commit_is_that_of_the_checkout_when_there_is_one():
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                          capture_output=True, text=True, check=False)
    if head.returncode == 0 and (ROOT / ".git").exists():
        assert provenance()["git_commit"] == head.stdout.strip()
    else:
        assert "git_commit" not in provenance()
