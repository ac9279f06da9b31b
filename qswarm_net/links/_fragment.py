"""Fragmentation above a link's MTU, the fragment header, and clock-free reassembly."""

from __future__ import annotations

import struct
from collections.abc import Hashable

from protocol import MAX_FRAME_BYTES
from qswarm_net.errors import LinkError, ProtocolError

__all__ = [
    "FRAGMENT_HEADER_BYTES",
    "Fragmenter",
    "Reassembler",
    "check_fragment",
    "fragment_room",
    "pack_header",
    "split",
    "unpack_header",
]

# tag (1 B), message id (u32), fragment index (u16), fragment count (u16), little endian.
_HEADER = struct.Struct("<BIHH")
_TAG = 0xF1
FRAGMENT_HEADER_BYTES = _HEADER.size
_MAX_COUNT = 0xFFFF


def split(frame: bytes, mtu: int | None) -> list[bytes]:
    """Cut `frame` into pieces of at most `mtu` bytes (one piece without an MTU).

    Raises LinkError when the frame would need more than 65 535 fragments.
    """
    n = len(frame)
    if mtu is None or n <= mtu:
        return [frame]
    count = -(-n // mtu)
    if count > _MAX_COUNT:
        raise LinkError(f"a {n}-byte frame needs {count} fragments of {mtu} B; at most 65535")
    view = memoryview(frame)
    return [bytes(view[i : i + mtu]) for i in range(0, n, mtu)]


def fragment_room(mtu: int | None, reserve: int = 0) -> int | None:
    """The payload bytes one fragment may carry on a link of MTU `mtu` when `reserve`
    bytes of each travel beside it (a secure swarm's auth block), so that what is on air
    fits the MTU; None without an MTU.

    Raises LinkError when `reserve` leaves no room (an MTU of at most `reserve` bytes)."""
    if mtu is None:
        return None
    if mtu <= reserve:
        raise LinkError(f"a {reserve}-byte auth block leaves no room in a fragment of "
                        f"max_payload_bytes {mtu}")
    return mtu - reserve


def pack_header(message_id: int, index: int, count: int) -> bytes:
    """The attachment of fragment `index` of `count` of message `message_id` (9 bytes)."""
    return _HEADER.pack(_TAG, message_id & 0xFFFFFFFF, index, count)


_AUTH_SCHEMES = (0xA5, 0xA6, 0xA7)
"""First bytes of a secure swarm's auth block, which may follow the header (docs/protocol.md)."""


def unpack_header(attachment: bytes) -> tuple[int, int, int]:
    """(message id, index, count) of a fragment attachment: the header alone, or followed
    by a secure swarm's auth block (which the reader leaves to whoever checks it).

    Raises ProtocolError("attachment", ...) if it is not a fragment header.
    """
    size = _HEADER.size
    if len(attachment) > size and attachment[size] in _AUTH_SCHEMES:
        attachment = attachment[:size]
    if len(attachment) != size:
        raise ProtocolError(
            "attachment", f"a fragment header is {_HEADER.size} bytes, got {len(attachment)}"
        )
    tag, message_id, index, count = _HEADER.unpack(attachment)
    if tag != _TAG or count == 0 or index >= count:
        raise ProtocolError(
            "attachment", f"not a fragment header (tag {tag:#x}, index {index}, count {count})"
        )
    return message_id, index, count


class _Partial:
    __slots__ = ("chunks", "count", "last", "size", "timer", "width")

    def __init__(self, count: int) -> None:
        self.count = count
        self.chunks: dict[int, bytes] = {}  # index -> chunk: memory follows what arrived
        self.size = 0
        self.width = 0  # the length of every fragment but the last, once one is in
        self.last = 0.0
        self.timer: object = None

    @property
    def have(self) -> int:
        return len(self.chunks)


def check_fragment(index: int, count: int, chunk: bytes, *, mtu: int | None = None,
                   limit: int = MAX_FRAME_BYTES, reserve: int = 0) -> None:
    """Refuse a fragment that cannot belong to a frame of at most `limit` bytes on a link
    of MTU `mtu` (None: unknown): empty, longer than the MTU, or one of more fragments than
    such a frame has, its sender cutting at `mtu` less at most `reserve` bytes (the auth
    block of a secure swarm, `Fragmenter.pieces`). Raises ProtocolError("attachment",
    ...); nothing is allocated first."""
    n = len(chunk)
    if n == 0 or n > limit or (mtu is not None and n > mtu):
        raise ProtocolError("attachment",
                            f"a fragment of {n} bytes (MTU {mtu}, frame limit {limit})")
    width = max(mtu - reserve, 1) if mtu is not None else (n if index < count - 1 else 1)
    if (count - 1) * width >= limit:
        raise ProtocolError(
            "attachment", f"{count} fragments of {width} bytes exceed the frame limit of {limit}"
        )


class Reassembler:
    """Collects fragments by key (source, message id); knows nothing of time.

    `reserve`: what a sender keeps back from each fragment for what travels beside it (a
    secure swarm's largest auth block), as `check_fragment`.

    `add` returns the whole frame once every fragment is in, else None. The caller expires
    incomplete messages with `pop`. Bounded: a fragment is checked (`check_fragment`)
    before anything is stored, one message never holds more than `limit` bytes, and at
    most `max_partials` incomplete messages of at most `max_bytes` in all are kept; beyond
    that the oldest is forgotten (counted in `evicted`).
    """

    __slots__ = ("_partials", "bytes", "evicted", "limit", "max_bytes", "max_partials", "mtu",
                 "reserve")

    def __init__(self, *, mtu: int | None = None, limit: int = MAX_FRAME_BYTES,
                 max_partials: int = 1024, max_bytes: int = 4 * MAX_FRAME_BYTES,
                 reserve: int = 0) -> None:
        self._partials: dict[Hashable, _Partial] = {}
        self.mtu = mtu
        self.reserve = reserve
        self.limit = limit
        self.max_partials = max_partials
        self.max_bytes = max_bytes
        self.bytes = 0
        self.evicted = 0

    def __len__(self) -> int:
        return len(self._partials)

    def add(self, key: Hashable, index: int, count: int, chunk: bytes) -> bytes | None:
        """Store one fragment; the reassembled frame when it completes the message.

        Raises ProtocolError("attachment", ...) for a fragment no frame within the limit
        has (the message it claimed to belong to is forgotten).
        """
        check_fragment(index, count, chunk, mtu=self.mtu, limit=self.limit, reserve=self.reserve)
        partial = self._partials.get(key)
        if partial is not None and partial.count != count:
            self.pop(key)
            partial = None
        if partial is None:
            while len(self._partials) >= self.max_partials:
                self._evict_oldest()
            partial = _Partial(count)
            self._partials[key] = partial
        n = len(chunk)
        if index < count - 1:
            if partial.width and n != partial.width:
                self.pop(key)
                raise ProtocolError("attachment", f"fragment of {n} bytes, its message's are "
                                                  f"{partial.width}")
            partial.width = n
        if index not in partial.chunks:
            if partial.size + n > self.limit:
                self.pop(key)
                raise ProtocolError("attachment", f"a message over the frame limit {self.limit}")
            partial.chunks[index] = chunk
            partial.size += n
            self.bytes += n
            while self.bytes > self.max_bytes and len(self._partials) > 1:
                self._evict_oldest(keep=key)
        if partial.have < count:
            return None
        self.pop(key)
        return b"".join(partial.chunks[i] for i in range(count))

    def _evict_oldest(self, keep: Hashable = None) -> None:
        for key in self._partials:
            if key != keep:
                self.pop(key)
                self.evicted += 1
                return

    def get(self, key: Hashable) -> _Partial | None:
        """The incomplete message under `key`, if any (for its timer and last arrival)."""
        return self._partials.get(key)

    def pop(self, key: Hashable) -> bool:
        """Forget an incomplete message; True if there was one."""
        partial = self._partials.pop(key, None)
        if partial is None:
            return False
        self.bytes -= partial.size
        return True

    def keys(self) -> list[Hashable]:
        """Keys of the incomplete messages."""
        return list(self._partials)


class Fragmenter:
    """One sender's cutting of frames into fragments: each fragment with its attachment
    (None for a frame of one fragment, else the header with this sender's next message
    id, so that a receiver rebuilds each message per (source, message id))."""

    __slots__ = ("_message_id", "_mtu")

    def __init__(self, mtu: int | None) -> None:
        self._mtu = mtu
        self._message_id = 0

    def pieces(self, frame: bytes, reserve: int = 0) -> list[tuple[bytes, bytes | None]]:
        """[(payload, attachment)] of `frame`, in order, each payload of at most the MTU
        less `reserve` bytes (a secure swarm's auth block, which travels beside each
        fragment: `fragment_room`). Raises LinkError as `split` and `fragment_room`."""
        mtu = self._mtu
        chunks = split(frame, mtu if not reserve else fragment_room(mtu, reserve))
        count = len(chunks)
        if count == 1:
            return [(chunks[0], None)]
        message_id = self._message_id
        self._message_id = (message_id + 1) & 0xFFFFFFFF
        return [(c, pack_header(message_id, i, count)) for i, c in enumerate(chunks)]
