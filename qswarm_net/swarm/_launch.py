"""The processes runner: a router, a coordinator and K agents processes on this machine
(and the channel service on every link but ideal), supervised. Each child is handed the mission
itself, as the JSON file `mission.json` in the log folder, never re-spelled as flags."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import os
import signal
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from qswarm_net.errors import ConfigError, ExitCode
from qswarm_net.swarm._host import host_report
from qswarm_net.swarm._ids import format_ids, split_ids
from qswarm_net.swarm._launch_gateways import (
    gateway_restarts_key,
    restart_gateways,
    start_gateway,
)
from qswarm_net.swarm._merge import merge_results
from qswarm_net.swarm._mission import Mission
from qswarm_net.swarm._supervisor import Child, Supervisor, tail

READY_TIMEOUT_S = 20.0
AGENTS_GRACE_S = 10.0


@dataclass(frozen=True, slots=True)
class LaunchConfig:
    """`mission` over `processes` agents processes; the router listens on `router`
    (a tcp/host:port endpoint); logs, the mission file and per-process JSON go to
    `log_dir`. A link given as a file must be an absolute path (the children's)."""

    mission: Mission
    processes: int
    router: str
    log_dir: Path
    record: str | None = None
    record_overwrite: bool = False
    quiet: bool = True
    upstream: tuple[str, ...] = ()
    zenoh_config: str | None = None
    secure: str | None = None
    """A secure folder (`qswarm secure init`): every child joins as its own node of it."""

    def __post_init__(self) -> None:
        split_ids(self.mission.robots, self.processes)  # raises ConfigError("processes")

    @property
    def mission_file(self) -> Path:
        """Where the children read the mission (written at the launch's start)."""
        return self.log_dir / "mission.json"


def _endpoint_address(endpoint: str) -> tuple[str, int]:
    host, _, port = endpoint.partition("/")[2].rpartition(":")
    return host.strip("[]"), int(port)


async def _wait_listening(endpoint: str, child: Child, timeout: float) -> None:
    """Until `endpoint` accepts TCP connections; ConfigError/JoinError if the child ends."""
    from qswarm_net.swarm._errors import JoinError

    host, port = _endpoint_address(endpoint)
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while True:
        if child.exit_code is not None:
            lines = "\n  ".join(tail(child.log))
            raise JoinError(f"the router exited with code {child.exit_code} before it "
                            f"listened on {endpoint}:\n  {lines}")
        try:
            with socket.create_connection((host, port), timeout=0.2):
                return
        except OSError:
            pass
        if loop.time() > deadline:
            raise JoinError(f"the router did not listen on {endpoint} within {timeout:g} s")
        await asyncio.sleep(0.02)


def describe_exit(child: Child) -> str:
    """'agents-2 (pid 123) exited with code -9 (SIGKILL)'."""
    code = child.exit_code
    how = ""
    if code is not None and code < 0:
        try:
            how = f" ({signal.Signals(-code).name})"
        except ValueError:
            pass
    return f"{child.name} (pid {child.pid}) exited with code {code}{how}"


class _Launch:
    """The children of one launch and how to (re)start the router and the coordinator."""

    def __init__(self, cfg: LaunchConfig, supervisor: Supervisor) -> None:
        self.cfg = cfg
        self.supervisor = supervisor
        self.common = [] if cfg.zenoh_config is None else ["-c", cfg.zenoh_config]
        self.connect = ["-e", cfg.router, *self.common]
        if cfg.secure is not None:  # the nodes' own configs name the router
            self.common = ["--secure", cfg.secure]
            self.connect = self.common
        self.router: Child | None = None
        self.channel: Child | None = None
        self.coordinator: Child | None = None
        self.agents: list[Child] = []
        self.gateways: dict[int, Child] = {}
        self.restarts = {"router": 0, "coordinator": 0}

    def _name(self, role: str) -> str:
        n = self.restarts[role]
        return role if n == 0 else f"{role}-{n + 1}"

    async def start_router(self) -> None:
        cfg = self.cfg
        upstream = [flag for endpoint in cfg.upstream for flag in ("-e", endpoint)]
        self.router = await self.supervisor.start(
            "router", self._name("router"),
            ["router", *([] if cfg.secure else ["-l", cfg.router]), *upstream,
             "--swarm", cfg.mission.swarm, *self.common])
        await _wait_listening(cfg.router, self.router, READY_TIMEOUT_S)

    async def start_channel(self) -> None:
        """The swarm's channel service, when its link has one channel to share."""
        cfg = self.cfg
        if not shares_channel(cfg.mission.link):
            return
        out = cfg.log_dir / "channel.json"
        out.unlink(missing_ok=True)
        from qswarm_net.swarm._assembly import mission_link
        from qswarm_net.swarm._channel import scaled_lag

        args = ["channel", *self.connect, "--file", str(cfg.mission_file), "--json", str(out),
                "--channel-lag", repr(scaled_lag(mission_link(cfg.mission).time_scale))]
        self.channel = await self.supervisor.start("channel", "channel", args, json=out)

    async def start_coordinator(self) -> None:
        cfg = self.cfg
        name = self._name("coordinator")
        out = cfg.log_dir / f"{name}.json"
        out.unlink(missing_ok=True)  # a result of an earlier launch in the same --logs folder
        args = ["coordinator", *self.connect, "--file", str(cfg.mission_file),
                "--quiet", "--json", str(out)]
        if cfg.record:
            record = cfg.record if self.restarts["coordinator"] == 0 else _numbered(
                cfg.record, self.restarts["coordinator"] + 1)
            args += ["--record", record, *(["--force"] if cfg.record_overwrite else [])]
        self.coordinator = await self.supervisor.start("coordinator", name, args, json=out)

    async def start_gateways(self) -> None:
        """Gateway mode: one `qswarm gateway` process a site (`_launch_gateways`)."""
        for site in range(self.cfg.mission.gateways):
            self.gateways[site] = await start_gateway(self, site)

    async def start_agents(self) -> None:
        cfg = self.cfg
        for k, ids in enumerate(split_ids(cfg.mission.robots, cfg.processes), start=1):
            out = cfg.log_dir / f"agents-{k}.json"
            out.unlink(missing_ok=True)
            self.agents.append(await self.supervisor.start(
                "agents", f"agents-{k}",
                ["agents", *self.connect, "--ids", format_ids(ids),
                 "--file", str(cfg.mission_file), "--json", str(out)],
                robots=ids, json=out))

    def write_listing(self) -> None:
        from qswarm_net.files import write_json_atomic

        write_json_atomic(self.cfg.log_dir / "processes.json",
                          [c.entry() for c in self.supervisor.children], field="logs")

    def may_restart(self, child: Child) -> bool:
        """A router or coordinator that crashed (a signal, or an unexpected error), while
        restarts are left: CONFIG and UNREACHABLE are refusals that a restart would only repeat."""
        crashed = child.exit_code is not None and (child.exit_code < 0
                                                   or child.exit_code == ExitCode.FAILURE)
        restarts = self.restarts.get(gateway_restarts_key(self, child) or child.role, 0)
        return crashed and not child.expected_end and restarts < MAX_RESTARTS

    async def supervise(self, stop: asyncio.Event, say: Callable[[str], None]) -> bool:
        """Until the coordinator ends for good or `stop` is set; True if interrupted.

        A router that crashes is started again on its endpoint (the nodes reconnect on their
        own); a coordinator that crashes is started again and resumes the mission from the
        swarm (docs/distributed.md).
        """
        stopper = asyncio.ensure_future(stop.wait())
        try:
            while True:
                assert self.router is not None and self.coordinator is not None
                waits = [stopper, self.coordinator.waiter, self.router.waiter,
                         None if self.channel is None else self.channel.waiter,
                         *(g.waiter for g in self.gateways.values() if g.exit_code is None)]
                await asyncio.wait([w for w in waits if w is not None],
                                   return_when=asyncio.FIRST_COMPLETED)
                if stop.is_set():
                    return True
                if self.channel is not None and self.channel.exit_code is not None:
                    # every frame goes through it: without it the swarm cannot go on
                    say("the channel service ended: stopping the swarm")
                    return True
                if self.router.exit_code is not None and self.may_restart(self.router):
                    self.restarts["router"] += 1
                    say(f"restarting the router on {self.cfg.router}")
                    await self.start_router()
                    self.write_listing()
                    continue
                if await restart_gateways(self, say):
                    continue
                if self.coordinator.exit_code is None:
                    if self.router.exit_code is not None:  # a router that will not restart
                        return False
                    continue
                if self.may_restart(self.coordinator):
                    self.restarts["coordinator"] += 1
                    say("restarting the coordinator: it resumes the mission from the swarm")
                    await self.start_coordinator()
                    self.write_listing()
                    continue
                return False
        finally:
            stopper.cancel()


MAX_RESTARTS = 3


def _numbered(path: str, n: int) -> str:
    """'run.mcap' -> 'run-2.mcap'."""
    p = Path(path)
    return str(p.with_name(f"{p.stem}-{n}{p.suffix}"))


async def launch(
    cfg: LaunchConfig,
    *,
    stop: asyncio.Event,
    say: Callable[[str], None] = print,
) -> tuple[dict | None, int]:
    """Run the swarm's processes to the mission's end (or `stop`); (merged JSON, exit code)."""
    started = time.time()
    cfg.log_dir.mkdir(parents=True, exist_ok=True)
    if shares_channel(cfg.mission.link):  # one radio channel for every process
        cfg = dataclasses.replace(cfg, mission=cfg.mission.replace(channel="shared"))
    cfg.mission.write(cfg.mission_file)

    def on_exit(child: Child) -> None:
        if child.expected_end or child.exit_code == ExitCode.OK:
            return
        lines = tail(child.log)
        say(describe_exit(child) + "; last lines of its log:\n  " + "\n  ".join(lines))

    supervisor = Supervisor(cfg.log_dir, on_exit=on_exit)
    run = _Launch(cfg, supervisor)
    interrupted = False
    try:
        await run.start_router()
        await run.start_channel()
        await run.start_coordinator()
        await run.start_gateways()
        await run.start_agents()
        run.write_listing()
        say(f"swarm {cfg.mission.swarm}: router on {cfg.router}, a coordinator and "
            f"{cfg.processes} agents processes"
            f"{f', {cfg.mission.gateways} gateways' if cfg.mission.gateways else ''}"
            f"; logs in {cfg.log_dir}")
        interrupted = await run.supervise(stop, say)
        coordinator, agents = run.coordinator, run.agents
        assert coordinator is not None
        if interrupted:  # the coordinator reports first, then the agents stop
            await supervisor.stop([coordinator], sig=signal.SIGINT, grace_s=AGENTS_GRACE_S)
            await supervisor.stop(agents, grace_s=AGENTS_GRACE_S)
        else:
            alive = [a for a in agents if a.exit_code is None]
            if coordinator.exit_code == ExitCode.OK and alive:
                waits = [a.waiter for a in alive if a.waiter is not None]
                await asyncio.wait(waits, timeout=AGENTS_GRACE_S)
    finally:
        await supervisor.aclose()
    coordinator = run.coordinator
    channel_died = run.channel is not None and run.channel.exit_code is not None and not (
        run.channel.expected_end)
    code = (ExitCode.FAILURE if channel_died and not stop.is_set()
            else _exit_code(coordinator, interrupted))
    processes = [c.entry() for c in supervisor.children]
    merged = None
    if coordinator is not None and coordinator.json is not None and coordinator.json.is_file():
        coordinator_data = json.loads(coordinator.json.read_text())
        agents_data = [json.loads(a.json.read_text()) for a in run.agents
                       if a.json is not None and a.json.is_file()]
        merged = merge_results(coordinator_data, agents_data, processes)
        merged["logs"] = str(cfg.log_dir)
        merged["channel"] = channel = channel_summary(run.channel)
        if channel is not None:  # the medium is the service's: its collisions are the swarm's
            link_stats = merged["link_stats"]
            link_stats["collisions"] += channel.get("collisions") or 0
            link_stats["busy_s"] += channel.get("busy_s") or 0.0
            host = merged.get("host") or {}
            if host:  # frames that reached the service late were decided late
                merged["host"] = host_report(
                    late_frames=host["late_frames"] + int(channel.get("late") or 0),
                    behind_s=host["behind_s"], wait_modelled_s=host["wait_modelled_s"],
                    modelled_s=float(merged["time"]["modelled_s"]))
        start_unix = coordinator_data.get("time", {}).get("mission_start_unix")
        if start_unix is not None and coordinator_data.get("resumed_at") is None:
            merged["time"]["setup_s"] = start_unix - started
    return merged, code


def shares_channel(link: str) -> bool:
    """Whether launch runs a channel service for a swarm on `link`: on every link but the
    ideal one. Frames that contend (ALOHA, CSMA/CA, 802.15.4 CSMA-CA, BLE's connection
    events) need one medium, and every link's delays need one modelled clock, which the
    service keeps for every process (docs/links.md, "One clock across processes")."""
    from qswarm_net.links import profile

    return not profile(link).is_ideal


def channel_summary(channel: Child | None) -> dict | None:
    """What the channel service carried (its --json without provenance), None if none ran
    or it wrote nothing."""
    if channel is None or channel.json is None or not channel.json.is_file():
        return None
    data = json.loads(channel.json.read_text())
    stats = data.get("link_stats", {})
    return {"link": data.get("link"), "lag_s": data.get("lag_s"),
            "frames": data.get("frames"), "late": data.get("late"),
            "malformed": data.get("malformed"), "refused": data.get("refused"),
            "senders": data.get("senders"), "collisions": stats.get("collisions"),
            "busy_s": stats.get("busy_s"), "drops": stats.get("drops"),
            "ticks": data.get("ticks"), "clock_stalls": data.get("clock_stalls")}


def _exit_code(coordinator: Child | None, interrupted: bool) -> ExitCode:
    if interrupted:
        return ExitCode.INTERRUPTED
    if coordinator is None or coordinator.exit_code is None:
        return ExitCode.UNREACHABLE
    if coordinator.exit_code in (ExitCode.OK, ExitCode.CONFIG, ExitCode.UNREACHABLE,
                                 ExitCode.INTERRUPTED):
        return ExitCode(coordinator.exit_code)
    return ExitCode.FAILURE


def default_log_dir() -> Path:
    """A fresh folder for one launch's logs under the system's temp folder."""
    import tempfile

    return Path(tempfile.mkdtemp(prefix=f"qswarm-launch-{os.getpid()}-"))


def check_processes(robots: int, processes: int) -> None:
    if not isinstance(processes, int) or processes < 1:
        raise ConfigError("processes", f"{processes!r} is not a whole number >= 1")
    split_ids(robots, processes)
