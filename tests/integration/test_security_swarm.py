"""A secure swarm of real processes (TLS, access control, an identity per node) under
attack from a robot's own credentials: forged commands, reports and tokens change nothing.
Certificates are made at test time in the test's folder."""

from __future__ import annotations

import asyncio
import json
import signal
import time

import pytest

from protocol import (
    Encoding,
    MissionComplete,
    RobotMode,
    StateReport,
    StatusUpdate,
    TargetCloud,
    encode,
    keys,
)

from testkit import clean_run, put_matched, read_mcap

pytestmark = pytest.mark.asyncio

MISSION = ("--strategy", "cptp", "--iterations", "400", "--tolerance", "0", "--seed", "3")



def _attack(config, swarm: str, mission_id: int, round_now: int) -> list:
    """Robot 2's credentials used as an attacker would (well-formed frames, fresh stamps):
    a MissionComplete, a TargetCloud to the wrong place, robot 3's reports, robot 3's and
    robot 9's tokens; and on robot 2's own keys, a report and a status stamped at the end
    of time with the last round and sequence number, and a fresh one for round 2**32-2.
    Returns the session and the tokens (alive while the caller holds them)."""
    import zenoh

    session = zenoh.open(config.to_zenoh())
    now = time.time_ns()
    put_matched(session, keys.global_key(swarm),
                 encode(MissionComplete(mission_id, True), 0, 1, now))
    put_matched(session, keys.update_key(swarm, None),
                 encode(TargetCloud(round_now + 1, 0.8, 1.0, 0.5), 0, 2, now))
    psi = [1.0] + [0.0] * (Encoding.PLANE_S.dim - 1)
    for k in range(round_now, round_now + 20):
        put_matched(session, keys.robot_key(swarm, "quantum", 3),
                     encode(StateReport(k, Encoding.PLANE_S, psi, 0.1, 0.1, 1.0), 3, 100 + k,
                            now))
    # on its own keys, stamps and rounds poisoned: the swarm's own checks refuse them
    far, last = 2**64 - 1, 2**32 - 1
    own = keys.robot_key(swarm, "quantum", 2)
    put_matched(session, own, encode(StateReport(last, Encoding.PLANE_S, psi, 0.1, 0.1, 1.0),
                                     2, last, far))
    put_matched(session, own, encode(StateReport(last - 1, Encoding.PLANE_S, psi, 0.1, 0.1,
                                                 1.0), 2, last - 1, now))
    put_matched(session, keys.robot_key(swarm, "status", 2),
                encode(StatusUpdate(0.5, RobotMode.IDLE, 0), 2, last, far))
    tokens = [session.liveliness().declare_token(keys.alive_robot_key(swarm, robot))
              for robot in (3, 9)]
    return [session, *tokens]


async def test_robot_2s_credentials_cannot_stop_steer_or_inflate_a_secure_swarm(
        secure_process_swarm, tmp_path):
    clean = asyncio.ensure_future(clean_run(tmp_path, *MISSION))
    procs = await secure_process_swarm(robots=3)
    swarm = procs.swarm
    await procs.start_router()
    record = await procs.supervisor.start(
        "record", "record", ["record", str(tmp_path / "run.mcap"), "--until-complete",
                             "--secure", str(procs.folder.path)])
    await procs.supervisor.wait_log(record, "recording", procs.timeout)
    nodes = await procs.supervisor.start(  # a live verb, as the observer: joins and leaves
        "nodes", "nodes", ["nodes", "--secure", str(procs.folder.path), "--json", "--watch",
                           "--wait", "0", "--duration", "120"])
    coordinator = await procs.start_coordinator(*MISSION, robots=3)
    agents = [await procs.start_agents("1-2", *MISSION[:2], "--seed", "3"),
              await procs.start_agents("3", *MISSION[:2], "--seed", "3")]
    state = await procs.wait_round(1)
    observer = await procs.observer()
    mission = json.loads((await observer.query(keys.mission_key(swarm), timeout=2.0))[0])
    held = await asyncio.to_thread(_attack, procs.session_config(keys.robot_name(2)), swarm,
                                   mission["mission_id"], state["round"])
    try:
        members = await procs.wait_state(lambda s: s["round"] >= state["round"] + 5,
                                         "five more rounds")
        assert members["members"] == [1, 2, 3]  # robot 9's token was never seen
        assert members["round"] < 400  # the attack landed while the mission ran
        assert await procs.wait_exit(coordinator) == 0
        for child in agents:
            assert await procs.wait_exit(child) == 0
    finally:
        for item in reversed(held):
            await asyncio.to_thread(item.close if hasattr(item, "close") else item.undeclare)
    result = procs.result(coordinator)
    baseline = await clean
    assert len(result["rounds"]) == len(baseline["rounds"]) == 401
    assert all(r["reports"] == 3 and r["missing"] == 0 for r in result["rounds"])
    assert result["final"]["trace_distance"] == pytest.approx(
        baseline["final"]["trace_distance"], abs=1e-9)
    # of all the forgeries only robot 2's poisoned report and status, on its own keys,
    # reached the coordinator (the router dropped the rest), and they carry no tag of robot
    # 2's key: refused before anything read them
    assert 1 <= result["messages"]["rejected"] <= 3
    assert set(result["messages"]["rejected_by_cause"]) == {"auth_missing"}

    procs.kill(nodes, signal.SIGINT)
    assert await procs.wait_exit(nodes) in (0, 130)
    seen = [json.loads(line) for line in procs.log(nodes).splitlines() if line.startswith("{")]
    assert {n["id"] for n in seen if n["role"] == "robot"} == {1, 2, 3}

    assert await procs.wait_exit(record) == 0  # the observer recorded the whole mission
    from qswarm_net.recording import summarize

    topics = {row["topic"] for row in summarize(tmp_path / "run.mcap")["channels"]}
    assert {keys.global_key(swarm), keys.robot_key(swarm, "quantum", 3)} <= topics
    # the recorder checked the tags too: robot 2's untagged forgeries were not written
    recorder = read_mcap(tmp_path / "run.mcap").metadata["qswarm.recorder"]
    assert set(json.loads(recorder["refused_by_cause"])) == {"auth_missing"}
    assert int(recorder["refused"]) >= 1

    refused = await procs.supervisor.start(
        "replay", "replay", ["replay", str(tmp_path / "run.mcap"),
                             "--secure", str(procs.folder.path)])
    assert await procs.wait_exit(refused) == 2
    assert "observer may not publish on" in procs.log(refused)
    own = await procs.supervisor.start(  # robot 1's own topics, as robot 1: allowed
        "replay", "replay-robot-1", ["replay", str(tmp_path / "run.mcap"), "--secure",
                                     str(procs.folder.path), "--as", keys.robot_name(1), "--keys",
                                     f"{keys.swarm_prefix(swarm)}*/1", "--rate", "1000",
                                     "--delay", "0"])
    assert await procs.wait_exit(own) == 0, procs.log(own)
    assert "published" in procs.log(own)


def _submit_as_robot_1(config, folder, swarm: str, timeout: float) -> list:
    """Robot 1's credentials on the channel service: a job on robot 2's job key (the router
    drops it), one on its own key for robot 2's node (the service refuses it), one with no
    tag and one with a flipped bit (refused by cause), one for itself. Returns the answers
    robot 1 got, once the last job's came, each checked against the channel's signature."""
    import threading

    import zenoh

    from qswarm_net.security import frame_auth
    from qswarm_net.transport import decode_grants, encode_jobs

    auth = frame_auth(folder, [keys.robot_name(1)])
    window = auth.window()
    answers: list = []
    got = threading.Event()

    def on_grant(sample) -> None:
        payload = sample.payload.to_bytes()
        tag = None if sample.attachment is None else sample.attachment.to_bytes()
        assert window.admit(str(sample.key_expr), payload, tag) == (None,)
        _, done = decode_grants(payload)
        answers.extend(done)
        if any(d[:2] == [1, 7] for d in done):
            got.set()

    def put_signed(key: str, jobs: list, *, flip: bool = False) -> None:
        batch = encode_jobs(jobs)
        tag = auth.seal_named(key, batch)
        if flip:
            batch = batch[:-1] + bytes((batch[-1] ^ 1,))
        put_matched(session, key, batch, attachment=tag)

    own = keys.channel_job_key(swarm, keys.robot_name(1))
    session = zenoh.open(config.to_zenoh())
    try:
        grants = keys.channel_grant_key(swarm, keys.robot_name(1))
        sub = session.declare_subscriber(grants, on_grant)
        put_matched(session, keys.channel_job_key(swarm, keys.robot_name(2)),  # the router
                    encode_jobs([(2, 5, 0.0, [40])]))                            # drops it
        put_signed(own, [(2, 6, 0.0, [40])])
        put_matched(session, own, encode_jobs([(1, 8, 0.0, [40])]))         # untagged
        put_signed(own, [(1, 9, 0.0, [40])], flip=True)                     # a bit flipped
        put_signed(own, [(1, 7, 0.0, [40])])
        assert got.wait(timeout), answers
        sub.undeclare()
    finally:
        session.close()
    return answers


async def test_the_channel_service_carries_a_robots_frames_for_its_own_node_only(
        secure_process_swarm, tmp_path):
    procs = await secure_process_swarm(robots=2)
    await procs.start_router()
    out = tmp_path / "channel.json"
    channel = await procs.supervisor.start(
        "channel", "channel", ["channel", "--secure", str(procs.folder.path), "--link",
                               "zigbee", "--json", str(out)])
    await procs.supervisor.wait_log(channel, "channel of swarm", procs.timeout)
    answers = await asyncio.to_thread(_submit_as_robot_1, procs.session_config(keys.robot_name(1)),
                                      procs.folder.path, procs.swarm, procs.timeout)
    assert [a[:3] for a in answers] == [[1, 7, None]]   # its own frame went out
    procs.kill(channel, signal.SIGINT)
    assert await procs.wait_exit(channel) == 130
    report = json.loads(out.read_text())
    assert report["refused"] == 1                       # the job for robot 2's node
    assert report["rejected_by_cause"] == {"auth_bad_tag": 1, "auth_missing": 1}
    # robot 2's key: dropped
    assert report["frames"] == 1 and report["clients"] == [keys.robot_name(1)]
