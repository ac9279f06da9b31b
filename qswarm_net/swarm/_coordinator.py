"""The global node alone in its process: what `qswarm coordinator` runs.

It announces the mission (`qswarm/<s>/coordinator/mission`), waits for the mission's
gateways (gateway mode: `qswarm gateway`, one process a site) and the robots within the join
timeout, and runs the mission. A coordinator that starts while robots are in the
middle of a mission (its predecessor died) learns the round and the membership from the
swarm itself: the liveliness tokens give the members, the robot hosts' queryables give the
round and the reports of it, and the mission goes on from there.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np

from protocol import keys
from qswarm_net.errors import ConfigError
from qswarm_net.swarm._announcement import declare_announcement
from qswarm_net.swarm._assembly import (
    COORDINATOR_ID,
    backhaul_link,
    coordinator_config,
    mission_link,
    run_description,
    same_radio,
    sized_session,
)
from qswarm_net.swarm._errors import JoinError
from qswarm_net.swarm._gateway import wait_for_gateways
from qswarm_net.swarm._join import join_channel, join_session
from qswarm_net.swarm._mission import Mission
from qswarm_net.swarm._round_trip import RoundTrips
from qswarm_net.swarm._stats import process_stats
from qswarm_net.transport import SessionConfig, alive_robots, coordinator_alive

COMPLETE_REPEATS = 3
"""More copies of MissionComplete on a lossy link: an agents process waits for its robots,
and one that lost every copy would wait until its own join timeout (robots on a link losing
half its frames: 1 in 16 miss all four)."""


@dataclass(frozen=True, slots=True)
class ResumePoint:
    """Where a mission under way stands, as the swarm tells it."""

    round: int
    reports: list[tuple]  # (robot id, amplitudes, x, y, proximity) of that round


async def learn_resume_point(session: Any, *, timeout: float = 1.0) -> ResumePoint | None:
    """The round the swarm's robots are in, from every robot host; None before any report.

    The round is the newest one any robot reported; the reports of that round come along.
    In a secure swarm a reply is tagged with one robot's key (`host/robot-<id>`) and may
    speak for that robot alone: a reply naming any other robot (a holder of robot 3's key
    answering for robot 5) is dropped whole and counted `sender_mismatch` in the
    session's `rejected` counters.
    """
    replies = await session.get_signed(keys.host_pattern(session.swarm), timeout=timeout)
    robots: list[dict] = []
    for signer, payload in replies:
        try:
            data = msgpack.unpackb(payload)
            told = [r for r in data["robots"] if isinstance(r, dict)]
        except Exception:  # a bad reply is ignored, like a malformed frame
            continue
        if signer is not None and any(r.get("id") != signer for r in told):
            session.commons.rejected["sender_mismatch"] += 1
            continue
        robots.extend(told)
    rounds = [int(r.get("round", -1)) for r in robots]
    if not rounds or max(rounds) < 0:
        return None
    k = max(rounds)
    reports = []
    for r in robots:
        if int(r.get("round", -1)) != k:
            continue
        try:
            amps = np.asarray(r["re"], dtype=np.float64) + 1j * np.asarray(r["im"],
                                                                            dtype=np.float64)
            reports.append((int(r["id"]), amps, float(r["x"]), float(r["y"]),
                            float(r["proximity"])))
        except (KeyError, TypeError, ValueError):
            continue
    return ResumePoint(k, reports)


async def _wait_no_coordinator(session: Any, timeout: float,
                               say: Callable[[str], None] | None) -> None:
    """Return once no other coordinator is alive in the swarm: a predecessor that died
    out of reach keeps its token until its link lease expires. ConfigError if one is still
    alive after `timeout` (two coordinators of one swarm are a configuration error)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    told = False
    while await coordinator_alive(session):
        if loop.time() > deadline:
            raise ConfigError("swarm", f"a coordinator is already alive in swarm "
                                       f"{session.swarm!r} (still after {timeout:g} s)")
        if say is not None and not told:
            say("another coordinator is alive in the swarm; waiting for it to go")
            told = True
        await asyncio.sleep(0.2)


@dataclass(slots=True)
class CoordinatorRun:
    """The outcome of `run_coordinator`: the run's JSON dict, and whether it resumed."""

    result: dict
    resumed_at: int | None
    interrupted: bool = False


async def run_coordinator(
    mission: Mission,
    *,
    session: SessionConfig | None = None,
    stop: asyncio.Event | None = None,
    on_round: Callable[[dict], None] | None = None,
    on_start: Callable[[str], None] | None = None,
    say: Callable[[str], None] | None = None,
    record: str | None = None,
    record_overwrite: bool = False,
) -> CoordinatorRun:
    """Announce `mission`, wait for its robots (JoinError after its join timeout), run it
    and return its result; `session` is the Zenoh configuration (default: a client of the
    default endpoint). `on_start` gets one line when the mission starts or resumes, `say`
    notes on the way. `stop` set ends it early (the result covers the
    rounds so far). `record` names an MCAP file for the swarm's traffic as this process
    hears it. Raises ConfigError if another coordinator is alive in the swarm."""
    from coordinator import Coordinator
    from qswarm_net.swarm._result import (
        SCHEMA_VERSION,
        build_result,
        membership,
        rejected_input,
    )

    session_config = sized_session(session or SessionConfig(swarm=mission.swarm), mission)
    started = time.perf_counter()
    async with contextlib.AsyncExitStack() as stack:
        session = await stack.enter_async_context(join_session(session_config))
        await _wait_no_coordinator(session, mission.join_timeout, say)
        link = mission_link(mission)
        if record is not None:
            from qswarm_net import __version__
            from qswarm_net.recording import start_recorder

            endpoints = (session.config.listen_endpoints()
                         or session.config.connect_endpoints())
            described = run_description(mission, link, topology="processes",
                                        endpoints=endpoints)
            recorder = await start_recorder(
                session, record, overwrite=record_overwrite,
                metadata={"role": "coordinator", **described.as_metadata(version=__version__)})
            stack.push_async_callback(recorder.aclose)
        if mission.channel == "shared":
            await join_channel(session, link, client="coordinator",
                               timeout=mission.join_timeout)
        bus = session.open_bus(COORDINATOR_ID, link=link, role="coordinator")
        buses = [bus]
        backhaul = None
        behind = backhaul_link(mission)
        if mission.gateways and not same_radio(link, behind):  # partials: over the backhaul
            from qswarm_net.links import Medium

            backhaul = session.open_bus(
                COORDINATOR_ID, link=behind, role=None, announce=False,
                medium=None if behind.is_ideal else Medium(behind, seed=behind.seed))
            buses.append(backhaul)
        # watch the liveliness before the announcement lets a robot join: tokens declared
        # after the watch come as they are declared, not in its history query's one reply
        bus.members()
        declare_announcement(bus, mission, link)
        if mission.gateways:  # gateway mode: every site's gateway listens before a start
            await wait_for_gateways(session, mission.gateways, timeout=mission.join_timeout,
                                    say=say)
        resume = await learn_resume_point(session)
        if resume is not None:  # wait until the watch has caught up with the snapshot
            alive = await alive_robots(session)
            try:
                await bus.wait_members(len(alive), timeout=2.0)
            except TimeoutError:
                pass
        members = bus.members()
        if on_start is not None:
            on_start(f"resuming at round {resume.round} with {len(members)} robots"
                     if resume is not None else f"waiting for {mission.robots} robots")
        expected = mission.robots
        if resume is None:
            try:
                await bus.wait_members(mission.robots, timeout=mission.join_timeout,
                                       stall=True)
            except TimeoutError:
                have = len(bus.members())
                raise JoinError(f"{have} of {mission.robots} robots joined; none came in "
                                f"the last {mission.join_timeout:g} s") from None
        else:
            expected = max(len(members), 1)
        mission_start_unix = time.time()
        setup_s = time.perf_counter() - started
        channel = session.commons.channel
        lockstep = channel is not None and channel.lockstep  # hops take no modelled time
        coordinator = Coordinator(bus, coordinator_config(
            mission, expected_robots=expected, complete_repeats=COMPLETE_REPEATS,
            host_slack=not lockstep, shared_channel=mission.channel == "shared"),
            backhaul=backhaul)
        if resume is not None:
            coordinator.resume(resume.round, resume.reports)
        trips = RoundTrips()
        coordinator.on_report = trips.on_report

        def each_round(record: dict) -> None:
            trips.on_round(record)
            if on_round is not None:
                on_round(record)

        coordinator.on_round = each_round
        task = asyncio.ensure_future(coordinator.run())
        waits = [task]
        stopper = None
        if stop is not None:
            stopper = asyncio.ensure_future(stop.wait())
            waits.append(stopper)
        try:
            await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
        finally:
            if stopper is not None:
                stopper.cancel()
        interrupted = not task.done()
        if interrupted:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
            outcome = coordinator.result_so_far()
        else:
            outcome = task.result()
        stats = process_stats(buses, [session])
        stats["rejected_input"] = rejected_input(stats["rejected"], coordinator.counters, [])
        stats["membership"] = membership(coordinator.counters)
        endpoints = session.config.listen_endpoints() or session.config.connect_endpoints()
        description = run_description(mission, link, topology="processes", endpoints=endpoints)
        result = build_result(description, outcome, stats, wall_s=time.perf_counter() - started,
                              time_scale=link.time_scale)
        data = result.as_dict()
        data["schema"] = SCHEMA_VERSION
        data["role"] = "coordinator"
        data["resumed_at"] = None if resume is None else resume.round
        data["latency_histograms"] = stats["latency_histograms"]
        data["round_trip_ms"] = trips.as_dict()
        data["time"]["mission_start_unix"] = mission_start_unix
        data["time"]["setup_s"] = setup_s
        for each in buses:
            await each.aclose()
        return CoordinatorRun(data, None if resume is None else resume.round, interrupted)
