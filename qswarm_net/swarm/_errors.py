"""Errors of processes that join a swarm, and the exit codes every command shares."""

from __future__ import annotations

from qswarm_net.errors import ConfigError, TransportError

EXIT_OK = 0
"""The mission completed (or, for `qswarm router`, the router stopped when asked)."""
EXIT_CONFIG = 2
"""Bad arguments or configuration (a busy `--listen` port, flags that differ from the
mission's, a robot id already alive)."""
EXIT_CONNECT = 3
"""Could not connect, or the swarm did not come together within `--join-timeout`."""
EXIT_INTERRUPTED = 130
"""Stopped by SIGINT or SIGTERM."""


class JoinError(TransportError):
    """A process could not connect to the swarm, or the swarm did not assemble in time."""

    exit_code = EXIT_CONNECT


class MissionMismatchError(ConfigError):
    """A process whose flags differ from the mission the coordinator announced."""
