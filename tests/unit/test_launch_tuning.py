"""The launcher's traffic tuning, checked against the link models' own figures."""

from __future__ import annotations

import math

import pytest

from protocol import Encoding, PositionUpdate, RobotMode, StateReport, StatusUpdate, encode
from qswarm_net.links import profile
from qswarm_net.swarm._tuning import (
    PERIODIC_FRAME_BYTES,
    PERIODIC_HOST_RATE,
    REPORT_FRAME_BYTES,
    answer_window,
    periodic_period,
)


def test_the_frame_sizes_are_those_of_real_frames():
    status = encode(StatusUpdate(battery=0.5, mode=RobotMode.ACTIVE, error_code=0), 1000,
                    10**6, 1_765_000_000_000_000_000)
    position = encode(PositionUpdate(x=1.25, y=3.5, heading=0.75), 1000, 10**6,
                      1_765_000_000_000_000_000)
    # round 100 000 of a swarm of 1 000 robots (docs/protocol.md's typical values)
    report = encode(StateReport(10**5, Encoding.PLANE_S, [0.5, 0.5, 0.5, 0.5, 0, 0, 0, 0],
                                1.0, 2.0, 0.5), 1000, 10**6, 1_765_000_000_000_000_000)
    assert PERIODIC_FRAME_BYTES[StatusUpdate] == len(status)
    assert PERIODIC_FRAME_BYTES[PositionUpdate] == len(position)
    assert len(report) == REPORT_FRAME_BYTES


@pytest.mark.parametrize("name", ["ideal", "wifi", "zigbee", "ble", "lora-sf7", "lora-sf12"])
def test_a_periodic_kind_uses_at_most_five_percent_of_the_radio_and_the_channel(name):
    # ... and, from all robots together, at most the host's share of frames per second
    link = profile(name)
    for robots in (1, 10, 100, 1000):
        period = periodic_period(link, 1.0, StatusUpdate, robots=robots)
        assert period >= 1.0
        assert robots / period <= PERIODIC_HOST_RATE * (1 + 1e-12)  # the host's share
        if link.is_ideal:
            assert period == max(1.0, robots / PERIODIC_HOST_RATE)
            continue
        size = PERIODIC_FRAME_BYTES[StatusUpdate]
        assert (1.0 / period) <= 0.05 * link.max_rate(size) * (1 + 1e-12)
        channel = link.medium_capacity(size)
        if math.isfinite(channel):
            assert (robots / period) <= 0.05 * channel * (1 + 1e-12)
    assert periodic_period(link, 0.0, StatusUpdate, robots=10) == 0.0  # off stays off


def test_answer_windows_follow_the_medium_access():
    lora = profile("lora-sf7")
    # pure ALOHA: 4 airtimes per robot and channel, so the offered load per channel is 1/4
    window = answer_window(lora, robots=30)
    offered = 30 * lora.airtime(REPORT_FRAME_BYTES) / (window * lora.medium.channels)
    assert offered == pytest.approx(0.25)
    zigbee = profile("zigbee")
    assert answer_window(zigbee, robots=100) == pytest.approx(
        100 / zigbee.medium_capacity(REPORT_FRAME_BYTES)
    )
    assert answer_window(profile("ideal"), robots=100) == 0.0
    assert answer_window(profile("ble"), robots=100) == 0.0
