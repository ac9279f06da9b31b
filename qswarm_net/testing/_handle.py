"""`SwarmHandle`: a coordinator and N agents for one test, on a private loopback endpoint."""

from __future__ import annotations

import asyncio
import contextlib
import os
from collections.abc import AsyncIterator, Callable
from contextlib import AsyncExitStack
from types import TracebackType
from typing import TYPE_CHECKING, Any, Self

from protocol import keys
from qswarm_net.checks import check_number
from qswarm_net.errors import ConfigError, InvalidStateError, TransportError
from qswarm_net.swarm import TOPOLOGIES, Mission, open_swarm
from qswarm_net.testing._errors import SwarmTimeoutError
from qswarm_net.testing._naming import free_endpoint, swarm_key, unique_swarm_name
from qswarm_net.testing._robots import robot_choices
from qswarm_net.transport import SessionConfig

if TYPE_CHECKING:
    from coordinator import Coordinator, RoundHistory
    from coordinator.rounds import RoundRecord
    from protocol import Envelope
    from qswarm_net.links import LinkProfile
    from qswarm_net.swarm import Swarm
    from qswarm_net.transport import Bus, SwarmSession
    from robot_agent import RobotAgent

OBSERVER_ID = 2**32 - 1
"""The node id of a test's own observer bus (no robot has it)."""

DEFAULT_ITERATIONS = 1_000_000
"""Rounds a handle's coordinator may run: in practice unlimited; the test decides when to stop."""

SHOWN_DISTANCES = 8
"""Rounds whose distances a SwarmTimeoutError reports."""

_OPEN_TRIES = 3
_MANAGED = frozenset({"robots", "link", "strategy", "seed", "encoding", "time_scale", "iterations",
                      "tolerance", "swarm"})


class SwarmHandle:
    """`async with SwarmHandle(5, link="zigbee", seed=1) as swarm:` — a swarm for a test.

    Starts, through `open_swarm` (the code behind `qswarm run`), a coordinator and `robots`
    agents on one private loopback endpoint (its own free port, its own unique swarm
    name, multicast scouting off), and on exit closes every session and task it opened,
    also while the mission is still running. The coordinator's tolerance defaults to 0 and
    its iteration limit to `DEFAULT_ITERATIONS`, so the mission runs until the test stops
    it; pass `tolerance`/`iterations` to let it end by itself.

    `options` are further `Mission` fields (`broadcast`, `target`, `arena`, `neighbours`,
    `initial_states`, `strategy_params`, `agent`, ...) and the runner's `topology` and `host`
    (False: one `RobotAgent` per robot, not the robots host; `open_swarm`).
    `robot` ({ids: a `qswarm_net.robots.Robot` subclass or a SPEC}, ids an int, a list or
    "1-3,7") puts the user's robots in the swarm. `swarm` and
    `endpoint` override the generated name and endpoint (a given endpoint is not retried).
    `session_options` are further `SessionConfig` fields of the swarm's session (e.g.
    `max_sources`, `stamp_ahead_s`). `record` names an MCAP file for the swarm's traffic
    (the plugin's `swarm_factory` keeps one for a test that fails).

    Timeouts: every `timeout` of the waits below is multiplied by `timeout_scale`, and with
    `modelled_timeouts` also divided by the link's `time_scale` (the timeout is then in
    modelled seconds); `wall_timeout(t)` gives the result. `start_timeout` and
    `close_timeout` (wall seconds) are multiplied by `timeout_scale` only.
    Raises ConfigError for a bad setting (at construction).
    """

    def __init__(
        self,
        robots: int = 5,
        *,
        link: str = "ideal",
        strategy: str = "cptp",
        seed: int = 0,
        encoding: str = "plane+s",
        time_scale: float | None = None,
        iterations: int = DEFAULT_ITERATIONS,
        tolerance: float = 0.0,
        swarm: str | None = None,
        endpoint: str | None = None,
        timeout_scale: float = 1.0,
        modelled_timeouts: bool = False,
        start_timeout: float = 30.0,
        close_timeout: float = 10.0,
        session_options: dict[str, Any] | None = None,
        record: str | os.PathLike | None = None,
        **options: Any,
    ) -> None:
        allowed = sorted({*Mission.__struct_fields__, "topology", "host"} - _MANAGED)
        for name in options:
            if name not in allowed:
                raise ConfigError(
                    name, f"is not a SwarmHandle option; allowed: {', '.join(allowed)}"
                )
        self.timeout_scale = check_number("timeout_scale", timeout_scale, lo=0.0, lo_open=True)
        self.modelled_timeouts = bool(modelled_timeouts)
        self.start_timeout = check_number("start_timeout", start_timeout, lo=0.0, lo_open=True)
        self.close_timeout = check_number("close_timeout", close_timeout, lo=0.0, lo_open=True)
        self.name = unique_swarm_name() if swarm is None else swarm
        if endpoint is not None:
            SessionConfig(listen=(endpoint,))  # raises ConfigError for a malformed endpoint
        self._endpoint = endpoint
        self._session_options = dict(session_options or {})
        SessionConfig(**self._session_options)  # raises ConfigError for a bad option
        self.robot_classes, entries = _robot_option(options.pop("robot", None))
        if entries:
            options["robot"] = entries
        self.host = bool(options.pop("host", True))
        self.topology = options.pop("topology", TOPOLOGIES[0])
        if self.topology not in TOPOLOGIES:
            raise ConfigError("topology", f"{self.topology!r}; allowed: {', '.join(TOPOLOGIES)}")
        self.mission = Mission.checked(
            robots=robots, link=link, strategy=strategy, seed=seed, encoding=encoding,
            time_scale=time_scale, iterations=iterations, tolerance=tolerance, swarm=self.name,
            **options,
        )
        self.endpoint: str | None = None
        self.record = None if record is None else str(record)
        self.sessions: list[SwarmSession] = []
        self._observer_bus: Bus | None = None
        self._senders: dict[int, Bus] = {}
        self._swarm: Swarm | None = None
        self._stack: AsyncExitStack | None = None
        self._state = "new"

    # -- lifecycle ------------------------------------------------------------------------

    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.aclose()

    async def start(self) -> Self:
        """Open the session, start the coordinator and the agents (what `async with` does).

        Raises InvalidStateError if started before, TransportError if no session could
        be opened (after retrying on new ports), SwarmTimeoutError after `start_timeout`.
        """
        if self._state != "new":
            raise InvalidStateError(f"a SwarmHandle starts once; this one is {self._state}")
        self._state = "starting"
        tries = 1 if self._endpoint is not None else _OPEN_TRIES
        wait = self.start_timeout * self.timeout_scale
        for attempt in range(tries):
            endpoint = self._endpoint or free_endpoint()
            session = SessionConfig(swarm=self.name, listen=(endpoint,), **self._session_options)
            stack = AsyncExitStack()
            try:
                async with asyncio.timeout(wait):
                    swarm = await stack.enter_async_context(
                        open_swarm(self.mission, session=session, topology=self.topology,
                                   robot=self.robot_classes, record=self.record, host=self.host,
                                   record_overwrite=True))
            except TransportError:
                await stack.aclose()
                if attempt + 1 == tries:
                    self._state = "closed"
                    raise
                continue  # the port was taken between the check and Zenoh's bind
            except TimeoutError:
                await stack.aclose()
                self._state = "closed"
                raise self._timeout_error("the swarm to start", wait) from None
            except BaseException:
                await stack.aclose()
                self._state = "closed"
                raise
            break
        self.endpoint = endpoint
        self._stack = stack
        self._swarm = swarm
        self._note_session(swarm.hub)
        self._note_session(swarm.coordinator.bus.session)
        for agent in swarm.agents.values():
            self._note_session(agent.bus.session)
        self._state = "running"
        return self

    async def aclose(self) -> None:
        """Stop the mission, every agent and every session this handle opened. Idempotent.

        Does not wait for the mission to end. Should teardown take longer than
        `close_timeout`, the sessions are closed directly and InvalidStateError says so.
        """
        if self._state in ("new", "closed"):
            self._state = "closed"
            return
        self._state = "closed"
        stack, self._stack = self._stack, None
        wait = self.close_timeout * self.timeout_scale
        try:
            async with asyncio.timeout(wait):
                if stack is not None:
                    await stack.aclose()
        except TimeoutError:
            slow = True
        else:
            slow = False
        if slow:
            async with asyncio.timeout(wait):
                for session in self.sessions:
                    await session.aclose()
        still_open = sum(1 for s in self.sessions if not s.closed)
        if slow or still_open:
            raise InvalidStateError(
                f"swarm {self.name!r} did not close within {wait:.3g} s; "
                f"its sessions were closed directly ({still_open} still open)"
            )

    # -- what a test looks at -------------------------------------------------------------

    @property
    def swarm(self) -> Swarm:
        """The launcher's `Swarm`; raises InvalidStateError before start. After close it
        stays readable (rounds, counters, stats) but its sessions are closed."""
        if self._swarm is None:
            raise InvalidStateError(
                f"the SwarmHandle is {self._state}; use it inside `async with SwarmHandle(...)`"
            )
        return self._swarm

    @property
    def coordinator(self) -> Coordinator:
        """The running `coordinator.Coordinator`."""
        return self.swarm.coordinator

    @property
    def agents(self) -> dict[int, RobotAgent]:
        """The running agents by robot id (a live view: kill and add_agent change it)."""
        return self.swarm.agents

    @property
    def rounds(self) -> RoundHistory:
        """The records of the rounds finished so far (a live sequence, oldest first: every
        round of a mission up to 2 000 rounds, then the first and the latest 1 000;
        `rounds.finished` counts them all)."""
        return self.swarm.coordinator.rounds

    @property
    def link(self) -> LinkProfile:
        """The link profile in use (with the handle's time_scale and seed applied)."""
        return self.swarm.link

    def wall_timeout(self, timeout: float) -> float:
        """The wall-clock seconds a wait given `timeout` waits (see the class docstring)."""
        wall = check_number("timeout", timeout, lo=0.0, lo_open=True) * self.timeout_scale
        if self.modelled_timeouts:
            wall /= self._time_scale()
        return wall

    def _time_scale(self) -> float:
        if self._swarm is not None:
            return self._swarm.link.time_scale
        from qswarm_net.links import profile

        scale = self.mission.time_scale
        return scale if scale is not None else profile(self.mission.link).time_scale

    def stats(self) -> dict[str, Any]:
        """`{"messages": ..., "rejected_input": ..., "membership": ..., "latency_ms": ...}` as
        in `qswarm run --json` (docs/cli.md): sent, delivered, rejected, rejected_by_cause,
        dropped, per family; every refused input by reason (`bus`, `coordinator`, `robots`,
        `total`); the members no longer waited for (`unadmitted`); and the latency
        percentiles in ms per family — of every node this handle ran, killed ones
        included."""
        return self.swarm.messages()

    # -- waiting --------------------------------------------------------------------------

    async def run_rounds(self, k: int, *, timeout: float = 30.0) -> list[RoundRecord]:
        """Wait until `k` more rounds have finished; their records, oldest first.

        Raises SwarmTimeoutError (a TimeoutError) when they do not finish within
        `wall_timeout(timeout)` seconds or the mission ends first; re-raises the
        coordinator's error if it failed.
        """
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ConfigError("k", f"{k!r} is not a whole number >= 0")
        wall = self.wall_timeout(timeout)
        coordinator = self.coordinator
        first = coordinator.rounds.finished
        if k:
            try:
                await coordinator.wait_round(first + k - 1, wall)
            except TimeoutError:
                await self._raise_if_failed()
                what = f"{k} more rounds after round {first - 1}"
                raise self._timeout_error(what, wall) from None
        return [coordinator.rounds.record(i) for i in range(first, first + k)]

    async def wait_converged(
        self, tolerance: float, timeout: float = 30.0, *, since: int | None = None
    ) -> RoundRecord:
        """The first round, finished from now on (or from round `since`), whose trace
        distance D_k is below `tolerance`.

        Raises SwarmTimeoutError, whose message gives the last distances, when none is
        within `wall_timeout(timeout)` seconds or the mission ends first; re-raises the
        coordinator's error if it failed.
        """
        if not (isinstance(tolerance, int | float) and 0.0 < tolerance <= 1.0):
            raise ConfigError("tolerance", f"{tolerance!r} is not a number in (0, 1]")
        wall = self.wall_timeout(timeout)
        coordinator = self.coordinator
        k = coordinator.rounds.finished if since is None else since
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ConfigError("since", f"{since!r} is not a round number >= 0")
        loop = asyncio.get_running_loop()
        end = loop.time() + wall
        while True:
            try:
                record = await coordinator.wait_round(k, max(end - loop.time(), 0.0))
            except TimeoutError:
                await self._raise_if_failed()
                raise self._timeout_error(f"D < {tolerance:g}", wall) from None
            if record.trace_distance < tolerance:
                return record
            k += 1

    async def wait_until(
        self, predicate: Callable[[], bool], *, timeout: float = 10.0, what: str = "a condition",
        poll_s: float = 0.005,
    ) -> None:
        """Wait until `predicate()` is true, checking every `poll_s` seconds (for counters,
        which have no event: e.g. `lambda: swarm.stats()["messages"]["rejected"] > 0`).

        Raises SwarmTimeoutError naming `what` after `wall_timeout(timeout)` seconds.
        """
        wall = self.wall_timeout(timeout)
        loop = asyncio.get_running_loop()
        end = loop.time() + wall
        while not predicate():
            if loop.time() >= end:
                raise self._timeout_error(what, wall)
            await asyncio.sleep(poll_s)

    # -- acting on the swarm --------------------------------------------------------------

    def kill(self, robot_id: int, *, lease_s: float = 0.0) -> None:
        """Crash robot `robot_id`: its agent stops at once, with no goodbye message.

        Its liveliness token goes `lease_s` wall seconds later (0: at once, as when a
        robot's process dies; more: a robot that died out of reach, seen first as missing
        reports). Raises ConfigError if no such agent is running.
        """
        self.swarm.kill(robot_id, lease_s=lease_s)

    async def add_agent(self) -> RobotAgent:
        """Start one more agent (a late joiner when the mission is under way); the agent."""
        agent = await self.swarm.add_agent()
        self._note_session(agent.bus.session)
        return agent

    def inject(self, frame: bytes, key: str, *, attachment: bytes | None = None) -> None:
        """Put raw bytes on one of the swarm's keys, bypassing codec and link shaper on the
        way out (receivers' links still apply): for bad-input tests.

        `key` is relative ("quantum/3", "update/all") or a full key under
        "qswarm/<swarm>/". Raises ConfigError for a key outside the swarm or with wildcards.
        """
        if not isinstance(frame, bytes | bytearray | memoryview):
            raise ConfigError("frame", f"expected bytes, got {type(frame).__name__}")
        self.swarm.hub.put_raw(swarm_key(self.name, key), bytes(frame), attachment=attachment)

    @contextlib.asynccontextmanager
    async def capture(self, what: type | str) -> AsyncIterator[list[Envelope]]:
        """`async with swarm.capture(StateReport) as got:` the messages of a kind (a message
        class) or on a key (relative, "quantum/3", or under "qswarm/<swarm>/") that the
        swarm carries while the block runs, as Envelopes (`.message`, `.sender`, `.seq`),
        decoded and checked as a robot's bus checks them. The list stays readable after."""
        got: list[Envelope] = []
        bus = self._observer()
        if isinstance(what, str):
            sub = bus.subscribe(swarm_key(self.name, what), lambda env, key: got.append(env))
        else:
            sub = bus.subscribe(keys.swarm_pattern(self.name), lambda env, key: got.append(env),
                                kinds=(what,))
        try:
            yield got
        finally:
            sub.close()

    async def expect(self, kind: type, *, sender: int | None = None,
                     within: float = 10.0) -> Envelope:
        """The next message of `kind` (from `sender`, if given), as an Envelope. Raises
        SwarmTimeoutError when none comes within `wall_timeout(within)` seconds."""
        arrived: asyncio.Future[Envelope] = asyncio.get_running_loop().create_future()

        def on(env: Envelope, key: str) -> None:
            if not arrived.done() and (sender is None or env.sender == sender):
                arrived.set_result(env)

        sub = self._observer().subscribe(keys.swarm_pattern(self.name), on, kinds=(kind,))
        wall = self.wall_timeout(within)
        try:
            async with asyncio.timeout(wall):
                return await arrived
        except TimeoutError:
            who = "" if sender is None else f" from {sender}"
            raise self._timeout_error(f"a {kind.__name__}{who}", wall) from None
        finally:
            sub.close()

    def publish(self, message: Any, *, sender: int, to: int | None = None) -> None:
        """Send a typed protocol message as node `sender` (0 the coordinator), encoded for
        you and shaped by the swarm's link model like any node's: for tests of how robots
        take a message (an obstacle, a task, a forged update). `to`: one robot's update key.
        Raises ProtocolError for an invalid message."""
        bus = self._senders.get(sender)
        if bus is None:
            swarm = self.swarm
            bus = self._senders[sender] = swarm.hub.open_bus(
                sender, link=swarm.link, medium=swarm.medium, role=None)
        bus.send(message, to=to)

    # -- helpers --------------------------------------------------------------------------

    def _observer(self) -> Bus:
        """A bus of the test's own that listens (no token, no link shaping of its own)."""
        if self._observer_bus is None:
            self._observer_bus = self.swarm.hub.open_bus(OBSERVER_ID, role=None)
        return self._observer_bus

    def _note_session(self, session: SwarmSession) -> None:
        if all(s is not session for s in self.sessions):
            self.sessions.append(session)

    async def _raise_if_failed(self) -> None:
        coordinator = self._swarm.coordinator if self._swarm is not None else None
        if coordinator is not None and coordinator.done.is_set() and coordinator.result is None:
            await self._swarm.run()  # re-raises the coordinator's own error

    def _timeout_error(self, waited_for: str, wall: float) -> SwarmTimeoutError:
        swarm = self._swarm
        history = swarm.coordinator.rounds if swarm is not None and swarm.coordinator else None
        rounds = list(history[-SHOWN_DISTANCES:]) if history is not None else []
        ended = bool(swarm is not None and swarm.coordinator is not None
                     and swarm.coordinator.done.is_set())
        return SwarmTimeoutError(
            swarm=self.name,
            waited_for=waited_for,
            timeout_s=wall,
            distances=[(r.round, float(r.trace_distance)) for r in rounds],
            rounds=history.finished if history is not None else 0,
            mission_ended=ended,
        )

    def __repr__(self) -> str:
        return (f"SwarmHandle(swarm={self.name!r}, endpoint={self.endpoint!r}, "
                f"state={self._state!r})")


def _robot_option(robot: Any) -> tuple[dict[int, type], tuple[str, ...]]:
    """`robot={ids: Class or SPEC}` as ({id: Class}, mission `robot` entries)."""
    from qswarm_net.swarm import format_ids

    classes: dict[int, type] = {}
    entries: list[str] = []
    for ids, what in robot_choices(robot):
        if isinstance(what, str):
            entries.append(f"{format_ids(ids)}={what}")
        else:
            classes.update(dict.fromkeys(ids, what))
    return classes, tuple(entries)
