"""Round bookkeeping: the deadline formula and the table of reports."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coordinator import ReportTable, round_deadline
from qswarm_net.errors import ConfigError
from qswarm_net.links import profile


def semtech_toa(pl: int, sf: int, bw: float = 125e3, cr: int = 1, preamble: int = 8) -> float:
    """LoRa time on air from the links spec (explicit header, CRC on), written out here."""
    t_sym = 2**sf / bw
    de = 1 if t_sym > 0.016 else 0
    n_payload = 8 + max(math.ceil((8 * pl - 4 * sf + 28 + 16) / (4 * (sf - 2 * de))) * (cr + 4), 0)
    return (preamble + 4.25) * t_sym + n_payload * t_sym


def test_semtech_formula_matches_the_spec_check_values():
    assert semtech_toa(10, 7) == pytest.approx(0.041216)
    assert semtech_toa(20, 12) == pytest.approx(1.318912)


def test_ideal_link_needs_no_time():
    assert round_deadline(profile("ideal"), 100, report_bytes=103, update_bytes=649) == 0.0


def test_a_lora_round_of_100_robots_takes_minutes_not_milliseconds():
    lora = profile("lora")  # SF7, 3 channels, 1 % duty cycle, LoRaWAN 13 B overhead
    report = 40  # bytes; fits the SF7 MTU, so one frame per report
    toa = semtech_toa(report + 13, 7)
    t = round_deadline(lora, 100, report_bytes=report, update_bytes=60)
    # the channels carry at most 3 frames at a time: 100 reports need >= 100 ToA / 3 ...
    assert t >= 100 * toa / 3
    # ... and no robot may report again before its duty cycle allows: ToA / 1 %
    assert round_deadline(lora, 1, report_bytes=report, update_bytes=60) >= toa / 0.01
    assert t > 10.0


def test_the_deadline_grows_with_the_swarm_and_with_per_robot_updates():
    for name in ("wifi", "zigbee", "ble", "lora"):
        link = profile(name)
        small = round_deadline(link, 10, report_bytes=103, update_bytes=108)
        large = round_deadline(link, 100, report_bytes=103, update_bytes=649)
        assert 0 < small < large, name
        per_robot = round_deadline(link, 100, report_bytes=103, update_bytes=54, updates=102)
        assert per_robot > round_deadline(link, 100, report_bytes=103, update_bytes=54, updates=3)


def test_gateway_mode_adds_the_partials_leg_and_its_tail_to_the_deadline():
    import math
    from statistics import NormalDist

    wifi = profile("wifi")
    n, report, update, sites, partial = 20, 103, 200, 4, 700
    flat = round_deadline(wifi, n, report_bytes=report, update_bytes=update, margin=1.0)
    lat = wifi.latency
    p99 = lat.median_s * math.exp(lat.sigma * NormalDist().inv_cdf(0.99))
    relay = (max(sites / wifi.medium_capacity(partial), 1.0 / wifi.max_rate(partial))
             + wifi.expected_delay(partial))
    assert round_deadline(wifi, n, report_bytes=report, update_bytes=update, margin=1.0,
                          relays=sites, relay_bytes=partial) == \
        pytest.approx(flat + relay + p99)
    ble = profile("ble")  # a partial of hundreds of bytes is many BLE fragments
    assert round_deadline(ble, 4, report_bytes=report, update_bytes=update, relays=2,
                          relay_bytes=partial) > 2 * round_deadline(
        ble, 4, report_bytes=report, update_bytes=update)


def test_the_deadline_is_the_margin_times_downlink_plus_uplink_plus_the_tail_on_wifi():
    import math
    from statistics import NormalDist

    wifi = profile("wifi")
    n, report, update = 20, 103, 200
    uplink = n / wifi.medium_capacity(report)
    downlink = wifi.expected_delay(update)
    # links.md: Wi-Fi latency beyond airtime is log-normal; its p99 from median and sigma.
    lat = wifi.latency
    p99 = lat.median_s * math.exp(lat.sigma * NormalDist().inv_cdf(0.99))
    assert p99 > 50 * lat.median_s  # the long tail the deadline must allow for
    assert round_deadline(wifi, n, report_bytes=report, update_bytes=update, margin=1.0) == \
        pytest.approx(uplink + downlink + 2 * p99)
    assert round_deadline(wifi, n, report_bytes=report, update_bytes=update, margin=3.0) == \
        pytest.approx(3 * (uplink + downlink) + 2 * p99)


@pytest.mark.parametrize(("field", "kwargs"), [
    ("robots", {"robots": -1}),
    ("report_bytes", {"report_bytes": 1.5}),
    ("updates", {"updates": 0}),
    ("margin", {"margin": 0.5}),
])
def test_bad_arguments_name_their_field(field, kwargs):
    args = {"robots": 3, "report_bytes": 10, "update_bytes": 10} | kwargs
    robots = args.pop("robots")
    with pytest.raises(ConfigError) as err:
        round_deadline(profile("wifi"), robots, **args)
    assert err.value.field == field


def test_table_counts_who_is_still_awaited():
    t = ReportTable(4, capacity=2)
    for rid in (5, 9, 12):  # a third robot grows the table
        t.join(rid)
    assert t.capacity >= 3
    np.testing.assert_array_equal(t.members(), [5, 9, 12])
    t.start_round(0)
    assert t.waiting == 3
    psi = np.array([1, 0, 0, 0], dtype=complex)
    assert t.store(t.slot_of(9), 0, psi, 1.0, 2.0, 0.5)
    assert not t.store(t.slot_of(9), 0, psi, 1.0, 2.0, 0.5)  # a duplicate
    assert t.waiting == 2
    t.leave(12)
    assert t.waiting == 1 and t.missing() == 1
    t.join(12)  # back before the deadline: awaited again
    assert t.waiting == 2 and t.missing() == 2
    np.testing.assert_array_equal(t.fresh(), [False, True, False])
    np.testing.assert_array_equal(t.xy[t.slot_of(9)], [1.0, 2.0])


def test_a_late_joiner_is_not_awaited_until_it_is_addressed():
    t = ReportTable(4)
    t.join(1)
    t.start_round(0)
    t.join(2)
    assert t.waiting == 1
    addressed = t.member[: t.size].copy()
    t.start_round(1, addressed)
    assert t.waiting == 2


def test_due_counts_the_awaited_members_that_reported_their_last_round():
    t = ReportTable(4)
    psi = np.array([1, 0, 0, 0], dtype=complex)
    for rid in (1, 2, 3):
        t.join(rid)
    t.start_round(0)
    assert t.due == t.waiting == 3  # nobody has missed a round yet
    t.store(t.slot_of(1), 0, psi, 0.0, 0.0, 0.0)
    t.store(t.slot_of(2), 0, psi, 0.0, 0.0, 0.0)
    assert t.due == t.waiting == 1
    t.start_round(1)  # robot 3 missed round 0: awaited, but not due
    assert t.waiting == 3 and t.due == 2
    t.store(t.slot_of(3), 1, psi, 0.0, 0.0, 0.0)  # late, not due: due unchanged
    assert t.waiting == 2 and t.due == 2
    t.leave(1)  # a due member's token goes: no longer due
    assert t.waiting == 1 and t.due == 1
    t.join(1)  # back within the round
    assert t.waiting == 2 and t.due == 2
    t.store(t.slot_of(1), 1, psi, 0.0, 0.0, 0.0)
    t.start_round(2)  # robot 3 reported again (round 1): due again; robot 2 missed round 1
    assert t.waiting == 3 and t.due == 2
    assert not t.missed[t.slot_of(3)] and t.missed[t.slot_of(2)]


def test_a_member_that_was_not_expected_keeps_its_missed_mark():
    t = ReportTable(4)
    psi = np.array([1, 0, 0, 0], dtype=complex)
    t.join(1)
    t.join(2)
    t.start_round(0)
    t.store(t.slot_of(1), 0, psi, 0.0, 0.0, 0.0)
    t.start_round(1, np.array([True, False]))  # robot 2 missed round 0, is not addressed
    assert t.waiting == 1 and t.due == 1
    t.store(t.slot_of(1), 1, psi, 0.0, 0.0, 0.0)
    t.start_round(2)  # not expected in round 1: still marked from round 0
    assert t.waiting == 2 and t.due == 1
