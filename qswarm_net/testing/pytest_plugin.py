"""The `qswarm` pytest plugin: fixtures for integration tests against a swarm.

Loaded automatically (entry point `pytest11`) wherever qswarm-net is installed, so it
imports nothing heavy until a fixture is used. docs/testing.md describes:

- fixtures `zenoh_endpoint` (a free loopback endpoint) and `swarm_factory` (an async
  factory of started `SwarmHandle`s, closed after the test; needs pytest-asyncio);
- `--qswarm-timeout-scale F` / ini `qswarm_timeout_scale`: multiplies every timeout of
  the handles `swarm_factory` makes (slow machines);
- marker `qswarm_timeout_scale(factor=1.0, *, link=True)`: in one test, timeouts given to
  the handle's waits are modelled seconds (divided by the link's time_scale) and
  multiplied by `factor`;
- `--qswarm-event-loop precise` / ini `qswarm_event_loop = precise`: async tests and
  fixtures run on `qswarm_net.transport.new_event_loop` (microsecond timers);
- marker `qswarm_clock("model")`: this async test and its fixtures run on the model clock
  (`qswarm_net.links.model_clock_loop`), where the swarms it starts in this process are
  deterministic: the same seed gives the same rounds, whatever the link or the host.
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from qswarm_net.testing import SwarmHandle

MARKER = "qswarm_timeout_scale"
CLOCK_MARKER = "qswarm_clock"
CLOCKS = ("model",)
EVENT_LOOPS = ("default", "precise")
_LOOP_PLUGIN = "qswarm-precise-event-loop"
_CLOCK_PLUGIN = "qswarm-model-clock"


# -- options ----------------------------------------------------------------------------


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("qswarm", "qswarm swarm tests")
    group.addoption(
        "--qswarm-timeout-scale", dest="qswarm_timeout_scale", default=None, metavar="F",
        help="multiply every timeout of swarm_factory's handles by F > 0 (default: ini "
             "qswarm_timeout_scale, else 1)",
    )
    group.addoption(
        "--qswarm-event-loop", dest="qswarm_event_loop", default=None, choices=EVENT_LOOPS,
        help="event loop of async tests: 'precise' = qswarm_net.transport.new_event_loop "
             "(default: ini qswarm_event_loop, else 'default')",
    )
    parser.addini("qswarm_timeout_scale", "multiply swarm_factory timeouts by this (> 0)",
                  default="1")
    parser.addini("qswarm_event_loop", "event loop of async tests: default or precise",
                  default="default")


def _timeout_scale(config: pytest.Config) -> float:
    raw = config.getoption("qswarm_timeout_scale") or config.getini("qswarm_timeout_scale")
    try:
        value = float(raw)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise pytest.UsageError(f"qswarm_timeout_scale: {raw!r} is not a number > 0")
    return value


def _event_loop(config: pytest.Config) -> str:
    value = (config.getoption("qswarm_event_loop") or config.getini("qswarm_event_loop")).strip()
    if value not in EVENT_LOOPS:
        raise pytest.UsageError(
            f"qswarm_event_loop: {value!r} is not one of {', '.join(EVENT_LOOPS)}"
        )
    return value


class _PreciseEventLoop:
    """Registered only with `qswarm_event_loop = precise` (an implementation of this
    pytest-asyncio hook that returned None would be an error)."""

    @staticmethod
    def pytest_asyncio_loop_factories(config: pytest.Config, item: pytest.Item) -> dict[str, Any]:
        from qswarm_net.transport import new_event_loop

        return {"precise": new_event_loop}


class _ModelClock:
    """The loop of a test marked `qswarm_clock("model")` (registered with pytest-asyncio
    only: its hook is pytest-asyncio's). A wrapper: a marked test gets the model clock
    whatever a suite's own implementation says; any other test what that one says, or
    asyncio's default loop when there is none (the hook must name a loop)."""

    @staticmethod
    @pytest.hookimpl(wrapper=True)
    def pytest_asyncio_loop_factories(config: pytest.Config,
                                      item: pytest.Item) -> Any:
        chosen = yield
        marker = item.get_closest_marker(CLOCK_MARKER)
        if marker is None:
            if chosen is None:
                import asyncio

                return {"default": asyncio.get_event_loop_policy().new_event_loop}
            return chosen
        clock = marker.args[0] if marker.args else marker.kwargs.get("clock", "model")
        if marker.args[1:] or set(marker.kwargs) - {"clock"} or clock not in CLOCKS:
            raise pytest.UsageError(f"{CLOCK_MARKER} takes one of {', '.join(CLOCKS)}, got "
                                    f"args={marker.args!r} kwargs={marker.kwargs!r}")
        from qswarm_net.links import model_clock_loop

        return {"model": model_clock_loop}


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers",
        f"{MARKER}(factor=1.0, *, link=True): swarm_factory timeouts of this test are "
        "modelled seconds (divided by the link's time_scale when link=True) times factor",
    )
    config.addinivalue_line(
        "markers",
        f"{CLOCK_MARKER}(clock='model'): run this async test on the model clock "
        "(deterministic swarms in one process; docs/testing.md)",
    )
    if config.pluginmanager.hasplugin("asyncio") and not config.pluginmanager.has_plugin(
            _CLOCK_PLUGIN):
        config.pluginmanager.register(_ModelClock(), _CLOCK_PLUGIN)
    _timeout_scale(config)  # a bad value fails at start, not in the first test
    if _event_loop(config) == "precise":
        if not config.pluginmanager.hasplugin("asyncio"):
            raise pytest.UsageError("qswarm_event_loop = precise needs pytest-asyncio")
        if not config.pluginmanager.has_plugin(_LOOP_PLUGIN):
            config.pluginmanager.register(_PreciseEventLoop(), _LOOP_PLUGIN)


def marker_scale(marker: pytest.Mark | None) -> tuple[float, bool]:
    """(factor, modelled) from a `qswarm_timeout_scale` marker; (1.0, False) for none.

    Raises pytest.UsageError for arguments that are not `factor > 0` and `link: bool`.
    """
    if marker is None:
        return 1.0, False
    args = dict(marker.kwargs)
    if len(marker.args) > 1 or set(args) - {"factor", "link"} or (marker.args and "factor" in args):
        raise pytest.UsageError(f"{MARKER} takes (factor=1.0, *, link=True), got "
                                f"args={marker.args!r} kwargs={marker.kwargs!r}")
    factor = marker.args[0] if marker.args else args.get("factor", 1.0)
    link = args.get("link", True)
    if isinstance(factor, bool) or not isinstance(factor, int | float) or not (
        math.isfinite(factor) and factor > 0
    ):
        raise pytest.UsageError(f"{MARKER}: factor {factor!r} is not a number > 0")
    if not isinstance(link, bool):
        raise pytest.UsageError(f"{MARKER}: link {link!r} is not True or False")
    return float(factor), link


# -- fixtures ---------------------------------------------------------------------------


@pytest.fixture
def zenoh_endpoint() -> str:
    """A free loopback TCP endpoint (a port the OS picked), e.g. `tcp/127.0.0.1:40123`."""
    from qswarm_net.testing import free_endpoint

    return free_endpoint()


SwarmFactory = Callable[..., Awaitable["SwarmHandle"]]


async def _swarm_factory(request: pytest.FixtureRequest) -> AsyncIterator[SwarmFactory]:
    """`swarm = await swarm_factory(robots=5, link="zigbee", strategy="cptp", seed=1)`: a
    started SwarmHandle (any SwarmHandle option), closed after the test, its timeouts
    scaled by --qswarm-timeout-scale and the qswarm_timeout_scale marker."""
    import tempfile
    from pathlib import Path

    from qswarm_net.testing import SwarmHandle

    scale = _timeout_scale(request.config)
    factor, modelled = marker_scale(request.node.get_closest_marker(MARKER))
    handles: list[SwarmHandle] = []
    folder = Path(tempfile.mkdtemp(prefix="qswarm-test-"))
    recordings: list[Path] = []
    request.node._qswarm_recordings = recordings  # type: ignore[attr-defined]

    async def factory(robots: int = 5, **options: Any) -> SwarmHandle:
        """A started SwarmHandle(robots, **options), closed after the test; its traffic
        recorded, the recording kept only if the test fails."""
        options.setdefault("timeout_scale", scale * factor)
        options.setdefault("modelled_timeouts", modelled)
        options.setdefault("record", folder / f"swarm-{len(handles) + 1}.mcap")
        recordings.append(Path(options["record"]))
        handle = SwarmHandle(robots, **options)
        await handle.start()
        handles.append(handle)
        return handle

    try:
        yield factory
    finally:
        errors: list[BaseException] = []
        for handle in reversed(handles):
            try:
                await handle.aclose()
            except Exception as err:  # close the others, then report the first
                errors.append(err)
        _keep_recordings_of_a_failure(request, folder)
        if errors:
            raise errors[0]


def _keep_recordings_of_a_failure(request: pytest.FixtureRequest, folder: Any) -> None:
    """Keep the test's recordings if it failed (its report names them); else remove them."""
    import shutil

    report = getattr(request.node, "_qswarm_call_report", None)
    if report is None or not report.failed:
        shutil.rmtree(folder, ignore_errors=True)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Any:
    """A failed test's report names the recordings of its swarms (kept for `qswarm info` or
    `analyze`); the fixture's teardown learns the outcome from the item."""
    report = yield
    recordings = getattr(item, "_qswarm_recordings", None)
    if report.when == "call" and recordings is not None:
        item._qswarm_call_report = report  # type: ignore[attr-defined]
        if report.failed and recordings:  # written out when the fixture closes the swarms
            names = "\n".join(str(p) for p in recordings)
            report.sections.append(("qswarm recordings", f"the swarms' traffic:\n{names}"))
    return report


try:
    import pytest_asyncio
except ImportError:  # the plugin is loaded wherever qswarm-net is; asyncio is optional

    @pytest.fixture
    def swarm_factory() -> None:
        """Needs pytest-asyncio (pip install 'qswarm-net[testing]')."""
        pytest.fail("swarm_factory needs pytest-asyncio: pip install 'qswarm-net[testing]'",
                    pytrace=False)

else:
    swarm_factory = pytest_asyncio.fixture(_swarm_factory, name="swarm_factory")


async def _process_swarm(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> AsyncIterator[Callable[..., Awaitable[Any]]]:
    """`procs = await process_swarm()`: a ProcessSwarm (router, coordinator and agents
    processes started on demand, each by its own pid), every child stopped after the test.
    Options: those of ProcessSwarm (swarm, router, config, timeout)."""
    from qswarm_net.testing._processes import ProcessSwarm

    async for factory in _process_swarms(ProcessSwarm, request, tmp_path_factory):
        yield factory


async def _secure_process_swarm(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> AsyncIterator[Callable[..., Awaitable[Any]]]:
    """`procs = await secure_process_swarm(robots=4)`: a SecureProcessSwarm (TLS, access
    control, an identity per node, certificates made in the test's temp folder), every
    child stopped after the test. Options: robots, gateways, swarm, timeout."""
    from qswarm_net.testing._secure import SecureProcessSwarm

    async for factory in _process_swarms(SecureProcessSwarm, request, tmp_path_factory):
        yield factory


async def _process_swarms(cls: Any, request: pytest.FixtureRequest,
                          tmp_path_factory: pytest.TempPathFactory
                          ) -> AsyncIterator[Callable[..., Awaitable[Any]]]:
    scale = _timeout_scale(request.config)
    made: list[Any] = []

    async def factory(**options: Any) -> Any:
        options.setdefault("timeout", 60.0 * scale)
        procs = cls(tmp_path_factory.mktemp("procs"), **options)
        made.append(procs)
        return procs

    try:
        yield factory
    finally:
        for procs in reversed(made):
            await procs.aclose()


try:
    import pytest_asyncio as _pytest_asyncio
except ImportError:

    @pytest.fixture
    def process_swarm() -> None:
        """Needs pytest-asyncio (pip install 'qswarm-net[testing]')."""
        pytest.fail("process_swarm needs pytest-asyncio: pip install 'qswarm-net[testing]'",
                    pytrace=False)

    @pytest.fixture
    def secure_process_swarm() -> None:
        """Needs pytest-asyncio (pip install 'qswarm-net[testing]')."""
        pytest.fail("secure_process_swarm needs pytest-asyncio: pip install "
                    "'qswarm-net[testing]'", pytrace=False)

else:
    process_swarm = _pytest_asyncio.fixture(_process_swarm, name="process_swarm")
    secure_process_swarm = _pytest_asyncio.fixture(_secure_process_swarm,
                                                   name="secure_process_swarm")
