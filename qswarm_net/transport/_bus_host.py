"""The session a bus lives on, as the bus sees it: `BusHost`, and the `SessionCommons` it
holds for all of its buses.

A `Bus` knows its session only through `BusHost`, so the bus module never imports the
session module; `SwarmSession` satisfies it. What the buses of one session have in common
(one decoder memo, one log of malformed senders, one timer-slack estimate, one radio medium
per link profile, the channel client) lives in one `SessionCommons` that the session owns.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

from protocol import Family, ProtocolError, decode
from qswarm_net.transport._freshness import FrameOrder, Freshness

if TYPE_CHECKING:
    from qswarm_net.links import LinkProfile, Medium, TimerSlack
    from qswarm_net.transport._auth import FrameAuth
    from qswarm_net.transport._channel import ChannelClient
    from qswarm_net.transport._membership import Membership

log = logging.getLogger("qswarm_net.transport")

DECODE_MEMO = 4
"""Frames a session's decoder memo holds (`SessionCommons.decode`)."""
MALFORMED_LOG_LIMIT = 10_000
"""Most sender keys remembered for 'logged once' warnings about malformed frames."""


class SessionCommons:
    """What every bus of one session has in common. Safe to use from Zenoh's threads too
    (`decode` and `note_malformed`), since off-loop receivers decode there."""

    __slots__ = ("_malformed_logged", "_mediums", "_memo", "_timer_slack", "auth", "channel",
                 "rejected", "trust")

    def __init__(self, trust: Freshness | None = None, auth: FrameAuth | None = None) -> None:
        self.trust = trust if trust is not None else Freshness()
        self.auth = auth
        """The keys this session's nodes tag and check samples with (a secure swarm), or
        None: samples carry no tags and none are checked."""
        self.rejected: Counter = Counter()
        """Samples refused outside any bus, by cause (`AUTH_CAUSES`): query replies and the
        shared channel's batches whose tags do not hold (added to the process's
        `rejected` counters)."""
        self._memo: tuple[Any, ...] = (None, None) * DECODE_MEMO
        self._malformed_logged: set[str] = set()
        self._mediums: dict[Any, Medium] = {}
        self._timer_slack: TimerSlack | None = None
        self.channel: ChannelClient | None = None
        """The swarm's shared radio channel, when this session's nodes use one
        (`connect_channel`): their frames are modelled by its service, not locally."""

    def decode(self, frame: bytes) -> Any:
        """`protocol.decode`, remembering the last `DECODE_MEMO` frames so that a fan-out
        decodes each frame once.

        More than one, because receivers interleave frames: each of N robots that takes a
        broadcast MixingUpdate moves at once and sends a MoveIntent that its neighbours
        decode (on the same thread, inside the put) before the next robot takes the
        broadcast. With a memo of one frame the broadcast was decoded N times a round
        (O(N^2) in all). The memo is one tuple (frame, envelope, frame, envelope, ...),
        most recently used first, replaced whole, so a reader on another thread never
        pairs one frame with another frame's envelope.
        """
        memo = self._memo
        if memo[0] is frame:
            return memo[1]
        for i in range(2, len(memo), 2):
            if memo[i] is frame:
                env = memo[i + 1]
                self._memo = (frame, env, *memo[:i], *memo[i + 2:])
                return env
        env = decode(frame)
        self._memo = (frame, env, *memo[:-2])
        return env

    def note_malformed(self, key: str, err: ProtocolError) -> None:
        """Log a malformed frame once per sender key (the frame itself is counted by the
        receiver that dropped it)."""
        logged = self._malformed_logged
        if key not in logged and len(logged) < MALFORMED_LOG_LIMIT:
            logged.add(key)
            log.warning("malformed frame on %s dropped (%s); further ones are only counted",
                        key, err)

    def frame_order(self) -> FrameOrder:
        """A new receiver's freshness rules (`qswarm_net.transport._freshness`)."""
        return self.trust.order()

    def timer_slack(self) -> TimerSlack:
        """The one timer-lateness estimate of every shaper on this session's loop."""
        if self._timer_slack is None:
            from qswarm_net.links import TimerSlack

            self._timer_slack = TimerSlack()
        return self._timer_slack

    def medium_for(self, profile: LinkProfile) -> Medium:
        """The radio medium every node on `profile` in this session shares."""
        medium = self._mediums.get(profile)
        if medium is None:
            from qswarm_net.links import Medium

            medium = self._mediums[profile] = Medium(profile, seed=profile.seed)
        return medium


class BusHost(Protocol):
    """What a bus uses of the session that hosts it."""

    @property
    def swarm(self) -> str: ...

    @property
    def closed(self) -> bool: ...

    @property
    def commons(self) -> SessionCommons: ...

    @property
    def membership(self) -> Membership: ...

    def publisher(self, key: str, family: Family | None) -> Any: ...

    def add_receiver(self, keyexpr: str, receiver: Any, *, batched: bool = False) -> None: ...

    def remove_receiver(self, keyexpr: str, receiver: Any) -> None: ...

    def declare_token(self, key: str) -> Any: ...

    def declare_queryable(self, key: str, provide: Callable[[], bytes | None]) -> Any: ...

    async def get(self, selector: str, *, timeout: float = 2.0) -> list[bytes]: ...

    def forget_bus(self, bus: Any) -> None: ...
