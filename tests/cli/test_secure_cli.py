"""`qswarm secure init` and `--secure` as a user runs them: the folder, and the refusals
(exit 2, naming the flag) before any session opens."""

from __future__ import annotations

import stat

import pytest

from testkit import free_port, run_qswarm

TIMEOUT = 60


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    port = free_port()  # free now: nothing listens there in these tests
    folder = tmp_path_factory.mktemp("cli") / "swarm-keys"
    proc = run_qswarm("secure", "init", str(folder), "--robots", "3", "--swarm", "lab",
                      "--port", str(port), timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    assert "robot-1 .. robot-3" in proc.stdout
    return folder


def test_init_writes_every_node_and_refuses_to_overwrite(keys):
    names = sorted(p.name for p in keys.iterdir())
    for node in ("router", "coordinator", "robot-1", "robot-3", "observer"):
        assert {f"{node}.crt", f"{node}.key", f"{node}.json5"} <= set(names)
        assert stat.S_IMODE((keys / f"{node}.key").stat().st_mode) == 0o600
    again = run_qswarm("secure", "init", str(keys), "--robots", "3", timeout=TIMEOUT)
    assert again.returncode == 2 and "not empty" in again.stderr
    bad = run_qswarm("secure", "init", str(keys.parent / "x"), "--robots", "0", timeout=TIMEOUT)
    assert bad.returncode == 2 and "robots" in bad.stderr
    assert not (keys.parent / "x").exists()


@pytest.mark.parametrize(("command", "field"), [
    (["agents", "--ids", "2-5"], "ids: 'robot-4' has no config"),
    (["coordinator", "--robots", "3", "-c", "nothing.json5"], "config:"),
    (["coordinator", "--robots", "3", "--swarm", "other"], "swarm:"),
    (["state", "--as", "robot-9"], "as: 'robot-9' has no config"),
    (["launch", "--robots", "3", "-l", "tls/127.0.0.1:7447"], "listen:"),
    (["coordinator", "--robots", "3", "--link", "ble"], "link: link 'ble' carries frames"),
])
def test_secure_refusals_name_the_flag(keys, command, field):
    proc = run_qswarm(*command, "--secure", str(keys), timeout=TIMEOUT)
    assert proc.returncode == 2, proc.stderr
    assert field in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_folder_that_is_not_a_secure_one_is_refused(tmp_path):
    proc = run_qswarm("router", "--secure", str(tmp_path), timeout=TIMEOUT)
    assert proc.returncode == 2 and "not a secure folder" in proc.stderr


def test_nothing_listening_is_exit_3_not_a_hang(keys):
    proc = run_qswarm("agents", "--ids", "1", "--secure", str(keys), "--join-timeout", "1",
                      timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
