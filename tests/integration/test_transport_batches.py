"""Sending and hearing many keys at once: one subscription on several exact keys, a batch
of frames put back to back, and a client's publishers for the keys of every round."""

from __future__ import annotations

import pytest

from protocol import Encoding, Family, PositionUpdate, StateReport, keys
from qswarm_net.errors import TransportError
from qswarm_net.links import profile
from qswarm_net.quantum import state_from_position
from qswarm_net.transport import SessionConfig, open_session, put_frames
from qswarm_net.transport import _session as session_module
from qswarm_net.transport._session import KeyPut

from testkit import Collector, free_port, wait_matching

pytestmark = pytest.mark.asyncio


def _pair(swarm: str) -> tuple[SessionConfig, SessionConfig]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    return (SessionConfig(swarm=swarm, listen=(endpoint,)),
            SessionConfig(swarm=swarm, mode="client", connect=(endpoint,)))


def _position_key(swarm: str, robot: int) -> str:
    return keys.robot_key(swarm, Family.LOCALIZATION, robot)


async def test_one_subscription_hears_each_of_its_keys_until_it_closes():
    swarm = "subscribekeys"
    async with open_session(_pair(swarm)[0]) as session:
        senders = {i: session.open_bus(i) for i in (3, 4, 5)}
        listener = session.open_bus(9)
        heard = Collector(keep=lambda env, key: (env.sender, key))
        sub = listener.subscribe_keys([_position_key(swarm, 3), _position_key(swarm, 4),
                                       _position_key(swarm, 3)], heard)
        for i in (5, 3, 4):
            senders[i].send(PositionUpdate(float(i), 0.0, 0.0))
        assert await heard.wait(2) == [(3, _position_key(swarm, 3)),
                                       (4, _position_key(swarm, 4))]
        assert listener.stats.delivered["localization"] == 2
        sub.close()
        senders[3].send(PositionUpdate(3.0, 1.0, 0.0))
        senders[4].send(PositionUpdate(4.0, 1.0, 0.0))
        assert len(heard.items) == 2  # delivered from the put: nothing came after close
        assert not session._groups
        with pytest.raises(TransportError):
            listener.subscribe_keys([], heard)


async def test_frames_put_together_reach_this_session_and_another_in_order():
    swarm = "putframes"
    here_config, there_config = _pair(swarm)
    async with open_session(here_config) as here, open_session(there_config) as there:
        senders = {i: here.open_bus(i) for i in (1, 2)}
        near = Collector(keep=lambda env, key: (env.sender, env.message.x))
        far = Collector(keep=lambda env, key: (env.sender, env.message.x))
        here.open_bus(7).subscribe_keys([_position_key(swarm, i) for i in (1, 2)], near)
        there.open_bus(8).subscribe_keys([_position_key(swarm, i) for i in (1, 2)], far)
        for i in (1, 2):
            await wait_matching(here, _position_key(swarm, i))
        frames = [senders[i].outgoing(PositionUpdate(x, 0.0, 0.0))
                  for i, x in ((1, 1.0), (2, 2.0), (1, 3.0))]
        put_frames(frames)
        expected = [(1, 1.0), (2, 2.0), (1, 3.0)]
        assert await near.wait(3) == expected
        assert await far.wait(3) == expected
        assert senders[1].stats.sent["localization"] == 2
        radio = here.open_bus(3, link=profile("zigbee"))
        with pytest.raises(TransportError):  # a shaped link sends through its radio
            radio.outgoing(PositionUpdate(0.0, 0.0, 0.0))


async def test_a_client_declares_a_publisher_for_the_keys_of_every_round(monkeypatch):
    monkeypatch.setattr(session_module, "PUBLISHER_LIMIT", 1)  # the other families: KeyPut
    swarm = "clientpublishers"
    listen_config, client_config = _pair(swarm)
    async with open_session(listen_config) as peer, open_session(client_config) as client:
        psi = state_from_position(0.5, 0.5, 0.0)
        for session in (peer, client):
            for robot in (1, 2, 3):
                bus = session.open_bus(robot)
                bus.send(StateReport(0, Encoding.PLANE_S, psi, 1.0, 1.0, 0.0))
                bus.send(PositionUpdate(1.0, 1.0, 0.0))

        def key_puts(session, family):
            senders = [pub for key, pub in session._publishers.items()
                       if keys.parse_key(key).family == family]
            return sum(isinstance(getattr(pub, "_inner", pub), KeyPut) for pub in senders)

        # reports: a publisher each in the client, the peer's one declared publisher only
        assert key_puts(client, "quantum") == 0
        assert key_puts(peer, "quantum") == 2
        # positions are not sent every round: past the limit, both put on the key
        assert key_puts(client, "localization") == 3
        assert key_puts(peer, "localization") == 3
