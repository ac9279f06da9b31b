"""A secure swarm of real processes for tests: `ProcessSwarm` over TLS with the routers'
access control, every node with its own certificate (made at test time, in the test's
folder), as `qswarm secure init` makes them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from qswarm_net.testing._naming import free_endpoint
from qswarm_net.testing._processes import ProcessSwarm


class SecureProcessSwarm(ProcessSwarm):
    """A ProcessSwarm whose children join with `--secure`: the router listens on TLS only,
    the coordinator and each robot use their own identity, the watcher is the observer.

    `robots` is the number of robot identities made (robot-1 .. robot-N), `gateways`
    the gateway identities (gateway-0 .. gateway-<K-1>, for a mission of `--gateways K`).
    The secure folder is `log_dir/secure` (`self.folder`).
    """

    def __init__(self, log_dir: Path, *, robots: int, gateways: int = 0,
                 swarm: str | None = None, timeout: float = 60.0) -> None:
        from qswarm_net.security import SecureFolder, init_secure, plan

        super().__init__(log_dir, swarm=swarm, timeout=timeout)
        port = int(free_endpoint().rsplit(":", 1)[1])
        layout = plan(robots=robots, swarm=self.swarm, port=port, gateways=gateways)
        self.folder = SecureFolder.open(init_secure(self.log_dir / "secure", layout))
        self.router = next(iter(layout.routers.values()))

    def _common(self, connect: Any) -> list[str]:
        return ["--secure", str(self.folder.path)]

    async def start_router(self, *extra: str, listen: str | None = None,
                           prefix: Any = ()) -> Any:
        """Start the folder's router; returns when it listens."""
        args = ["router", "--secure", str(self.folder.path), *extra]
        child = await self.supervisor.start("router", self._name("router"), args, prefix=prefix)
        await self.supervisor.wait_log(child, "listening on", self.timeout)
        return child

    def session_config(self, node: str = "observer") -> Any:
        """The SessionConfig of `node` (for a test's own sessions)."""
        return self.folder.session_config(node)

    async def observer(self) -> Any:
        """A bus on the observer's session (no token; it may not publish)."""
        if self._observer is None:
            from qswarm_net.transport import open_session

            self._observer_cm = open_session(self.session_config("observer"))
            session = await self._observer_cm.__aenter__()
            self._observer = session.open_bus(2**32 - 1, role=None)
        return self._observer
