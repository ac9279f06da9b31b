"""A router, a coordinator and K agents processes on this machine, supervised."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from qswarm_net.errors import ConfigError
from qswarm_net.launch import SwarmConfig
from qswarm_net.processes._errors import EXIT_CONFIG, EXIT_CONNECT, EXIT_INTERRUPTED, EXIT_OK
from qswarm_net.processes._ids import format_ids, split_ids
from qswarm_net.processes._merge import merge_results
from qswarm_net.processes._supervisor import Child, Supervisor, tail

READY_TIMEOUT_S = 20.0
AGENTS_GRACE_S = 10.0


@dataclass(frozen=True, slots=True)
class LaunchConfig:
    """`swarm` over `processes` agents processes; the router listens on `router`
    (a tcp/host:port endpoint); logs and per-process JSON go to `log_dir`."""

    swarm: SwarmConfig
    processes: int
    router: str
    log_dir: Path
    record: str | None = None
    record_overwrite: bool = False
    quiet: bool = True
    upstream: tuple[str, ...] = ()
    zenoh_config: str | None = None

    def __post_init__(self) -> None:
        split_ids(self.swarm.robots, self.processes)  # raises ConfigError("processes")


def mission_flags(cfg: SwarmConfig, *, robot_side: bool) -> list[str]:
    """The command-line flags that give a child process the settings of `cfg`."""
    flags = ["--link", cfg.link, "--strategy", cfg.strategy, "--seed", str(cfg.seed),
             "--encoding", cfg.encoding, "--swarm", cfg.swarm,
             "--join-timeout", repr(cfg.join_timeout_s)]
    if cfg.time_scale is not None:
        flags += ["--time-scale", repr(cfg.time_scale)]
    if robot_side:
        return flags
    x, y = cfg.target_xy
    flags += ["--robots", str(cfg.robots), "--iterations", str(cfg.iterations),
              "--tolerance", repr(cfg.tolerance), "--target", f"{x!r},{y!r}",
              "--broadcast" if cfg.broadcast else "--per-robot"]
    return flags


def _endpoint_address(endpoint: str) -> tuple[str, int]:
    host, _, port = endpoint.partition("/")[2].rpartition(":")
    return host.strip("[]"), int(port)


async def _wait_listening(endpoint: str, child: Child, timeout: float) -> None:
    """Until `endpoint` accepts TCP connections; ConfigError/JoinError if the child ends."""
    from qswarm_net.processes._errors import JoinError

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


async def launch(
    cfg: LaunchConfig,
    *,
    stop: asyncio.Event,
    say: Callable[[str], None] = print,
) -> tuple[dict | None, int]:
    """Run the swarm's processes to the mission's end (or `stop`); (merged JSON, exit code)."""
    started = time.time()
    cfg.log_dir.mkdir(parents=True, exist_ok=True)

    def on_exit(child: Child) -> None:
        if child.expected_end or child.exit_code == 0:
            return
        lines = tail(child.log)
        say(describe_exit(child) + "; last lines of its log:\n  " + "\n  ".join(lines))

    supervisor = Supervisor(cfg.log_dir, on_exit=on_exit)
    swarm = cfg.swarm
    interrupted = False
    coordinator: Child | None = None
    agents: list[Child] = []
    try:
        common = [] if cfg.zenoh_config is None else ["-c", cfg.zenoh_config]
        upstream = [flag for endpoint in cfg.upstream for flag in ("-e", endpoint)]
        router = await supervisor.start(
            "router", "router",
            ["router", "-l", cfg.router, *upstream, "--swarm", swarm.swarm, *common])
        await _wait_listening(cfg.router, router, READY_TIMEOUT_S)
        connect = ["-e", cfg.router, *common]
        coordinator_json = cfg.log_dir / "coordinator.json"
        args = ["coordinator", *connect, *mission_flags(swarm, robot_side=False), "--quiet",
                "--json", str(coordinator_json)]
        if cfg.record:
            args += ["--record", cfg.record, *(["--force"] if cfg.record_overwrite else [])]
        coordinator = await supervisor.start("coordinator", "coordinator", args,
                                             json=coordinator_json)
        for k, ids in enumerate(split_ids(swarm.robots, cfg.processes), start=1):
            out = cfg.log_dir / f"agents-{k}.json"
            agents.append(await supervisor.start(
                "agents", f"agents-{k}",
                ["agents", *connect, "--ids", format_ids(ids),
                 *mission_flags(swarm, robot_side=True), "--json", str(out)],
                robots=ids, json=out))
        from qswarm_net.files import write_json_atomic

        write_json_atomic(cfg.log_dir / "processes.json",
                          [c.entry() for c in supervisor.children], field="logs")
        say(f"swarm {swarm.swarm}: router on {cfg.router}, a coordinator and "
            f"{cfg.processes} agents processes; logs in {cfg.log_dir}")
        stopper = asyncio.ensure_future(stop.wait())
        try:
            await asyncio.wait([coordinator.waiter, stopper],  # type: ignore[list-item]
                               return_when=asyncio.FIRST_COMPLETED)
        finally:
            stopper.cancel()
        if coordinator.exit_code is None:  # interrupted: the coordinator reports first
            interrupted = True
            await supervisor.stop([coordinator], sig=signal.SIGINT, grace_s=AGENTS_GRACE_S)
            await supervisor.stop(agents, grace_s=AGENTS_GRACE_S)
        else:
            alive = [a for a in agents if a.exit_code is None]
            if coordinator.exit_code == EXIT_OK and alive:
                waits = [a.waiter for a in alive if a.waiter is not None]
                await asyncio.wait(waits, timeout=AGENTS_GRACE_S)
    finally:
        await supervisor.aclose()
    code = _exit_code(coordinator, interrupted)
    processes = [c.entry() for c in supervisor.children]
    merged = None
    if coordinator is not None and coordinator.json is not None and coordinator.json.is_file():
        coordinator_data = json.loads(coordinator.json.read_text())
        agents_data = [json.loads(a.json.read_text()) for a in agents
                       if a.json is not None and a.json.is_file()]
        merged = merge_results(coordinator_data, agents_data, processes)
        merged["logs"] = str(cfg.log_dir)
        start_unix = coordinator_data.get("time", {}).get("mission_start_unix")
        if start_unix is not None:
            merged["time"]["setup_s"] = start_unix - started
    return merged, code


def _exit_code(coordinator: Child | None, interrupted: bool) -> int:
    if interrupted:
        return EXIT_INTERRUPTED
    if coordinator is None or coordinator.exit_code is None:
        return EXIT_CONNECT
    if coordinator.exit_code in (EXIT_OK, EXIT_CONFIG, EXIT_CONNECT, EXIT_INTERRUPTED):
        return coordinator.exit_code
    return 1


def default_log_dir() -> Path:
    """A fresh folder for one launch's logs under the system's temp folder."""
    import tempfile

    return Path(tempfile.mkdtemp(prefix=f"qswarm-launch-{os.getpid()}-"))


def check_processes(robots: int, processes: int) -> None:
    if not isinstance(processes, int) or processes < 1:
        raise ConfigError("processes", f"{processes!r} is not a whole number >= 1")
    split_ids(robots, processes)
