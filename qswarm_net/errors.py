"""The project's exception classes: one root, shallow children."""

from __future__ import annotations

from protocol.errors import ProtocolError, QswarmError

__all__ = [
    "ConfigError",
    "InvalidStateError",
    "JoinTimeoutError",
    "LinkError",
    "ProtocolError",
    "QswarmError",
    "RecordingError",
    "TransportError",
]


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
    mission does not start with part of the swarm. Commands exit with code 3."""

    exit_code = 3

    def __init__(self, joined: int, expected: int, timeout_s: float) -> None:
        self.joined = joined
        self.expected = expected
        self.timeout_s = timeout_s
        super().__init__(
            f"only {joined} of the {expected} expected robots joined within the join timeout "
            f"of {timeout_s:g} s; the mission did not start (raise --join-timeout, or run "
            "fewer robots)"
        )
