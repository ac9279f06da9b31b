"""Secure gateway mode with real processes over TLS: a partial is checked end to end like
any frame. A gateway's valid tag on another site's partial, and a partial whose tag does
not hold, are counted by the coordinator and dropped, the mission ending as a clean one;
a gateway's key in two hands is quarantined, its site missing from then on."""

from __future__ import annotations

import asyncio
import json
import time

import numpy as np
import pytest

from coordinator import Gateway
from coordinator.partials import partial_message, site_sums
from protocol import Encoding, PartialDensity, encode, gateway_id, keys
from qswarm_net.swarm import Mission, gateway_configs, mission_link
from qswarm_net.transport import open_session

from testkit import put_matched

pytestmark = pytest.mark.asyncio

ROBOT = ("--link", "ideal", "--strategy", "cptp", "--seed", "3")
ROUNDS = 8
MISSION = (*ROBOT, "--gateways", "2", "--iterations", str(ROUNDS), "--tolerance", "0")
FORGED_ROUNDS = 3


def _partial(mission: Mission, k: int, site: int) -> PartialDensity:
    """A partial of round k for `site`, of robot 1 at the arena's centre."""
    encoding = Encoding.from_label(mission.encoding)
    psi = np.full((1, encoding.dim), encoding.dim ** -0.5, dtype=complex)
    centre = [[mission.arena[0] / 2, mission.arena[1] / 2]]
    sums = site_sums(encoding, psi, centre, [0.1], arena=mission.arena,
                     target=mission.target_xy, sighting=0.95)
    return partial_message(k, site, encoding, np.array([1], dtype=np.uint32), sums,
                           (0, 0.0, 0))


async def test_another_sites_partial_and_a_bad_tag_are_counted_and_dropped(
        secure_process_swarm):
    procs = await secure_process_swarm(robots=4, gateways=2)
    swarm = procs.swarm
    await procs.start_router()
    coordinator = await procs.start_coordinator(*MISSION, robots=4)
    others = await procs.start_gateway(1, *MISSION)
    mission = Mission.checked(robots=4, link="ideal", strategy="cptp", seed=3, gateways=2,
                              iterations=ROUNDS, tolerance=0.0, swarm=swarm)
    # site 0's gateway here, on gateway-0's own session and keys: beside each of its first
    # partials, one for site 1 (validly tagged: gateway-0's key) and one with a bad tag
    async with open_session(procs.session_config("gateway-0")) as session:
        link = mission_link(mission)
        bus = session.open_bus(gateway_id(0), link=link, role=None, announce=False)
        gateway = Gateway(bus, gateway_configs(mission, link, link)[0])
        serving = asyncio.create_task(gateway.run())
        await gateway.listening.wait()
        auth = session.commons.auth
        key = keys.robot_key(swarm, "quantum", gateway_id(0))
        sent: list[int] = []

        def forge(k: int) -> None:
            if len(sent) >= FORGED_ROUNDS:
                return
            sent.append(k)
            bus.send(_partial(mission, k, 1))  # site 0's gateway speaking for site 1
            frame = encode(_partial(mission, k + 1, 0), gateway_id(0), 0, time.time_ns())
            attachment = bytearray(auth.seal(gateway_id(0), key, frame, None))
            attachment[-1] ^= 0x01
            session.put_raw(key, frame, attachment=bytes(attachment))

        gateway.on_partial = forge
        session.declare_queryable(keys.gateway_key(swarm, 0),
                                  lambda: json.dumps(gateway.status()).encode())
        agents = await procs.start_agents("1-4", *ROBOT)
        assert await procs.wait_exit(coordinator) == 0
        assert await procs.wait_exit(agents) == 0
        assert await procs.wait_exit(others) == 0
        gateway.stop()
        await serving
    result = procs.result(coordinator)
    assert sent == list(range(FORGED_ROUNDS))
    assert len(result["rounds"]) == ROUNDS + 1
    assert all(r["partials"] == 2 and r["reports"] == 4 for r in result["rounds"])
    refused = result["rejected_input"]["coordinator"]
    assert refused["partial_site"] == FORGED_ROUNDS
    assert result["messages"]["rejected_by_cause"] == {"auth_bad_tag": FORGED_ROUNDS}
    assert procs.result(others)["rejected"] == {}


def _second_holder(folder, swarm: str) -> None:
    """Gateway 0's stolen credentials and keys in a second hand: a partial of the genuine
    gateway's, captured, sent again with its counter over another payload, validly tagged
    with the gateway's own MAC key (what a thief holding `gateway-0.tags` can make)."""
    import hashlib
    import hmac
    import threading

    import zenoh

    key = keys.robot_key(swarm, "quantum", gateway_id(0))
    session = zenoh.open(folder.session_config("gateway-0").to_zenoh())
    try:
        captured: list[tuple[bytes, bytes]] = []
        got = threading.Event()

        def capture(sample) -> None:
            if sample.attachment is not None and not got.is_set():
                captured.append((sample.payload.to_bytes(), sample.attachment.to_bytes()))
                got.set()

        tap = session.declare_subscriber(key, capture)
        assert got.wait(30), "no partial of gateway 0 seen"
        tap.undeclare()
        payload, attachment = captured[0]
        other = bytearray(payload)
        other[-1] ^= 0x01  # another frame (its last byte: the gammas' count)
        mac = bytes.fromhex(json.loads((folder.path / "gateway-0.tags").read_text())["mac"])
        head = attachment[:7]  # the scheme and the genuine counter
        tag = hmac.new(mac, key.encode() + b"\0" + head + bytes(other), hashlib.sha256)
        put_matched(session, key, bytes(other), attachment=head + tag.digest()[:16])
    finally:
        session.close()


async def test_a_gateway_key_in_two_hands_is_quarantined_and_its_site_goes_missing(
        secure_process_swarm):
    procs = await secure_process_swarm(robots=4, gateways=2)
    mission = (*ROBOT, "--gateways", "2", "--iterations", "12", "--tolerance", "0",
               "--coordinator", "stall_s=0.5")  # a round without site 0 closes after 0.5 s
    await procs.start_router()
    coordinator = await procs.start_coordinator(*mission, robots=4)
    gateways = [await procs.start_gateway(site, *mission) for site in (0, 1)]
    agents = await procs.start_agents("1-4", *ROBOT)
    await procs.wait_round(2)
    await asyncio.to_thread(_second_holder, procs.folder, procs.swarm)
    assert await procs.wait_exit(coordinator) == 0
    assert await procs.wait_exit(agents) == 0
    assert all([await procs.wait_exit(g) == 0 for g in gateways])
    result = procs.result(coordinator)
    assert result["membership"]["equivocations"] == 1
    assert result["messages"]["rejected_by_cause"]["auth_equivocation"] >= 1
    rounds = result["rounds"]
    assert all(r["partials"] == 2 and r["reports"] == 4 for r in rounds[:3])
    after = [r for r in rounds if r["partials"] == 1]  # site 0's partials refused from then on
    assert after and after[-1] is rounds[-1]
    assert all(r["reports"] == 2 and r["missing"] == 2 for r in after)
    assert result["rejected_input"]["coordinator"]["quarantined"] >= len(after) - 1
