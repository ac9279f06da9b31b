"""The backhaul of gateway mode (the mission's `[backhaul]` table) and the size of a swarm
with gateways: what the assembly makes of them, without a swarm."""

from __future__ import annotations

import argparse

import pytest

from coordinator import gateway_timing, relay_leg, round_deadline, target_state
from protocol import Encoding
from qswarm_net.errors import ConfigError
from qswarm_net.links import profile
from qswarm_net.swarm import (
    Mission,
    backhaul_link,
    coordinator_config,
    gateway_configs,
    mission_link,
    read_mission_file,
    same_radio,
)


def test_the_backhaul_is_ethernet_unless_the_table_names_a_link():
    mission = Mission.checked(robots=8, gateways=2, link="lora-sf7", time_scale=50.0)
    behind = backhaul_link(mission)
    assert behind.name == "ethernet" and behind.time_scale == 50.0  # one modelled clock
    assert behind.seed != mission_link(mission).seed  # draws of its own
    assert not same_radio(mission_link(mission), behind)
    assert backhaul_link(mission.replace(backhaul={"link": "wifi"})).name == "wifi"
    # the robots' own profile: the gateways relay over the robots' radio itself
    radio = mission.replace(backhaul={"link": "lora-sf7"})
    assert same_radio(mission_link(radio), backhaul_link(radio))


@pytest.mark.parametrize(("table", "field"), [
    ({"lnk": "wifi"}, "backhaul.lnk"),
    ({"link": 3}, "backhaul.link"),
    ({"link": ""}, "backhaul.link"),
])
def test_a_bad_backhaul_table_names_its_key(table, field):
    with pytest.raises(ConfigError) as err:
        Mission.checked(gateways=2, backhaul=table)
    assert err.value.field == field


def test_a_backhaul_profile_that_does_not_load_names_the_key():
    mission = Mission.checked(gateways=2, backhaul={"link": "carrier-pigeon"})
    with pytest.raises(ConfigError) as err:
        backhaul_link(mission)
    assert err.value.field == "backhaul.link"


def test_the_backhaul_is_a_table_of_the_file_and_a_flag(tmp_path):
    from qswarm_net.cli import run_cmd
    from qswarm_net.cli._flags import mission_from_args

    path = tmp_path / "m.toml"
    path.write_text('link = "zigbee"\ngateways = 2\n[backhaul]\nlink = "wifi"\n')
    parser = argparse.ArgumentParser()
    run_cmd.add_arguments(parser)
    assert mission_from_args(parser.parse_args(["--file", str(path)])).backhaul_profile == "wifi"
    flagged = parser.parse_args(["--file", str(path), "--backhaul", "link=ideal"])
    assert mission_from_args(flagged).backhaul_profile == "ideal"
    assert read_mission_file(path)["backhaul"] == {"link": "wifi"}
    assert Mission.checked().as_dict()["backhaul"] == {"link": "ethernet"}


def test_a_gateway_sends_before_the_coordinators_deadline_leaving_the_partials_leg():
    mission = Mission.checked(robots=8, gateways=2, link="lora-sf7", time_scale=1000.0)
    link, behind = mission_link(mission), backhaul_link(mission)
    psi = target_state(mission.encoding, mission.target_xy, mission.arena)
    timing = gateway_timing(link, behind, 8, 2, encoding=Encoding.from_label(mission.encoding),
                            target_psi=psi)
    slack = coordinator_config(mission).slack_s
    waits = [c.wait_s for c in gateway_configs(mission, link, behind)]
    assert waits == pytest.approx([link.modelled_to_real(timing.collect) + slack] * 2)
    assert 0.0 < timing.relay < timing.deadline and timing.collect < timing.deadline
    # a partial over the robots' LoRa radio: nine fragments at a 1 % duty cycle
    radio = gateway_timing(link, link, 8, 2, encoding=Encoding.from_label(mission.encoding),
                           target_psi=psi)
    assert radio.relay > 5 * timing.deadline
    # on the ideal radio nothing is lost: a site waits for all its reports (the stall)
    ideal = Mission.checked(robots=8, gateways=2)
    assert {c.wait_s for c in gateway_configs(ideal, mission_link(ideal),
                                              backhaul_link(ideal))} == {
        coordinator_config(ideal).stall_s}


def test_the_relay_leg_over_the_radio_is_the_deadline_it_was():
    lora = profile("lora-sf9")
    without = round_deadline(lora, 10, report_bytes=60, update_bytes=200, updates=2)
    with_relay = round_deadline(lora, 10, report_bytes=60, update_bytes=200, updates=2,
                                relays=2, relay_bytes=2200)
    assert with_relay == pytest.approx(without + relay_leg(lora, 2, 2200))
    assert round_deadline(lora, 10, report_bytes=60, update_bytes=200, updates=2, relays=2,
                          relay_bytes=2200, relay_profile=lora) == with_relay


def test_a_swarm_with_gateways_may_have_more_than_65535_robots():
    assert Mission.checked(robots=100_000, gateways=8).robots == 100_000
    for fields in ({"robots": 100_000}, {"robots": 100_000, "broadcast": False}):
        with pytest.raises(ConfigError) as err:
            Mission.checked(**fields)
        assert err.value.field == "robots" and "gateways" in err.value.reason


def test_a_large_swarms_tables_are_sized_from_the_swarm():
    from qswarm_net.swarm import sized_session, swarm_sources
    from qswarm_net.transport import SessionConfig

    big = Mission.checked(robots=100_000, gateways=8)
    assert coordinator_config(big).max_members == 200_000
    assert coordinator_config(Mission.checked(robots=10)).max_members == 65_535
    assert coordinator_config(big.replace(coordinator={"max_members": 7})).max_members == 7
    session = sized_session(SessionConfig(swarm="s"), big)
    assert session.max_sources == swarm_sources(big) > 2 * big.robots
    roomy = SessionConfig(swarm="s", max_sources=10**6)
    assert sized_session(roomy, big) is roomy


def test_a_receiver_keeps_loss_state_for_every_robot_of_a_large_site():
    from protocol import keys
    from qswarm_net.links import LinkStats, RxShaper

    zigbee = profile("zigbee")
    rx = RxShaper(zigbee, node_id=1, stats=LinkStats())  # the default limit
    for source in range(20_000):  # more robots than the former 16 384-source limit
        rx.receive(keys.robot_key("s", "quantum", source), b"x", None, lambda frame: None)
    assert len(rx._peers) == 20_000
    rx.close()
