"""Frame tags across two real Zenoh sessions: forged, flipped and replayed samples are
counted by cause and dropped before the receive shaper draws anything for them."""

from __future__ import annotations

import time

import pytest

from protocol import Family, MissionComplete, RobotMode, StatusUpdate, encode, keys
from qswarm_net.links import profile
from qswarm_net.security import init_secure, plan
from qswarm_net.security._tags import frame_auth
from qswarm_net.transport import SessionConfig, open_session

from testkit import collect, free_port, wait_matching

pytestmark = pytest.mark.asyncio


async def test_only_samples_tagged_by_their_sender_reach_a_handler(tmp_path):
    folder = init_secure(tmp_path / "keys", plan(robots=2))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    robot_cfg = SessionConfig(listen=(endpoint,), auth=frame_auth(folder, ["robot-1"]))
    coord_cfg = SessionConfig(mode="client", connect=(endpoint,),
                              auth=frame_auth(folder, ["coordinator"]))
    lossy = profile("wifi")
    async with open_session(robot_cfg) as rs, open_session(coord_cfg) as cs:
        robot = rs.open_bus(1)
        coordinator = cs.open_bus(0, role="coordinator", link=lossy)
        status = collect(coordinator, keys.family_pattern("default", Family.STATUS))
        commands = collect(robot, keys.global_key("default"))
        status_1 = keys.robot_key("default", "status", 1)
        await wait_matching(rs, status_1)
        await wait_matching(cs, keys.global_key("default"))

        taken: list[tuple[bytes, bytes]] = []  # what the relay saw of robot 1's status

        def tap_sample(sample) -> None:
            if sample.attachment is not None:
                taken.append((sample.payload.to_bytes(), sample.attachment.to_bytes()))

        tap = cs.zenoh.declare_subscriber(status_1, tap_sample)
        await robot.publish(StatusUpdate(0.5, RobotMode.ACTIVE, 0))
        await coordinator.publish(MissionComplete(7, True))
        await status.wait(1, timeout=10)
        await commands.wait(1, timeout=10)
        received = coordinator.link_stats.frames_received

        frame, attachment = taken[0]
        flipped = bytearray(frame)
        flipped[-2] ^= 0x10
        now = time.time_ns()
        rs.put_raw(status_1, bytes(flipped), attachment=attachment)           # a bit flipped
        rs.put_raw(status_1, frame, attachment=attachment)                    # replayed
        rs.put_raw(status_1, encode(StatusUpdate(0.1, RobotMode.IDLE, 0), 1, 9, now))  # no tag
        forged = encode(MissionComplete(7, True), 0, 9, now)
        cs.put_raw(keys.global_key("default"), forged, attachment=b"\xa7" + bytes(70))
        await robot.publish(StatusUpdate(0.4, RobotMode.ACTIVE, 0))  # the genuine one after
        await status.wait(2, timeout=10)
        await coordinator.publish(MissionComplete(8, True))
        await commands.wait(2, timeout=10)
        tap.undeclare()

    assert [env.message.battery for env in status.items] == [0.5, 0.4]
    assert dict(coordinator.stats.rejected) == {"auth_bad_tag": 1, "auth_replay": 1,
                                                "auth_missing": 1}
    assert dict(robot.stats.rejected) == {"auth_bad_tag": 1}
    assert [env.message for env in commands.items] == [MissionComplete(7, True),
                                                         MissionComplete(8, True)]
    # the shaper (loss and latency draws) saw only the genuine second frame
    assert coordinator.link_stats.frames_received == received + 1


async def test_a_secure_fragment_and_its_auth_block_fit_the_links_mtu(tmp_path):
    import dataclasses

    from protocol import PositionUpdate
    from qswarm_net.errors import ConfigError
    from qswarm_net.links import LossConfig

    folder = init_secure(tmp_path / "keys", plan(robots=1))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    zigbee = dataclasses.replace(profile("zigbee"), loss=LossConfig())  # 84-byte frames
    async with (open_session(SessionConfig(listen=(endpoint,),
                                           auth=frame_auth(folder, ["robot-1"]))) as rs,
                open_session(SessionConfig(mode="client", connect=(endpoint,),
                                           auth=frame_auth(folder, ["coordinator"]))) as cs):
        with pytest.raises(ConfigError) as refused:  # no room beside a 71-byte signature
            rs.open_bus(1, link=profile("ble"))
        assert refused.value.field == "link"
        robot = rs.open_bus(1, link=zigbee)
        coordinator = cs.open_bus(0, role="coordinator", link=zigbee)
        key = keys.robot_key("default", Family.LOCALIZATION, 1)
        got = collect(coordinator, key)
        await wait_matching(rs, key)
        on_air: list[int] = []  # each sample's payload and auth block (no fragment header)
        tap = cs.zenoh.declare_subscriber(key, lambda s: on_air.append(
            len(s.payload.to_bytes()) + len(s.attachment.to_bytes()) - 9))
        position = PositionUpdate(1.5, -2.0, 0.25, covariance=[0.5] * 9)
        assert await robot.publish(position)
        await got.wait(1, timeout=10)
        tap.undeclare()
    assert got.items[0].message == position
    assert len(on_air) > 1 and max(on_air) <= 84


async def test_a_host_submits_to_the_channel_service_for_its_own_robots_only(tmp_path):
    import asyncio
    import dataclasses

    from qswarm_net.links import ChannelModel, LinkStats, LossConfig
    from qswarm_net.swarm._channel import ChannelService
    from qswarm_net.transport import ChannelInfo, connect_channel, encode_jobs

    folder = init_secure(tmp_path / "keys", plan(robots=3, hosts={"host-1": (1, 2)}))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    link = dataclasses.replace(profile("zigbee"), loss=LossConfig())
    swarm = "default"
    job = keys.channel_job_key(swarm, "host-1")
    async with (open_session(SessionConfig(listen=(endpoint,),
                                           auth=frame_auth(folder, ["channel"]))) as cs,
                open_session(SessionConfig(mode="client", connect=(endpoint,), auth=frame_auth(
                    folder, ["host-1", "robot-1", "robot-2"]))) as host,
                open_session(SessionConfig(mode="client", connect=(endpoint,),
                                           auth=frame_auth(folder, ["robot-3"]))) as thief):
        loop = asyncio.get_running_loop()
        model = ChannelModel(link)
        service = ChannelService(cs, model, secure=True, hosts={"host-1": (1, 2)})
        forgery_refused = asyncio.Event()  # the thief's batch comes over another session

        class Watched:
            off_loop = False

            def on_payload(self, *sample) -> None:
                service.on_payload(*sample)
                if service.rejected:
                    forgery_refused.set()

        cs.add_receiver(keys.channel_job_pattern(swarm), Watched(), batched=True)
        epoch_ns = time.time_ns() - round(loop.time() * 1e9)  # modelled t = this loop's time
        info = ChannelInfo(link.name, link.time_scale, link.seed, epoch_ns, 0.05).encode()
        cs.declare_queryable(keys.channel_info_key(swarm), lambda: info)
        client = await connect_channel(host, link, client="host-1", timeout=10)
        await wait_matching(host, job)
        await wait_matching(thief, job)
        # the host's own batches for robot 3 (not its robot), and one on the host's key
        # tagged with robot 3's key: refused; then a frame of each of its robots goes out
        batch = encode_jobs([(3, 90, client.now(), [40])])
        host.put_raw(job, batch, attachment=host.commons.auth.seal_named(job, batch))
        forged = encode_jobs([(2, 91, client.now(), [40])])
        thief.put_raw(job, forged, attachment=thief.commons.auth.seal_named(
            keys.channel_job_key(swarm, "robot-3"), forged))
        puts: list[int] = []
        sent = await asyncio.gather(*(
            client.transmitter(node, LinkStats()).send(b"x" * 40,
                                                       lambda p, a, node=node: puts.append(node),
                                                       extra_bytes=23)
            for node in (1, 2)))
        await asyncio.wait_for(forgery_refused.wait(), 10)
        client.close()
        await model.close()
    assert sent == [True, True] and sorted(puts) == [1, 2]
    assert service.refused == 1
    assert service.rejected == {"auth_bad_tag": 1}
    assert service.clients == {"host-1"}
