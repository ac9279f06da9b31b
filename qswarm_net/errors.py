"""The project's exception classes: one root, shallow children."""

from __future__ import annotations

from enum import IntEnum

from protocol.errors import ProtocolError, QswarmError

__all__ = [
    "ConfigError",
    "ExitCode",
    "InvalidStateError",
    "JoinTimeoutError",
    "LinkError",
    "ProtocolError",
    "QswarmError",
    "RecordingError",
    "TransportError",
]


class ExitCode(IntEnum):
    """The exit status of every `qswarm` command (a contract: values never change;
    docs/cli.md tables which command returns which)."""

    OK = 0
    """The command did what it was asked (a mission completed, a router or service stopped
    when asked, a helper found what it waited for)."""
    FAILURE = 1
    """The command ran but failed: a sweep with failed runs, an unexpected error, a helper
    that timed out."""
    CONFIG = 2
    """Bad arguments or configuration: a flag out of range, a busy `--listen` port, flags
    that differ from the mission's, a robot id already alive, another coordinator alive."""
    UNREACHABLE = 3
    """The swarm could not be reached or did not come together: no connection, no mission,
    no channel service or no coordinator answer in time, or fewer robots than expected
    within `--join-timeout`."""
    INTERRUPTED = 130
    """Stopped by SIGINT or SIGTERM (128 + SIGINT, as shells report it)."""


class InvalidStateError(QswarmError, ValueError):
    """A state vector or density matrix that is not what the operation needs."""


class LinkError(QswarmError):
    """A link profile that is malformed, or a frame the link cannot carry."""


class TransportError(QswarmError):
    """A Zenoh session that cannot be opened, or a bus used after it was closed."""


class RecordingError(QswarmError):
    """A recording that cannot be written or read."""


class ConfigError(QswarmError, ValueError):
    """A configuration value (CLI flag, TOML or JSON5 file) that is not allowed.

    `field` names the setting; the message lists what is allowed.
    """

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


class JoinTimeoutError(QswarmError, TimeoutError):
    """Fewer robots than a mission expects became members within its join timeout: the
    mission does not start with part of the swarm. Commands exit with
    ExitCode.UNREACHABLE."""

    exit_code = ExitCode.UNREACHABLE

    def __init__(self, joined: int, expected: int, timeout_s: float) -> None:
        self.joined = joined
        self.expected = expected
        self.timeout_s = timeout_s
        super().__init__(
            f"only {joined} of the {expected} expected robots joined, none in the last "
            f"{timeout_s:g} s (the join timeout); the mission did not start (raise "
            "--join-timeout, or run fewer robots)"
        )
