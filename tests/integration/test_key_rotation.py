"""Partial key rotation across real Zenoh sessions: a rotated robot's new keys are taken by
a coordinator that was running before, its old keys are refused, and no other robot's
frames are touched."""

from __future__ import annotations

import time

import pytest

from protocol import Family, PositionUpdate, RobotMode, StatusUpdate, encode, keys
from qswarm_net.security import init_secure, plan, rotate
from qswarm_net.security._tags import frame_auth
from qswarm_net.transport import SessionConfig, open_session

from testkit import collect, free_port, wait_matching

pytestmark = pytest.mark.asyncio


async def test_a_rotated_robots_new_keys_hold_and_its_old_ones_are_refused(tmp_path):
    folder = init_secure(tmp_path / "keys", plan(robots=2))
    endpoint = f"tcp/127.0.0.1:{free_port()}"

    def config(node: str, *, listen: bool = False) -> SessionConfig:
        where = {"listen": (endpoint,)} if listen else {"mode": "client", "connect": (endpoint,)}
        return SessionConfig(**where, auth=frame_auth(folder, [node]))

    swarm = "default"
    status, position = (keys.family_pattern(swarm, Family.STATUS),
                        keys.family_pattern(swarm, Family.LOCALIZATION))
    async with (open_session(config("coordinator", listen=True)) as cs,
                open_session(config("robot-1")) as old,
                open_session(config("robot-2")) as other):
        coordinator = cs.open_bus(0, role="coordinator")
        got = collect(coordinator, status), collect(coordinator, position)
        old_bus, other_bus = old.open_bus(1), other.open_bus(2)
        for key in (keys.robot_key(swarm, Family.STATUS, 1),
                    keys.robot_key(swarm, Family.LOCALIZATION, 1)):
            await wait_matching(old, key)

        async def report(bus, battery: float) -> None:
            await bus.publish(StatusUpdate(battery, RobotMode.ACTIVE, 0))  # MAC'd
            await bus.publish(PositionUpdate(battery, 0.0, 0.0))            # signed

        await report(old_bus, 0.9)
        await got[0].wait(1, timeout=10)
        await got[1].wait(1, timeout=10)
        assert rotate(folder, ["robot-1"], hosts={}) == ["robot-1"]
        cs.commons.auth.denied(now=True)  # the coordinator's next look at the folder
        async with open_session(config("robot-1")) as new:  # robot 1 with its new files
            new_bus = new.open_bus(1)
            await wait_matching(new, keys.robot_key(swarm, Family.STATUS, 1))
            # frames made with the old keys, on robot 1's keys ahead of its new frames (one
            # session: in order), then robot 2 (not rotated), before and after
            for message in (StatusUpdate(0.5, RobotMode.ACTIVE, 0), PositionUpdate(0.5, 0, 0)):
                key = keys.key_for(message, swarm, 1)
                frame = encode(message, 1, 99, time.time_ns())
                new.put_raw(key, frame, attachment=old.commons.auth.seal(1, key, frame, None))
            await report(new_bus, 0.8)
            await report(other_bus, 0.7)
            await got[0].wait(3, timeout=10)
            await got[1].wait(3, timeout=10)
    assert sorted((e.sender, e.message.battery) for e in got[0].items) == [(1, 0.8), (1, 0.9),
                                                                            (2, 0.7)]
    assert sorted((e.sender, e.message.x) for e in got[1].items) == [(1, 0.8), (1, 0.9),
                                                                      (2, 0.7)]
    assert dict(coordinator.stats.rejected) == {"auth_bad_tag": 2}
