"""Errors of processes that join a swarm (their exit codes are `qswarm_net.errors.ExitCode`)."""

from __future__ import annotations

from qswarm_net.errors import ConfigError, ExitCode, TransportError


class JoinError(TransportError):
    """A process could not connect to the swarm, or the swarm did not assemble in time."""

    exit_code = ExitCode.UNREACHABLE


class MissionMismatchError(ConfigError):
    """A process whose flags differ from the mission the coordinator announced."""
