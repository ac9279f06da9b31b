"""A swarm of real processes for tests: a router, a coordinator and agents processes.

`ProcessSwarm` starts them with `qswarm router|coordinator|agents` (each in its own log
file), watches the mission through the coordinator's state queryable from an observer
session, kills a child by its pid, and on `aclose()` stops every child it started (SIGTERM,
then SIGKILL) so that nothing outlives the test. `prefix` runs a child under another
command (e.g. `ip netns exec NS` for hosts in network namespaces).
"""

from __future__ import annotations

import asyncio
import json
import signal
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from qswarm_net.errors import ExitCode
from qswarm_net.testing._errors import SwarmTimeoutError
from qswarm_net.testing._naming import free_endpoint, unique_swarm_name


class ProcessSwarm:
    """The processes of one swarm, started on demand and torn down by `aclose()`.

    `router` is the endpoint the router listens on and everyone connects to (default: a
    free loopback port). `config` is an optional Zenoh JSON5 text every child gets as `-c`
    (e.g. a short link lease). `timeout` bounds every wait, in wall seconds.
    `observer_prefix` runs the round watcher as a process under that prefix (a namespace the
    test process cannot reach) instead of on a session of the test process. `robot`
    ({ids: Robot subclass or SPEC}, as `SwarmHandle`'s) puts a user's robots in the agents
    processes: a class is named by the file that defines it.
    """

    def __init__(self, log_dir: Path, *, swarm: str | None = None, router: str | None = None,
                 config: str | None = None, timeout: float = 60.0,
                 observer_prefix: tuple[str, ...] = (), robot: dict | None = None) -> None:
        from qswarm_net.swarm import Supervisor

        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.swarm = swarm or unique_swarm_name("procs")
        self.router = router or free_endpoint()
        self.timeout = timeout
        self.supervisor = Supervisor(self.log_dir)
        self._config_file: Path | None = None
        if config is not None:
            self._config_file = self.log_dir / "zenoh.json5"
            self._config_file.write_text(config)
        self._counts: dict[str, int] = {}
        self._observer: Any = None
        self._observer_cm: Any = None
        self.observer_prefix = tuple(observer_prefix)
        self.robot_flags = [flag for entry in robot_entries(robot)
                            for flag in ("--robot", entry)]

    # -- starting ---------------------------------------------------------------------------

    def _name(self, role: str) -> str:
        n = self._counts[role] = self._counts.get(role, 0) + 1
        return role if n == 1 and role != "agents" else f"{role}-{n}"

    def _common(self, connect: Sequence[str] | None) -> list[str]:
        args = ["--swarm", self.swarm]
        for endpoint in (self.router,) if connect is None else connect:
            args += ["-e", endpoint]
        if self._config_file is not None:
            args += ["-c", str(self._config_file)]
        return args

    async def start_router(self, *extra: str, listen: str | None = None,
                           prefix: Sequence[str] = ()) -> Any:
        """Start the router on `listen` (default `self.router`); returns when it listens."""
        endpoint = listen or self.router
        args = ["router", "-l", endpoint, "--swarm", self.swarm, *extra]
        if self._config_file is not None:
            args += ["-c", str(self._config_file)]
        child = await self.supervisor.start("router", self._name("router"), args, prefix=prefix)
        await self.supervisor.wait_log(child, "listening on", self.timeout)
        return child

    async def start_coordinator(self, *extra: str, robots: int,
                                connect: Sequence[str] | None = None,
                                prefix: Sequence[str] = ()) -> Any:
        """`qswarm coordinator --robots N --json <log_dir>/<name>.json ...extra`."""
        name = self._name("coordinator")
        out = self.log_dir / f"{name}.json"
        args = ["coordinator", "--robots", str(robots), "--quiet", "--json", str(out),
                *self._common(connect), *extra]
        return await self.supervisor.start("coordinator", name, args, json=out, prefix=prefix)

    async def start_agents(self, ids: str, *extra: str, connect: Sequence[str] | None = None,
                           prefix: Sequence[str] = ()) -> Any:
        """`qswarm agents --ids IDS --json <log_dir>/<name>.json ...extra`."""
        from qswarm_net.swarm import parse_ids

        name = self._name("agents")
        out = self.log_dir / f"{name}.json"
        args = ["agents", "--ids", ids, "--json", str(out), *self._common(connect),
                *self.robot_flags, *extra]
        return await self.supervisor.start("agents", name, args, robots=parse_ids(ids),
                                           json=out, prefix=prefix)

    async def start_gateway(self, site: int, *extra: str,
                            connect: Sequence[str] | None = None,
                            prefix: Sequence[str] = ()) -> Any:
        """`qswarm gateway --site K --json <log_dir>/<name>.json ...extra` (gateway mode:
        `extra` gives the mission, with `--gateways`)."""
        name = self._name(f"gateway-{site}")
        out = self.log_dir / f"{name}.json"
        args = ["gateway", "--site", str(site), "--json", str(out), *self._common(connect),
                *extra]
        return await self.supervisor.start("gateway", name, args, json=out, prefix=prefix)

    async def start_swarm(self, *robot_flags: str, robots: int, processes: int,
                          mission: Sequence[str] = ()) -> tuple[Any, list[Any]]:
        """A router, a coordinator (`robot_flags` + `mission` flags) and `processes` agents
        processes (`robot_flags`) hosting robots 1..robots in contiguous blocks;
        (coordinator, [agents])."""
        from qswarm_net.swarm import format_ids, split_ids

        await self.start_router()
        coordinator = await self.start_coordinator(*robot_flags, *mission, robots=robots)
        agents = [await self.start_agents(format_ids(ids), *robot_flags)
                  for ids in split_ids(robots, processes)]
        return coordinator, agents

    # -- watching ---------------------------------------------------------------------------

    async def observer(self) -> Any:
        """A bus of an observer (no token) on a client session of the router."""
        if self._observer is None:
            from qswarm_net.transport import SessionConfig, open_session

            config = SessionConfig(swarm=self.swarm, mode="client", connect=(self.router,))
            self._observer_cm = open_session(config)
            session = await self._observer_cm.__aenter__()
            self._observer = session.open_bus(2**32 - 1, role=None)
        return self._observer

    async def drop_observer(self) -> None:
        """Close the observer session (e.g. before its router restarts)."""
        if self._observer_cm is not None:
            cm, self._observer_cm, self._observer = self._observer_cm, None, None
            await cm.__aexit__(None, None, None)

    async def state(self) -> dict | None:
        """The coordinator's state (round, members, ...), or None when none answers."""
        from protocol import keys

        observer = await self.observer()
        for payload in await observer.query(keys.state_key(self.swarm), timeout=1.0):
            import msgpack

            return msgpack.unpackb(payload)
        return None

    async def wait_round(self, k: int, *, timeout: float | None = None) -> dict:
        """Wait until the coordinator has finished round `k`; its state then."""
        if self.observer_prefix:
            return await self._watch(k, None, self.timeout if timeout is None else timeout)
        return await self.wait_state(lambda s: s["round"] >= k, f"round {k}", timeout=timeout)

    async def wait_state(self, predicate: Any, what: str, *, timeout: float | None = None
                         ) -> dict:
        limit = self.timeout if timeout is None else timeout
        last = None
        try:
            async with asyncio.timeout(limit):
                while True:
                    state = await self.state()
                    if state is not None:
                        last = state
                        if predicate(state):
                            return state
                    await asyncio.sleep(0.05)
        except TimeoutError:
            raise SwarmTimeoutError(f"no {what} within {limit:g} s; last state {last}; "
                                    f"logs in {self.log_dir}") from None

    async def wait_members(self, members: list[int], *, after: int = -1,
                           timeout: float | None = None) -> dict:
        """Wait until a round later than `after` ends with exactly `members`; the state."""
        limit = self.timeout if timeout is None else timeout
        if self.observer_prefix:
            return await self._watch(after + 1, members, limit)
        return await self.wait_state(
            lambda s: s["round"] > after and s["members"] == members, f"members {members}",
            timeout=limit)

    async def _watch(self, k: int, members: list[int] | None, timeout: float) -> dict:
        import sys

        wanted = [] if members is None else [",".join(str(m) for m in members)]

        proc = await asyncio.create_subprocess_exec(
            *self.observer_prefix, sys.executable, "-m", "qswarm_net.testing._watch",
            self.router, self.swarm, str(k), str(timeout), *wanted,
            stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
        )
        try:
            out, err = await asyncio.wait_for(proc.communicate(), timeout + 10.0)
        finally:
            if proc.returncode is None:
                proc.kill()
                await proc.wait()
        if proc.returncode != ExitCode.OK:
            raise SwarmTimeoutError(f"no round {k} within {timeout:g} s: {out.decode()} "
                                    f"{err.decode()[-2000:]}; logs in {self.log_dir}")
        return json.loads(out.decode().strip().splitlines()[-1])

    async def wait_exit(self, child: Any, *, timeout: float | None = None) -> int:
        """The child's exit code; SwarmTimeoutError if it still runs after `timeout`."""
        limit = self.timeout if timeout is None else timeout
        code = await self.supervisor.wait(child, limit)
        if code is None:
            raise SwarmTimeoutError(f"{child.name} (pid {child.pid}) still runs after "
                                    f"{limit:g} s; log:\n" + self.log(child))
        return code

    def kill(self, child: Any, sig: int = signal.SIGKILL) -> None:
        """Send `sig` (default SIGKILL) to one child, by its pid."""
        self.supervisor.send(child, sig)

    def result(self, child: Any) -> dict:
        """The child's `--json` output."""
        return json.loads(Path(child.json).read_text())

    def log(self, child: Any) -> str:
        return Path(child.log).read_text(errors="replace")

    # -- teardown ---------------------------------------------------------------------------

    async def aclose(self) -> None:
        await self.drop_observer()
        await self.supervisor.aclose(grace_s=5.0)

    async def __aenter__(self) -> ProcessSwarm:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


def robot_entries(robot: dict | None) -> list[str]:
    """`{ids: Class or SPEC}` as `--robot` entries: a class by its file and name (it must
    be defined at the top level of a file, as a child process imports it from there)."""
    import inspect

    from qswarm_net.errors import ConfigError
    from qswarm_net.swarm import format_ids
    from qswarm_net.testing._robots import robot_choices

    entries = []
    for ids, what in robot_choices(robot):
        if not isinstance(what, str):
            if "<locals>" in what.__qualname__:
                raise ConfigError("robot", f"{what.__qualname__} is defined inside a function; "
                                           "another process can only load a top-level class")
            what = f"{inspect.getfile(what)}:{what.__qualname__}"
        entries.append(f"{format_ids(ids)}={what}")
    return entries
