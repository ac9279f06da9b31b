"""The live verbs as a user runs them: subprocesses with timeouts against a real running swarm.

One `qswarm run` (3 robots on the BLE link, whose 20-byte frames fragment every message)
serves the whole module; it runs until the module's tests are done and is stopped by its pid.
"""

from __future__ import annotations

import json
import platform
import subprocess
import time

import numpy as np
import pytest

from protocol import RobotMode, StateReport, encode, keys
from qswarm_net.links import profile

from testkit import free_port, qswarm_process, run_qswarm

TIMEOUT = 60
SWARM = "live"
ROBOTS = {1, 2, 3}


def json_lines(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def endpoint():
    """The endpoint of a running swarm (qswarm run, until the module ends)."""
    where = f"tcp/127.0.0.1:{free_port()}"
    with qswarm_process("run", "--robots", str(len(ROBOTS)), "--link", "ble", "--iterations",
                        "1000000", "--tolerance", "0", "--listen", where, "--swarm", SWARM,
                        "--quiet", stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as proc:
        banner = proc.stderr.readline()  # printed once the swarm's nodes are up
        assert where in banner, banner
        yield where


def live(endpoint: str, *args: str, timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
    """A live verb against the module's swarm, with --json; asserts a clean exit."""
    result = run_qswarm(*args, "-e", endpoint, "--swarm", SWARM, "--json", timeout=timeout)
    assert result.returncode == 0, result.stderr
    return result


def test_state_gives_a_density_matrix_at_its_reported_distance_from_the_target(endpoint):
    from coordinator.target import target_state

    state = json_lines(live(endpoint, "state").stdout)[0]
    assert state["members"] == sorted(ROBOTS)
    assert state["round"] >= 0 and not state["done"]
    pairs = np.asarray(state["rho_swarm"])
    rho = pairs[..., 0] + 1j * pairs[..., 1]
    assert rho.shape == (8, 8)
    assert np.allclose(rho, rho.conj().T) and abs(np.trace(rho) - 1) < 1e-6
    assert np.linalg.eigvalsh(rho).min() > -1e-9
    psi_t = target_state("plane+s", (8.0, 8.0), (10.0, 10.0))  # qswarm run's defaults
    gap = np.linalg.eigvalsh(rho - np.outer(psi_t, psi_t.conj()))
    assert 0.5 * np.abs(gap).sum() == pytest.approx(state["trace_distance"], abs=1e-6)


def test_nodes_lists_the_coordinator_and_every_robot_with_its_status(endpoint):
    nodes = json_lines(live(endpoint, "nodes", "--wait", "10").stdout)
    assert [(n["role"], n["id"]) for n in nodes] == [
        ("coordinator", 0), *(("robot", r) for r in sorted(ROBOTS))]
    for robot in nodes[1:]:
        status = robot["status"]
        assert 0.0 <= status["battery"] <= 1.0 and status["error_code"] == 0
        assert RobotMode(status["mode"]) is RobotMode.ACTIVE
        assert 0 <= status["age_s"] < 10 and abs(status["stamp_ns"] - time.time_ns()) < 30e9


def test_nodes_watch_follows_a_join_and_a_leave(endpoint):
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    with qswarm_process("nodes", "--watch", "--duration", "30", "--wait", "0", "--json",
                        "-e", endpoint, "--swarm", SWARM, grace=TIMEOUT,
                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL) as proc:
        session = zenoh.open(conf)
        try:
            # The snapshot is printed after the watch is declared: a token declared now is
            # news.
            snapshot = [json.loads(proc.stdout.readline()) for _ in range(1 + len(ROBOTS))]
            assert {n["id"] for n in snapshot if n["role"] == "robot"} == ROBOTS
            token = session.liveliness().declare_token(keys.alive_robot_key(SWARM, 77))
            joined = json.loads(proc.stdout.readline())
            token.undeclare()
            left = json.loads(proc.stdout.readline())
        finally:
            session.close()
    assert (joined["event"], joined["role"], joined["id"]) == ("join", "robot", 77)
    assert (left["event"], left["role"], left["id"]) == ("leave", "robot", 77)


def test_echo_decodes_fragmented_broadcast_updates(endpoint):
    lines = json_lines(live(endpoint, "echo", "update", "--count", "6").stdout)
    assert len(lines) == 6
    mixing = [m for m in lines if m["kind"] == "MixingUpdate"]
    assert mixing and {m["kind"] for m in lines} <= {"MixingUpdate", "TargetCloud"}
    for m in lines:
        assert m["key"] == keys.update_key(SWARM, None) and m["sender"] == 0
    for m in mixing:
        body = m["message"]
        assert sorted(body["robot_ids"]) == sorted(ROBOTS) and len(body["gammas"]) == len(ROBOTS)
        assert all(0.0 <= g <= 1.0 for g in body["gammas"])
        target = np.asarray(body["target"])  # [re, im] pairs
        assert target.shape == (8, 2) and abs(np.sum(target**2) - 1) < 1e-3


def test_echo_of_a_key_expression_follows_the_rounds(endpoint):
    key = keys.robot_key(SWARM, "quantum", 0)
    lines = json_lines(live(endpoint, "echo", key, "--count", "3").stdout)
    assert [m["kind"] for m in lines] == ["RoundSummary"] * 3
    rounds = [m["message"]["round"] for m in lines]
    assert rounds == sorted(rounds) and len(set(rounds)) == 3
    assert all(m["message"]["reports"] + m["message"]["missing"] == len(ROBOTS) for m in lines)
    seqs = [m["seq"] for m in lines]
    assert seqs == sorted(seqs)


def test_hz_counts_one_report_per_robot_and_one_summary_per_round(endpoint):
    reports = json_lines(live(endpoint, "hz", "quantum", "--duration", "2.5",
                              "--interval", "1").stdout)
    assert len(reports) >= 2 and reports[-1]["elapsed_s"] >= 2.5
    last = reports[-1]
    counts = {key: stats["messages"] for key, stats in last["keys"].items()}
    assert set(counts) == {keys.robot_key(SWARM, "quantum", n) for n in (0, *ROBOTS)}
    summaries = counts[keys.robot_key(SWARM, "quantum", 0)]
    assert summaries >= 2
    assert all(abs(n - summaries) <= 2 for n in counts.values())
    assert last["all"]["messages"] == sum(counts.values())
    assert last["all"]["hz"] == pytest.approx(sum(s["hz"] for s in last["keys"].values()))


def test_bw_measures_the_frames_and_the_fragments_they_took(endpoint):
    last = json_lines(live(endpoint, "bw", "quantum", "--duration", "2",
                           "--interval", "2").stdout)[-1]
    mtu = profile("ble").max_payload_bytes
    robot = last["keys"][keys.robot_key(SWARM, "quantum", 1)]
    assert robot["messages"] > 0
    # A StateReport of robot 1 of this run's plane+s encoding, encoded here.
    probe = StateReport(10_000, 2, np.full(8, 8**-0.5), 5.0, 5.0, 0.5)
    size = len(encode(probe, sender=1, seq=10_000, stamp_ns=time.time_ns()))
    assert abs(robot["mean_bytes"] - size) <= 4
    assert robot["bytes_per_s"] == pytest.approx(robot["hz"] * robot["mean_bytes"])
    # Each frame of s bytes takes ceil(s / mtu) samples: between s / mtu and s / mtu + 1.
    per_frame = robot["samples"] / robot["messages"]
    assert robot["mean_bytes"] / mtu <= per_frame < robot["mean_bytes"] / mtu + 1
    assert per_frame > 1  # every StateReport came in fragments, and was put back together


def test_pub_sends_one_typed_message_that_echo_receives(endpoint):
    with qswarm_process("echo", keys.family_pattern(SWARM, "status"), "--duration", "30",
                        "--json", "-e", endpoint, "--swarm", SWARM, grace=TIMEOUT,
                        stdout=subprocess.PIPE, stderr=subprocess.PIPE) as watch:
        assert "echoing" in watch.stderr.readline()
        sent = json_lines(live(endpoint, "pub", "StatusUpdate",
                               '{"battery": 0.25, "mode": "FAULT", "error_code": 7}').stdout)[0]
        for line in watch.stdout:
            got = json.loads(line)
            if got["sender"] == sent["sender"]:
                break
    assert got["message"] == {"battery": 0.25, "mode": int(RobotMode.FAULT), "error_code": 7}
    assert got["sender"] not in (0, *ROBOTS)  # an id of its own
    assert got["key"] == keys.robot_key(SWARM, "status", got["sender"])
    assert abs(got["stamp_ns"] - time.time_ns()) < 30e9 and got["seq"] == sent["seq"]


def test_interface_describes_the_fields_echo_prints(endpoint):
    kind = json_lines(run_qswarm("interface", "StateReport", "--json", timeout=TIMEOUT)
                      .stdout)[0]
    assert kind["kind"] == 70 and kind["family"] == "quantum"
    names = [f["name"] for f in kind["fields"]]
    assert names == ["round", "encoding", "amplitudes", "x", "y", "proximity"]  # docs/protocol.md
    assert "m" in next(f for f in kind["fields"] if f["name"] == "x")["description"]
    schema = kind["schema"]
    report = json_lines(live(endpoint, "echo", keys.robot_key(SWARM, "quantum", 2), "--count", "1")
                        .stdout)[0]["message"]
    assert set(report) == set(schema["properties"]) and set(schema["required"]) <= set(report)
    types = {"integer": int, "number": (int, float), "array": list}
    for name, value in report.items():
        assert isinstance(value, types[schema["properties"][name]["type"]]), name
    assert all(len(pair) == 2 for pair in report["amplitudes"])


UNREACHABLE = [
    ("nodes",), ("echo", "status"), ("hz", "quantum"), ("state",),
    ("pub", "MissionPause", '{"mission_id": 1}'), ("record", "{tmp}/never.mcap"),
]


@pytest.mark.parametrize("verb", UNREACHABLE, ids=[v[0] for v in UNREACHABLE])
def test_an_unreachable_swarm_is_one_clear_line_and_exit_status_3(verb, tmp_path):
    nowhere = f"tcp/127.0.0.1:{free_port()}"
    args = [a.replace("{tmp}", str(tmp_path)) for a in verb]
    started = time.monotonic()
    result = run_qswarm(*args, "-m", "client", "-e", nowhere, "--connect-timeout", "0.5",
                        timeout=TIMEOUT)
    assert result.returncode == 3, result.stderr
    assert time.monotonic() - started >= 0.5  # it did retry
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"qswarm {verb[0]}: error: cannot reach {nowhere} within 0.5 s")
    assert ".rs" not in lines[0] and "/." not in lines[0]
    assert list(tmp_path.iterdir()) == []  # the recorder left nothing behind


def _globals(path) -> list:
    from protocol import decode
    from qswarm_net.recording import iter_frames

    return [decode(f.data).message for f in iter_frames(path, keys=keys.global_key("rec"))]


def _record_until_complete(path, flags: list[str], run_flags: list[str], tmp_path) -> dict:
    """`qswarm record --until-complete` started first, then a short `qswarm run`; the
    recorder must stop by itself. Returns the run's --json result."""
    with qswarm_process("record", str(path), "--until-complete", "--swarm", "rec", *flags,
                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as recorder:
        if "--listen" in flags:
            assert "recording" in recorder.stderr.readline()  # subscribed before the swarm
        result = run_qswarm("run", "--robots", "3", "--swarm", "rec", "--quiet",
                            "--json", str(tmp_path / "run.json"), *run_flags, timeout=TIMEOUT)
        assert result.returncode == 0, result.stderr
        assert recorder.wait(timeout=TIMEOUT) == 0
    return json.loads((tmp_path / "run.json").read_text())


def test_record_until_complete_started_before_the_swarm_gets_the_whole_mission(tmp_path):
    from protocol import MissionComplete, MissionStart, RoundSummary, decode
    from qswarm_net.recording import iter_frames

    where = f"tcp/127.0.0.1:{free_port()}"
    path = tmp_path / "mission.mcap"
    run = _record_until_complete(path, ["--listen", where],
                                 ["--connect", where, "--iterations", "5", "--tolerance", "0"],
                                 tmp_path)
    messages = _globals(path)
    assert isinstance(messages[0], MissionStart) and isinstance(messages[-1], MissionComplete)
    assert messages[0].mission_id == messages[-1].mission_id
    summaries = [decode(f.data).message for f in iter_frames(path)]
    rounds = [m.round for m in summaries if isinstance(m, RoundSummary)]
    assert rounds == [r["round"] for r in run["rounds"]]
    import socket

    from testkit import read_mcap

    meta = read_mcap(path).metadata["qswarm"]  # where the file came from
    assert "record" in meta["command"] and "--until-complete" in meta["command"]
    assert meta["host"] == socket.gethostname() and meta["python"] == platform.python_version()


def test_record_until_complete_retries_until_the_swarm_listens(tmp_path):
    from protocol import MissionComplete

    where = f"tcp/127.0.0.1:{free_port()}"
    path = tmp_path / "late.mcap"
    _record_until_complete(path, ["--connect", where, "--connect-timeout", "30"],
                           ["--listen", where, "--link", "ble", "--iterations", "15",
                            "--tolerance", "0"], tmp_path)
    assert isinstance(_globals(path)[-1], MissionComplete)
