"""Exit codes, the same for every command: 2 bad arguments or configuration, 3 could not
connect or join in time (0 and 130 are covered by the run and launch tests)."""

from __future__ import annotations

import socket

import pytest

from qswarm_net.testing import free_endpoint

from testkit import run_qswarm

TIMEOUT = 60


@pytest.fixture
def busy_endpoint():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        yield f"tcp/127.0.0.1:{sock.getsockname()[1]}"


@pytest.mark.parametrize("command", [
    ["run", "--robots", "2"], ["router"], ["coordinator", "--robots", "2"],
    ["agents", "--ids", "1-2"], ["launch", "--robots", "2"],
])
def test_a_busy_listen_port_is_an_error_not_a_move(command, busy_endpoint):
    proc = run_qswarm(*command, "-l", busy_endpoint, timeout=TIMEOUT)
    assert proc.returncode == 2, proc.stderr
    assert "listen" in proc.stderr and busy_endpoint in proc.stderr
    assert "/root/" not in proc.stderr and ".rs:" not in proc.stderr


def test_nothing_to_connect_to_is_exit_code_3():
    nowhere = free_endpoint()
    proc = run_qswarm("agents", "--ids", "1-3", "-e", nowhere, timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    assert f"could not connect to {nowhere}" in proc.stderr
    proc = run_qswarm("coordinator", "--robots", "3", "-e", nowhere, timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    proc = run_qswarm("run", "--robots", "2", "-e", nowhere, timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr


def test_a_swarm_that_does_not_assemble_in_time_is_exit_code_3():
    proc = run_qswarm("coordinator", "--robots", "3", "--join-timeout", "0.5", "-l",
                      free_endpoint(), timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    assert "0 of 3 robots joined; none came in the last 0.5 s" in proc.stderr
    proc = run_qswarm("agents", "--ids", "1-3", "--join-timeout", "0.5", "-l", free_endpoint(),
                      timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    assert "no coordinator announced a mission" in proc.stderr


def test_a_shared_channel_without_its_service_is_exit_code_3():
    proc = run_qswarm("coordinator", "--robots", "3", "--link", "zigbee", "--channel", "shared",
                      "--join-timeout", "0.5", "-l", free_endpoint(), timeout=TIMEOUT)
    assert proc.returncode == 3, proc.stderr
    assert "no channel service" in proc.stderr and "qswarm channel" in proc.stderr


@pytest.mark.parametrize("args, words", [
    (["agents", "--ids", "5-1"], ["ids", "reversed"]),
    (["agents", "--ids", "1-3", "--strategy", "fastest"], ["strategy", "pure-cptp"]),
    (["coordinator", "--join-timeout", "0"], ["join-timeout"]),
    (["launch", "--robots", "2", "--processes", "3"], ["processes", "one process per robot"]),
    (["launch", "--file", "no-such.toml"], ["file", "no such file"]),
    (["channel", "--link", "ideal"], ["link", "ideal"]),
    (["channel", "--link", "lora-sf7", "--channel-lag", "0"], ["channel-lag", "0.001"]),
    (["channel", "--link", "no-such-link"], ["link", "lora-sf7"]),
    (["coordinator", "--link", "zigbee", "--channel", "everywhere"], ["--channel", "shared"]),
])
def test_bad_arguments_are_exit_code_2_and_name_the_flag(args, words, tmp_path):
    import os

    env = {**os.environ, "TMPDIR": str(tmp_path)}
    proc = run_qswarm(*args, timeout=TIMEOUT, env=env)
    assert proc.returncode == 2, proc.stderr
    for word in words:
        assert word in proc.stderr
    assert list(tmp_path.iterdir()) == []  # nothing left on disk: no log folder
