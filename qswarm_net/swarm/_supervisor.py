"""Child processes of one swarm on this machine, supervised: what `qswarm launch` runs.

Every child gets its own log file in one folder, starts in a session of its own (a
terminal's Ctrl-C reaches the launcher only, which stops the children in order) and dies
with the launcher (PR_SET_PDEATHSIG), so that nothing is left behind even when the
launcher itself is killed.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import os
import signal
import sys
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

TAIL_LINES = 12
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except OSError:
        pass


def qswarm_command(*args: str) -> list[str]:
    """The argv that runs `qswarm <args>` with this interpreter."""
    return [sys.executable, "-m", "qswarm_net", *args]


def tail(path: Path, lines: int = TAIL_LINES) -> list[str]:
    """The last `lines` lines of a log file (empty if there is none)."""
    try:
        with path.open("r", encoding="utf-8", errors="replace") as handle:
            return [line.rstrip("\n") for line in deque(handle, maxlen=lines)]
    except OSError:
        return []


@dataclass(slots=True)
class Child:
    """One supervised process: its role, name, argv, log, and once it ended, its code."""

    role: str
    name: str
    argv: list[str]
    log: Path
    robots: tuple[int, ...] = ()
    json: Path | None = None
    process: asyncio.subprocess.Process | None = None
    exit_code: int | None = None
    expected_end: bool = False
    waiter: asyncio.Task | None = field(default=None, repr=False)

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def entry(self) -> dict:
        """The `{role, name, pid, robots, exit_code, log}` entry of the launch JSON."""
        return {"role": self.role, "name": self.name, "pid": self.pid,
                "robots": len(self.robots), "exit_code": self.exit_code, "log": str(self.log)}


class Supervisor:
    """Starts children, reports the ones that die, stops them all (`aclose`)."""

    def __init__(self, log_dir: Path, *,
                 on_exit: Callable[[Child], None] | None = None,
                 env: dict[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.children: list[Child] = []
        self.on_exit = on_exit
        self.env = env

    async def start(self, role: str, name: str, args: Sequence[str], *,
                    robots: tuple[int, ...] = (), json: Path | None = None,
                    prefix: Sequence[str] = ()) -> Child:
        """Start `qswarm <args>` (after `prefix`, e.g. `ip netns exec NS`), logging to
        `<log_dir>/<name>.log`."""
        child = Child(role, name, [*prefix, *qswarm_command(*args)],
                      self.log_dir / f"{name}.log", robots=robots, json=json)
        env = dict(os.environ if self.env is None else self.env)
        env.setdefault("PYTHONUNBUFFERED", "1")
        with child.log.open("wb") as log:
            child.process = await asyncio.create_subprocess_exec(
                *child.argv, stdin=asyncio.subprocess.DEVNULL, stdout=log,
                stderr=asyncio.subprocess.STDOUT, start_new_session=True,
                preexec_fn=_die_with_parent, env=env,
            )
        child.waiter = asyncio.ensure_future(self._watch(child))
        self.children.append(child)
        return child

    async def _watch(self, child: Child) -> None:
        assert child.process is not None
        child.exit_code = await child.process.wait()
        if self.on_exit is not None:
            self.on_exit(child)

    def alive(self) -> list[Child]:
        return [c for c in self.children if c.exit_code is None]

    def send(self, child: Child, sig: int) -> None:
        """Send `sig` to one child (by its own pid), if it still runs."""
        if child.exit_code is None and child.process is not None:
            with contextlib.suppress(ProcessLookupError):
                child.process.send_signal(sig)

    async def wait(self, child: Child, timeout: float) -> int | None:
        """Wait for one child to end; its exit code, or None if it still runs."""
        if child.waiter is None:
            return child.exit_code
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(asyncio.shield(child.waiter), timeout)
        return child.exit_code

    async def wait_log(self, child: Child, text: str, timeout: float) -> None:
        """Until `text` appears in the child's log; JoinError if it ends or times out first."""
        from qswarm_net.swarm._errors import JoinError

        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            try:
                if text in child.log.read_text(errors="replace"):
                    return
            except OSError:
                pass
            if child.exit_code is not None or loop.time() > deadline:
                how = (f"exited with code {child.exit_code}" if child.exit_code is not None
                       else f"did not log {text!r} within {timeout:g} s")
                raise JoinError(f"{child.name} {how}:\n  " + "\n  ".join(tail(child.log)))
            await asyncio.sleep(0.02)

    async def stop(self, children: Sequence[Child], *, sig: int = signal.SIGTERM,
                   grace_s: float = 5.0) -> None:
        """Signal `children`, wait `grace_s` for them, then SIGKILL whatever is left."""
        for child in children:
            child.expected_end = True
            self.send(child, sig)
        waiters = [c.waiter for c in children if c.waiter is not None and c.exit_code is None]
        if waiters:
            await asyncio.wait(waiters, timeout=grace_s)
        for child in children:
            if child.exit_code is None:
                self.send(child, signal.SIGKILL)
        waiters = [c.waiter for c in children if c.waiter is not None]
        if waiters:
            await asyncio.wait(waiters, timeout=grace_s)

    async def aclose(self, grace_s: float = 5.0) -> None:
        """Stop every child still running: agents and coordinator first, the router last."""
        alive = self.alive()
        await self.stop([c for c in alive if c.role != "router"], grace_s=grace_s)
        await self.stop([c for c in alive if c.role == "router"], grace_s=grace_s)
