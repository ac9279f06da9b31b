"""SwarmHandle settings, its timeout error and the plugin's marker, without any network."""

from __future__ import annotations

import pytest

from qswarm_net.errors import ConfigError, InvalidStateError, QswarmError
from qswarm_net.links import profile
from qswarm_net.testing import DEFAULT_ITERATIONS, SwarmHandle, SwarmTimeoutError
from qswarm_net.testing.pytest_plugin import marker_scale


def test_defaults_leave_the_end_of_the_mission_to_the_test():
    handle = SwarmHandle()
    assert handle.mission.tolerance == 0.0  # D_k < 0 never holds: no stop on convergence
    assert handle.mission.iterations == DEFAULT_ITERATIONS >= 100_000
    assert handle.mission.swarm == handle.name
    assert SwarmHandle().name != handle.name


def test_swarm_config_fields_pass_through_and_unknown_options_name_the_allowed_ones():
    handle = SwarmHandle(3, topology="clients", broadcast=False, neighbours=2)
    assert (handle.topology, handle.mission.broadcast, handle.mission.neighbours) == (
        "clients", False, 2)
    with pytest.raises(ConfigError) as info:
        SwarmHandle(3, robot_count=4)
    assert info.value.field == "robot_count"
    assert "topology" in info.value.reason and "broadcast" in info.value.reason


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"strategy": "greedy"}, "strategy"),
        ({"encoding": "cube"}, "encoding"),
        ({"timeout_scale": 0.0}, "timeout_scale"),
        ({"timeout_scale": float("inf")}, "timeout_scale"),
        ({"close_timeout": -1.0}, "close_timeout"),
        ({"endpoint": "127.0.0.1:7447"}, "listen"),
    ],
)
def test_bad_settings_fail_at_construction_naming_the_field(options, field):
    with pytest.raises(ConfigError) as info:
        SwarmHandle(2, **options)
    assert info.value.field == field


def test_a_handle_that_is_not_started_says_so_and_closes_as_a_no_op():
    handle = SwarmHandle(2)
    with pytest.raises(InvalidStateError, match="async with"):
        handle.coordinator  # noqa: B018
    with pytest.raises(InvalidStateError):
        handle.inject(b"x", "quantum/1")


@pytest.mark.asyncio
async def test_aclose_before_start_is_a_no_op_and_a_closed_handle_does_not_start():
    handle = SwarmHandle(2)
    await handle.aclose()
    with pytest.raises(InvalidStateError, match="closed"):
        await handle.start()


def test_wall_timeout_multiplies_by_the_timeout_scale():
    assert SwarmHandle(2, timeout_scale=2.5).wall_timeout(4.0) == pytest.approx(10.0)
    with pytest.raises(ConfigError):
        SwarmHandle(2).wall_timeout(0.0)


def test_the_timeout_error_is_a_timeout_error_that_reports_the_last_distances():
    err = SwarmTimeoutError(swarm="s1", waited_for="D < 0.001", timeout_s=2.0,
                            distances=[(7, 0.25), (8, 0.125)], rounds=9, mission_ended=False)
    assert isinstance(err, TimeoutError) and isinstance(err, QswarmError)
    text = str(err)
    assert "D < 0.001" in text and "2 s" in text and "9 rounds" in text
    assert "D_7=0.25, D_8=0.125" in text
    ended = SwarmTimeoutError(swarm="s1", waited_for="3 more rounds", timeout_s=2.0,
                              distances=[], rounds=0, mission_ended=True)
    assert "mission ended after 0 rounds" in str(ended) and "no round finished" in str(ended)


@pytest.mark.parametrize(
    ("mark", "expected"),
    [
        (None, (1.0, False)),
        (pytest.mark.qswarm_timeout_scale, (1.0, True)),
        (pytest.mark.qswarm_timeout_scale(3), (3.0, True)),
        (pytest.mark.qswarm_timeout_scale(factor=0.5, link=False), (0.5, False)),
    ],
)
def test_the_marker_gives_a_factor_and_whether_timeouts_are_modelled(mark, expected):
    assert marker_scale(None if mark is None else mark.mark) == expected


@pytest.mark.parametrize(
    "mark",
    [
        pytest.mark.qswarm_timeout_scale(0),
        pytest.mark.qswarm_timeout_scale("link"),
        pytest.mark.qswarm_timeout_scale(1, 2),
        pytest.mark.qswarm_timeout_scale(link="yes"),
        pytest.mark.qswarm_timeout_scale(scale=2),
    ],
)
def test_bad_marker_arguments_are_a_usage_error(mark):
    with pytest.raises(pytest.UsageError, match="qswarm_timeout_scale"):
        marker_scale(mark.mark)


def test_modelled_timeouts_divide_by_the_link_time_scale_before_start_too():
    own = profile("zigbee").time_scale  # the profile's own, unless one is given
    assert SwarmHandle(2, link="zigbee", modelled_timeouts=True).wall_timeout(6.0) == 6.0 / own
    handle = SwarmHandle(2, link="zigbee", time_scale=4.0, timeout_scale=2.0,
                         modelled_timeouts=True)
    assert handle.wall_timeout(6.0) == pytest.approx(6.0 * 2.0 / 4.0)
