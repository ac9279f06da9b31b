"""Which frames a receiver takes as fresh: bounded stamps, per-sender order, the sender's key.

Pure bookkeeping, no network: a `Subscription` asks `FrameOrder.admit` about every decoded
frame. A frame is refused when

- its `stamp_ns` is more than `ahead_s` ahead of the receiver's wall clock (`future_stamp`):
  it is not remembered, so a forged stamp in the far future cannot make every genuine frame
  after it look stale;
- its stamp is more than `max_age_s` behind the receiver's clock (`expired_stamp`): a
  replay of an older run;
- it is not newer, by (stamp_ns, seq), than the last one of its kind from its sender on its
  key (`stale`): a replay within the run, or a frame overtaken by a newer one;
- its sender is not the node its key names (`sender_mismatch`): robot traffic travels on
  `<family>/<sender>`, coordinator traffic (`update/...`, `global`) comes from node 0.

The order table keeps at most `capacity` sources and forgets the least recently heard one
first, so a flood of new senders costs a bounded table, not memory without end.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from protocol.keys import ROOT

__all__ = [
    "DEFAULT_AHEAD_S",
    "DEFAULT_MAX_AGE_S",
    "DEFAULT_MAX_SOURCES",
    "FrameOrder",
    "Freshness",
    "expected_sender",
]

DEFAULT_AHEAD_S = 60.0
"""How far (wall seconds) a stamp may be ahead of the receiver's clock. Hosts are expected
to keep their clocks within milliseconds of each other (NTP, chrony or PTP); a minute is a
generous margin for a host whose clock has not yet been corrected."""

DEFAULT_MAX_AGE_S = 600.0
"""How old (wall seconds) a frame may be when it arrives: more than any queue of ours holds
a frame (a duty-cycled radio waits at most a minute), less than the age of an older run."""

DEFAULT_MAX_SOURCES = 65_536
"""Sources (key, sender, kind) one receiver remembers the last frame of, unless its session
is sized for its swarm (`SessionConfig.max_sources`; the runners size it from the mission):
a bound on what a flood of forged senders costs, not an allocation."""

_NS = 1_000_000_000
_COORDINATOR_FAMILIES = frozenset({"update", "global"})


def expected_sender(key: str) -> int | None:
    """The sender a frame on `key` must carry: the id its robot key ends with, 0 on the
    coordinator's keys (`update/...`, `global`), None when the key does not say (a key
    that is not one of the swarm's data keys)."""
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != ROOT:
        return None
    family = parts[2]
    if family in _COORDINATOR_FAMILIES:
        return 0
    if len(parts) == 4 and parts[3].isdigit() and parts[3].isascii():
        return int(parts[3])
    return None


@dataclass(frozen=True, slots=True)
class Freshness:
    """The freshness rules of a session's receivers (`SessionConfig` fields of these names:
    `stamp_ahead_s`, `stamp_max_age_s`, `max_sources`)."""

    ahead_s: float = DEFAULT_AHEAD_S
    max_age_s: float | None = DEFAULT_MAX_AGE_S
    max_sources: int = DEFAULT_MAX_SOURCES

    def order(self) -> FrameOrder:
        """A new receiver's `FrameOrder`."""
        return FrameOrder(ahead_s=self.ahead_s, max_age_s=self.max_age_s,
                          capacity=self.max_sources)


class FrameOrder:
    """The freshness rules of one receiver (see the module docstring).

    `admit(key, sender, kind, stamp_ns, seq, now_ns)` returns None for a fresh frame (and
    remembers it), or the reason it is refused. `evicted` counts sources forgotten to keep
    the table within `capacity`.
    """

    __slots__ = ("_ahead_ns", "_last", "_max_age_ns", "capacity", "evicted")

    def __init__(
        self,
        *,
        ahead_s: float = DEFAULT_AHEAD_S,
        max_age_s: float | None = DEFAULT_MAX_AGE_S,
        capacity: int = DEFAULT_MAX_SOURCES,
    ) -> None:
        if not ahead_s >= 0:
            raise ValueError(f"ahead_s {ahead_s!r} must be >= 0")
        if max_age_s is not None and not max_age_s > 0:
            raise ValueError(f"max_age_s {max_age_s!r} must be > 0 or None")
        if capacity < 1:
            raise ValueError(f"capacity {capacity!r} must be >= 1")
        self._ahead_ns = int(ahead_s * _NS)
        self._max_age_ns = None if max_age_s is None else int(max_age_s * _NS)
        self._last: OrderedDict[tuple[str, int, int], tuple[int, int]] = OrderedDict()
        self.capacity = capacity
        self.evicted = 0

    def __len__(self) -> int:
        return len(self._last)

    def admit(
        self, key: str, sender: int, kind: int, stamp_ns: int, seq: int, now_ns: int
    ) -> str | None:
        """None if the frame is fresh (it becomes its source's last), else the reason."""
        if stamp_ns > now_ns + self._ahead_ns:
            return "future_stamp"
        if self._max_age_ns is not None and stamp_ns < now_ns - self._max_age_ns:
            return "expired_stamp"
        source = (key, sender, kind)
        order = (stamp_ns, seq)
        table = self._last
        last = table.get(source)
        if last is not None:  # a known source: its key and sender were checked already
            if order <= last:
                return "stale"
            table.move_to_end(source)
        else:
            want = expected_sender(key)
            if want is not None and want != sender:
                return "sender_mismatch"
            if len(table) >= self.capacity:
                table.popitem(last=False)
                self.evicted += 1
        table[source] = order
        return None
