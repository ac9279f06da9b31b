"""Tagged query replies across real Zenoh sessions: a reply counts only when the node its
key names tagged it over this query's nonce; forged and replayed replies are counted by
cause and dropped."""

from __future__ import annotations

import pytest
import zenoh

from protocol import keys
from qswarm_net.security import init_secure, plan
from qswarm_net.security._tags import frame_auth
from qswarm_net.transport import SessionConfig, open_session

from testkit import free_port, wait_matching

pytestmark = pytest.mark.asyncio


def _node_config(folder, endpoint: str):
    """`config(*nodes, listen=False)`: a session on `endpoint` tagging as `nodes`."""

    def config(*nodes: str, listen: bool = False) -> SessionConfig:
        where = {"listen": (endpoint,)} if listen else {"mode": "client", "connect": (endpoint,)}
        return SessionConfig(**where, auth=frame_auth(folder, list(nodes)))

    return config


async def test_only_replies_tagged_over_the_querys_nonce_by_their_node_are_kept(tmp_path):
    folder = init_secure(tmp_path / "keys", plan(robots=2))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    config = _node_config(folder, endpoint)

    state, host, info = (keys.state_key("default"), keys.host_pattern("default"),
                         keys.channel_info_key("default"))
    async with (open_session(config("coordinator", listen=True)) as coordinator,
                open_session(config("robot-1", "robot-2")) as robots,
                open_session(config("channel")) as channel,
                open_session(config("robot-1")) as thief,
                open_session(config("observer")) as observer):
        coordinator.declare_queryable(state, lambda: b"genuine state")
        robots.declare_queryable(keys.host_key("default", "host-1"), lambda: [
            (keys.host_key("default", keys.robot_name(i)), b"report %d" % i) for i in (1, 2)])
        channel.declare_queryable(info, lambda: b"channel info")
        assert await observer.get(state) == [b"genuine state"]
        assert sorted(await coordinator.get(host)) == [b"report 1", b"report 2"]
        assert await observer.get(info) == [b"channel info"]
        assert not observer.commons.rejected

        # a reply recorded from an earlier query, answered again (over another nonce)
        recorded = next(iter(observer.zenoh.get(state, attachment=b"n" * 16))).ok
        recorded = recorded.attachment.to_bytes()
        asked: set[str] = set()  # which of the thief's queryables a query has reached

        def replay(q: zenoh.Query) -> None:
            asked.add("replayer")
            q.reply(state, b"genuine state", attachment=recorded)

        def forge(q: zenoh.Query) -> None:  # an untagged reply, and robot 1 speaking
            asked.add("forger")                # for robot 2 with its own key
            q.reply(keys.host_key("default", "robot-2"), b"forged 2")
            q.reply(keys.host_key("default", "robot-2"), b"forged 2", attachment=frame_auth(
                folder, ["robot-1"]).seal_reply(keys.host_key("default", "robot-1"),
                                                b"forged 2", q.attachment.to_bytes()))

        replayer = thief.zenoh.declare_queryable(
            state, zenoh.handlers.Callback(replay, indirect=False))
        forger = thief.zenoh.declare_queryable(
            keys.host_key("default", "host-2"), zenoh.handlers.Callback(forge, indirect=False))
        # until its declaration has reached the router, a query does not reach a queryable
        while "replayer" not in asked:
            assert await observer.get(state) == [b"genuine state"]
        while "forger" not in asked:
            assert sorted(await coordinator.get(host)) == [b"report 1", b"report 2"]
        replayer.undeclare()
        forger.undeclare()
    assert dict(observer.commons.rejected) == {"auth_bad_tag": 1}
    assert dict(coordinator.commons.rejected) == {"auth_missing": 1, "auth_bad_tag": 1}


async def test_a_secure_tap_shows_only_frames_tagged_by_their_sender(tmp_path):
    import asyncio
    import time

    from protocol import MissionComplete, encode
    from qswarm_net.cli._live import Tap

    folder = init_secure(tmp_path / "keys", plan(robots=1))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    coordinator = frame_auth(folder, ["coordinator"])
    glob = keys.global_key("default")
    async with (open_session(SessionConfig(listen=(endpoint,))) as sender,
                open_session(SessionConfig(mode="client", connect=(endpoint,))) as watcher):
        tap = Tap(watcher.zenoh, glob, auth=frame_auth(folder, ["observer"]))
        await wait_matching(sender, glob)
        frame = encode(MissionComplete(3, True), 0, 1, time.time_ns())
        tag = coordinator.seal(0, glob, frame, None)
        sender.put_raw(glob, frame, attachment=tag)
        sender.put_raw(glob, frame, attachment=tag)                          # replayed
        sender.put_raw(glob, encode(MissionComplete(4, True), 0, 2, time.time_ns()))  # no tag
        sender.put_raw(glob, frame, attachment=b"\xa7" + bytes(70))          # forged
        last = encode(MissionComplete(5, True), 0, 3, time.time_ns())  # the genuine last one
        sender.put_raw(glob, last, attachment=coordinator.seal(0, glob, last, None))

        def until_last() -> list:
            out = []
            for got in tap.frames(time.monotonic() + 30.0):
                out.append(got.data)
                if got.data == last:
                    return out
            return out

        frames = await asyncio.to_thread(until_last)
        tap.close()
    assert frames == [frame, last]
    assert dict(tap.refused) == {"auth_replay": 1, "auth_missing": 1, "auth_bad_tag": 1}


def _report(robot: int, round_: int) -> dict:
    return {"id": robot, "round": round_, "applied": round_ - 1, "encoding": "amplitude",
            "re": [1.0, 0.0], "im": [0.0, 0.0], "x": float(robot), "y": 0.0, "proximity": 0.0}


async def test_a_resume_reply_speaks_only_for_the_robot_whose_key_tagged_it(tmp_path):
    import msgpack

    from qswarm_net.swarm import learn_resume_point

    folder = init_secure(tmp_path / "keys", plan(robots=5))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    config = _node_config(folder, endpoint)

    def reply(robot: int, *reports: dict) -> tuple[str, bytes]:
        return (keys.host_key("default", keys.robot_name(robot)),
                msgpack.packb({"robots": list(reports)}))

    async with (open_session(config("coordinator", listen=True)) as coordinator,
                open_session(config("robot-1", "robot-2")) as host,
                open_session(config("robot-3")) as thief):
        host.declare_queryable(keys.host_key("default", "host-1"),
                               lambda: [reply(1, _report(1, 4)), reply(2, _report(2, 4))])
        # robot 3's key, answering for robot 5 (a later round, to move the mission on), and
        # for itself and robot 5 in one reply
        thief.declare_queryable(keys.host_key("default", "host-2"), lambda: [
            reply(3, _report(5, 9)), reply(3, _report(3, 4), _report(5, 4))])
        for name in ("host-1", "host-2"):
            await wait_matching(coordinator, keys.host_key("default", name), queryable=True)
        resume = await learn_resume_point(coordinator)
    assert resume is not None and resume.round == 4
    assert sorted(r[0] for r in resume.reports) == [1, 2]
    assert dict(coordinator.commons.rejected) == {"sender_mismatch": 2}
