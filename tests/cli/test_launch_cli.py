"""`qswarm launch` as a user runs it: real processes, their merged JSON, Ctrl-C, a child
that dies. Every process is stopped by its own pid with a timeout."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from qswarm_net.testing import free_endpoint

from testkit import qswarm_process, run_qswarm

TIMEOUT = 90
MISSION = ["--strategy", "cptp", "--seed", "3", "--quiet"]


def _gone(pid: int) -> bool:
    """The process has ended (a zombie that nobody reaped yet counts as ended)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


def _wait_for(predicate, what: str, proc: subprocess.Popen, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        if proc.poll() is not None:
            raise AssertionError(f"the launcher exited ({proc.returncode}) before {what}")
        time.sleep(0.05)
    raise AssertionError(f"no {what} within {timeout} s")


def test_launch_merges_the_processes_and_a_robot_behaves_as_in_one_process(tmp_path):
    out, logs, mcap = tmp_path / "launch.json", tmp_path / "logs", tmp_path / "run.mcap"
    settings = tmp_path / "swarm.toml"  # the flags' names as keys; the command line wins
    settings.write_text('robots = 6\niterations = 10\nstrategy = "hybrid"\n')
    proc = run_qswarm("launch", "--file", str(settings), *MISSION, "--processes", "3",
                      "--json", str(out), "--logs", str(logs), "--record", str(mcap),
                      "-l", free_endpoint(), timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert data["schema"] == 14 and len(data["rounds"]) == 11
    assert set(data["rejected_input"]) == {"bus", "coordinator", "robots", "total"}
    roles = [(p["role"], p["robots"], p["exit_code"]) for p in data["processes"]]
    assert roles[1:] == [("coordinator", 0, 0), ("agents", 2, 0), ("agents", 2, 0),
                         ("agents", 2, 0)]
    assert roles[0][0] == "router"
    assert str(logs) in proc.stderr and data["logs"] == str(logs)
    assert {p.name for p in logs.iterdir()} >= {"router.log", "coordinator.log",
                                                "agents-1.log", "agents-3.json"}
    # every process's traffic is in: each robot sent a report per round
    assert data["messages"]["sent_by_family"]["quantum"] >= 6 * 11
    assert set(data["latency_ms"]["quantum"]) == {"p50", "p90", "p99"}
    trips = data["round_trip_ms"]  # update out to report in, on the coordinator's clock
    assert trips["count"] >= 6 * 10 and 0 < trips["p50"] <= trips["p99"]
    assert data["time"]["setup_s"] > 0
    assert data["strategy"] == "cptp"
    from qswarm_net.recording import iter_frames

    reports = sum(1 for f in iter_frames(mcap) if f.kind == 70)  # StateReport, every process
    assert reports >= 6 * 11
    # robots draw their start from (seed, robot id): the same mission in one process
    single = tmp_path / "run.json"
    run = run_qswarm("run", "--robots", "6", "--iterations", "10", *MISSION, "--json",
                     str(single), "-l", free_endpoint(), timeout=TIMEOUT)
    assert run.returncode == 0, run.stderr
    one = json.loads(single.read_text())["final"]["trace_distance"]
    assert data["final"]["trace_distance"] == pytest.approx(one, abs=1e-9)


def test_launch_on_a_contended_link_shares_one_channel_across_its_processes(tmp_path):
    out, logs = tmp_path / "launch.json", tmp_path / "logs"
    proc = run_qswarm("launch", "--robots", "6", "--processes", "2", "--link", "zigbee",
                      "--time-scale", "2", "--iterations", "3", "--tolerance", "0", *MISSION,
                      "--json", str(out), "--logs", str(logs), "-l", free_endpoint(),
                      timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    roles = [p["role"] for p in data["processes"]]
    assert roles.count("channel") == 1 and roles.count("agents") == 2
    channel = data["channel"]
    assert channel["link"] == "zigbee" and channel["malformed"] == 0
    assert channel["late"] <= 0.1 * channel["frames"]  # a loaded host may stall a process
    assert channel["senders"] == 7                  # six robots and the coordinator
    link = data["link_stats"]
    decided = link["frames_sent"] + sum(n for cause, n in link["drops"].items()
                                        if cause in ("collision", "channel_busy",
                                                     "duty_cycle", "queue_full"))
    assert channel["frames"] == decided            # every frame went through the service
    assert channel["busy_s"] > link["airtime_s"] > 0   # busy time holds the ACKs too


@contextlib.contextmanager
def _launch_at_round_2(tmp_path: Path, *extra: str):
    """A launch of a slow mission, once its coordinator has finished round 2: (launcher,
    its JSON path, {child name: pid}). The launcher is stopped after, if it still runs (its
    children die with it)."""
    out, logs, router = tmp_path / "launch.json", tmp_path / "logs", free_endpoint()
    with qswarm_process("launch", "--robots", "4", "--processes", "2", "--link", "ble",
                        "--tolerance", "0", *MISSION, "--json", str(out), "--logs", str(logs),
                        "-l", router, *extra, stdout=subprocess.PIPE,
                        stderr=subprocess.PIPE) as proc:
        listing = logs / "processes.json"
        _wait_for(listing.is_file, "the processes", proc)
        children = {p["name"]: p["pid"] for p in json.loads(listing.read_text())}
        _wait_for(lambda: _coordinator_round(router) >= 2, "round 2", proc)
        yield proc, out, children


def test_sigint_stops_every_process_and_leaves_no_orphan(tmp_path):
    with _launch_at_round_2(tmp_path, "--iterations", "100000") as (proc, out, children):
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, stderr
    assert all(_gone(pid) for pid in children.values()), children
    data = json.loads(out.read_text())
    assert len(data["rounds"]) >= 3
    roles = {p["role"]: p for p in data["processes"]}
    assert set(roles) == {"router", "channel", "coordinator", "agents"}  # ble: one channel
    assert roles["coordinator"]["exit_code"] == 130  # the coordinator reported, then ended


def test_a_dying_child_is_reported_and_the_others_finish(tmp_path):
    with _launch_at_round_2(tmp_path, "--iterations", "14") as (proc, out, children):
        os.kill(children["agents-2"], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, stderr
    assert f"agents-2 (pid {children['agents-2']}) exited with code -9 (SIGKILL)" in stderr
    assert "last lines of its log" in stderr
    data = json.loads(out.read_text())
    entry = next(p for p in data["processes"] if p["name"] == "agents-2")
    assert entry["exit_code"] == -9
    assert data["final"]["members"] == [1, 2]
    assert data["rounds"][-1]["reports"] == 2 and data["rounds"][-1]["missing"] == 0


def _coordinator_round(router: str) -> int:
    """The coordinator's last finished round, asked over Zenoh (-1 if none answers)."""
    import asyncio

    import msgpack

    from protocol import keys
    from qswarm_net.transport import SessionConfig, open_session

    async def ask() -> int:
        config = SessionConfig(swarm="default", mode="client", connect=(router,))
        async with open_session(config) as session:
            replies = await session.get(keys.state_key("default"), timeout=1.0)
        return max((msgpack.unpackb(r)["round"] for r in replies), default=-1)

    try:
        return asyncio.run(ask())
    except Exception:  # the router is not up yet
        return -1


def test_a_crashed_router_and_coordinator_are_restarted_and_the_mission_goes_on(tmp_path):
    with _launch_at_round_2(tmp_path, "--iterations", "40") as (proc, out, children):
        os.kill(children["router"], signal.SIGKILL)
        endpoint = proc.args[proc.args.index("-l") + 1]
        _wait_for(lambda: _coordinator_round(endpoint) >= 5, "round 5 after the restart", proc)
        os.kill(children["coordinator"], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, stderr
    assert "restarting the router" in stderr and "restarting the coordinator" in stderr
    data = json.loads(out.read_text())
    codes = {p["name"]: p["exit_code"] for p in data["processes"]}
    assert codes["router"] == -9 and codes["coordinator"] == -9
    assert codes["coordinator-2"] == 0 and codes["agents-1"] == codes["agents-2"] == 0
    assert data["resumed_at"] >= 5 and data["rounds"][-1]["round"] == 40
    assert data["final"]["members"] == [1, 2, 3, 4]


def test_children_die_with_a_killed_launcher(tmp_path):
    with _launch_at_round_2(tmp_path, "--iterations", "100000") as (proc, _, children):
        proc.kill()  # SIGKILL: the launcher cannot stop anyone itself
        proc.communicate(timeout=TIMEOUT)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not all(map(_gone, children.values())):
            time.sleep(0.05)
        assert all(map(_gone, children.values())), children
