"""The `qswarm` pytest plugin, run by pytest itself (pytester) in small throwaway projects."""

from __future__ import annotations

import sys

import pytest

pytest_plugins = ["pytester"]
pytestmark = pytest.mark.timeout(120)

# Inner runs skip hypothesis's plugin, which would re-import hypothesis every time.
QUIET = ("-p", "no:cacheprovider", "-p", "no:hypothesispytest")

INI = """
[pytest]
asyncio_default_fixture_loop_scope = function
{extra}
"""

# One test that uses a swarm and one that runs after it and checks that it was closed.
SWARM_TESTS = """
import pytest

SEEN = []

{marker}
async def test_factory_gives_a_running_swarm(swarm_factory):
    swarm = await swarm_factory(robots=2, link="ideal", seed=1)
    SEEN.append(swarm)
    records = await swarm.run_rounds(2, timeout=20.0)
    assert records[1].round == records[0].round + 1
    assert sorted(swarm.coordinator.members()) == [1, 2]


def test_the_swarm_was_closed_after_the_test():
    assert len(SEEN) == 1 and SEEN[0].sessions
    assert all(session.closed for session in SEEN[0].sessions)
"""


@pytest.mark.parametrize(("mode", "marker"), [("auto", ""), ("strict", "@pytest.mark.asyncio")])
def test_swarm_factory_works_in_auto_and_strict_mode(pytester, mode, marker):
    pytester.makeini(INI.format(extra=f"asyncio_mode = {mode}"))
    pytester.makepyfile(test_swarm=SWARM_TESTS.format(marker=marker))
    result = pytester.runpytest_inprocess(*QUIET)
    result.assert_outcomes(passed=2)


TIMEOUT_TESTS = """
import pytest


@pytest.mark.asyncio
async def test_option_alone(swarm_factory):
    swarm = await swarm_factory(robots=1, link="zigbee", time_scale=4.0)
    assert swarm.wall_timeout(8.0) == pytest.approx(8.0 * 3.0)


@pytest.mark.asyncio
@pytest.mark.qswarm_timeout_scale
async def test_modelled_timeouts(swarm_factory):
    swarm = await swarm_factory(robots=1, link="zigbee", time_scale=4.0)
    assert swarm.wall_timeout(8.0) == pytest.approx(8.0 * 3.0 / 4.0)


@pytest.mark.asyncio
@pytest.mark.qswarm_timeout_scale(2.0, link=False)
async def test_factor_only(swarm_factory):
    swarm = await swarm_factory(robots=1, link="zigbee", time_scale=4.0)
    assert swarm.wall_timeout(8.0) == pytest.approx(8.0 * 3.0 * 2.0)
"""


def test_timeout_scale_option_and_marker(pytester):
    pytester.makeini(INI.format(extra="asyncio_mode = strict"))
    pytester.makepyfile(test_timeouts=TIMEOUT_TESTS)
    result = pytester.runpytest_inprocess(*QUIET, "--strict-markers", "--qswarm-timeout-scale=3")
    result.assert_outcomes(passed=3)


def test_a_bad_timeout_scale_is_a_usage_error(pytester):
    pytester.makeini(INI.format(extra="qswarm_timeout_scale = fast"))
    pytester.makepyfile(test_nothing="def test_nothing():\n    pass\n")
    result = pytester.runpytest_inprocess(*QUIET)
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*qswarm_timeout_scale: 'fast' is not a number > 0*"])


LOOP_TESTS = """
import asyncio
import selectors

import pytest


@pytest.mark.asyncio
async def test_on_the_{loop}_loop(swarm_factory):
    selector = asyncio.get_running_loop()._selector
    assert isinstance(selector, selectors.SelectSelector) is {precise}
    swarm = await swarm_factory(robots=1, link="ideal")  # the fixture shares the loop
    await swarm.run_rounds(1, timeout=20.0)
"""


@pytest.mark.parametrize(("loop", "precise"), [("precise", True), ("default", False)])
def test_event_loop_option(pytester, loop, precise):
    pytester.makeini(INI.format(extra=f"qswarm_event_loop = {loop}"))
    pytester.makepyfile(test_loop=LOOP_TESTS.format(loop=loop, precise=precise))
    result = pytester.runpytest_inprocess(*QUIET)
    result.assert_outcomes(passed=1)


FRESH_TEST = """
import pytest


@pytest.mark.asyncio
async def test_plain(swarm_factory, zenoh_endpoint):
    assert zenoh_endpoint.startswith("tcp/127.0.0.1:")
    swarm = await swarm_factory(robots=2, link="ideal")
    await swarm.run_rounds(1, timeout=20.0)
"""


def test_a_fresh_folder_without_any_configuration(pytester):
    """What a user gets from `pip install qswarm-net[testing]` and a bare `pytest`."""
    pytester.makepyfile(test_fresh=FRESH_TEST)
    result = pytester.run(sys.executable, "-m", "pytest", "-p", "no:cacheprovider", timeout=90)
    result.assert_outcomes(passed=1)


FAILING_TEST = """
import pytest


@pytest.mark.asyncio
async def test_that_fails(swarm_factory):
    swarm = await swarm_factory(robots=2, link="ideal", seed=1)
    await swarm.run_rounds(2, timeout=20.0)
    assert False, "the robots did something wrong"


@pytest.mark.asyncio
async def test_that_passes(swarm_factory):
    swarm = await swarm_factory(robots=2, link="ideal", seed=1)
    await swarm.run_rounds(1, timeout=20.0)
    PASSED.append(swarm.record)

PASSED = []


def test_a_passing_tests_recording_is_gone():
    import os
    assert PASSED and not os.path.exists(PASSED[0])
"""


def test_a_failed_test_keeps_its_swarms_recording_and_names_it(pytester):
    from mcap.reader import make_reader

    pytester.makeini(INI.format(extra="asyncio_mode = strict"))
    pytester.makepyfile(test_fails=FAILING_TEST)
    result = pytester.runpytest_inprocess(*QUIET)
    result.assert_outcomes(passed=2, failed=1)
    text = result.stdout.str()
    line = next(x for x in text.splitlines() if x.strip().endswith("swarm-1.mcap"))
    path = line.strip()
    with open(path, "rb") as f:  # a whole recording of the failed test's swarm
        kinds = {channel.metadata.get("kind") for _, channel, _ in
                 make_reader(f).iter_messages()}
    assert len(kinds) > 1
