"""`Recorder`: taps a swarm session's traffic and writes it to an MCAP file."""

from __future__ import annotations

import asyncio
import datetime
import json
import logging
import os
import time
from collections import Counter, deque
from pathlib import Path
from typing import TYPE_CHECKING, Any

from protocol import PROTOCOL_VERSION, MissionStart, ProtocolError, decode, keys
from qswarm_net.errors import ConfigError, RecordingError, TransportError
from qswarm_net.recording._file import CHUNK_SIZE, MISSION_METADATA_NAME, McapFile

if TYPE_CHECKING:
    from collections.abc import Callable

    from protocol import Envelope
    from qswarm_net.transport import SwarmSession

log = logging.getLogger("qswarm_net.recording")

BATCH = 1024
"""Most frames decoded and written in one go on the event loop (a few milliseconds)."""
FLUSH_INTERVAL_S = 1.0
"""Longest time a written frame stays in an unfinished chunk (the crash bound in time)."""
FRAGMENT_TIMEOUT_S = 30.0
"""Wall seconds after which an incomplete fragmented message is given up."""
QUERY_TIMEOUT_S = 2.0
"""How long the recorder waits for the coordinator's answers (the mission, its MissionStart)."""


def check_keys(keyexpr: str) -> str:
    """`keyexpr` if Zenoh accepts it as a key expression; raises ConfigError("keys", ...)."""
    import zenoh

    try:
        return str(zenoh.KeyExpr(keyexpr))
    except (zenoh.ZError, TypeError, ValueError) as err:
        reason = str(err).split(" at /")[0]  # drop the Rust source location
        raise ConfigError("keys", f"{keyexpr!r} is not a Zenoh key expression ({reason})") from err


class Recorder:
    """An observer of one session: every sample on `keys` goes to the MCAP file, decoded
    and checked first. No liveliness token, no link shaping.

    Counters: `received` frames (whole, or reassembled from fragments), `written`,
    `rejected` (frames that do not decode: counted, not written), `fragments` (fragment
    samples), `incomplete` (fragmented messages given up), `bridge_dropped` (samples the
    session dropped since the start because its event loop fell behind), and in a secure
    swarm (the session's `FrameAuth`) `refused`: samples whose tag did not hold, by cause,
    checked before anything else and never written. Use
    `start_recorder`; finish with `await recorder.aclose()` (or `async with recorder:`).
    """

    def __init__(
        self,
        session: SwarmSession,
        file: McapFile,
        keyexpr: str,
        *,
        flush_interval: float = FLUSH_INTERVAL_S,
        fragment_timeout: float = FRAGMENT_TIMEOUT_S,
    ) -> None:
        from qswarm_net.links import Reassembler, unpack_header

        self._unpack_header = unpack_header
        self._session = session
        self._file = file
        self.keys = keyexpr
        self.path = file.path
        self._loop = asyncio.get_running_loop()
        self._pending: deque[tuple[int, str, bytes]] = deque()
        self._scheduled = False
        # Bounded: every robot of a large swarm may have a message in flight at once.
        self._reassembler = Reassembler(max_partials=16_384, max_bytes=16 * 2**20)
        self._fragment_timeout = fragment_timeout
        self._flush_interval = flush_interval
        self._waiters: list[tuple[int, asyncio.Future]] = []
        self._failure: asyncio.Future[RecordingError] = self._loop.create_future()
        self._error: RecordingError | None = None
        self._closed = False
        self._result: Path | None = None
        self._extra: dict[str, dict[str, str]] = {}
        self._bridge_start = session.bridge_dropped
        self._bridge_final: int | None = None
        self.started_ns = time.time_ns()
        self.received = 0
        self.written = 0
        self.rejected = 0
        self.refused: Counter = Counter()
        auth = session.commons.auth
        self._window = None if auth is None else auth.window(short=True)
        self.fragments = 0
        self.incomplete = 0
        self.on_written: Callable[[str, Envelope], None] | None = None
        """Called on the loop with (key, envelope) after each frame is written."""
        self.mission: dict[str, str] | None = None
        """The `mission` metadata record once stored (the coordinator's announcement)."""
        self._starts: set[tuple[int, int, int]] = set()  # MissionStart written: sender, seq, stamp
        self._mission_task: asyncio.Task | None = None
        session.add_receiver(keyexpr, self, batched=True)  # a recorder takes every sample
        self._timer = self._loop.call_later(flush_interval, self._tick)

    # -- intake (event loop) -----------------------------------------------------------------

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        """A sample on the recorded keys (called by the session on the loop thread)."""
        if self._window is not None:
            verdict = self._window.admit(key, payload, attachment)
            if type(verdict) is str:
                self.refused[verdict] += 1
                return
            attachment = verdict[0]
        if attachment is not None:
            payload = self._reassemble(key, payload, attachment)
            if payload is None:
                return
        self.received += 1
        self._pending.append((time.time_ns(), key, payload))
        if not self._scheduled:
            self._scheduled = True
            self._loop.call_soon(self._drain)

    def _reassemble(self, key: str, chunk: bytes, attachment: bytes) -> bytes | None:
        try:
            message_id, index, count = self._unpack_header(attachment)
        except ProtocolError:
            return chunk  # not a fragment header: a whole frame with someone's attachment
        self.fragments += 1
        reassembler = self._reassembler
        evicted = reassembler.evicted
        try:
            frame = reassembler.add((key, message_id), index, count, chunk)
        except ProtocolError:  # a fragment no frame within the limit has
            self.rejected += 1
            return None
        finally:
            self.incomplete += reassembler.evicted - evicted
        if frame is None:
            partial = self._reassembler.get((key, message_id))
            if partial is not None:
                partial.last = time.monotonic()
        return frame

    def _drain(self) -> None:
        self._scheduled = False
        if self._error is not None or self._file.closed:
            self._pending.clear()
            return
        try:
            self._write(BATCH)
        except RecordingError as err:
            self._fail(err)
            return
        if self._pending:
            self._scheduled = True
            self._loop.call_soon(self._drain)
        if self._waiters:
            self._wake()

    def _write(self, limit: int | None) -> None:
        pending = self._pending
        write = self._file.write
        on_written = self.on_written
        n = len(pending) if limit is None else min(limit, len(pending))
        for _ in range(n):
            log_time, key, frame = pending.popleft()
            try:
                env = decode(frame)
            except ProtocolError:
                self.rejected += 1
                continue
            if isinstance(env.message, MissionStart):
                ident = (env.sender, env.seq, env.stamp_ns)
                if ident in self._starts:  # heard live and fetched: one frame received
                    self.received -= 1
                    continue
                self._starts.add(ident)
                self._fetch_mission()
            write(key, env.kind, log_time, env.stamp_ns, env.seq, frame)
            self.written += 1
            if on_written is not None:
                on_written(key, env)

    def _tick(self) -> None:
        """Every `flush_interval`: close the chunk in progress, give up stale fragments."""
        if self._closed or self._error is not None:
            return
        try:
            self._file.flush()
        except RecordingError as err:
            self._fail(err)
            return
        if len(self._reassembler):
            horizon = time.monotonic() - self._fragment_timeout
            # A Reassembler is no dict (it has no __iter__): keys() is a list, safe to pop from.
            for key in self._reassembler.keys():  # noqa: SIM118
                partial = self._reassembler.get(key)
                if partial is not None and partial.last < horizon:
                    self._reassembler.pop(key)
                    self.incomplete += 1
        self._timer = self._loop.call_later(self._flush_interval, self._tick)

    def _fail(self, err: RecordingError) -> None:
        log.error("recording stopped: %s", err)
        self._error = err
        if self._bridge_final is None:
            self._bridge_final = self.bridge_dropped
        self._pending.clear()
        self._session.remove_receiver(self.keys, self)
        self._timer.cancel()
        self._file.abort()
        if not self._failure.done():
            self._failure.set_result(err)
        for _, future in self._waiters:
            if not future.done():
                future.set_exception(err)
        self._waiters.clear()

    def _wake(self) -> None:
        keep = []
        for count, future in self._waiters:
            if future.done():
                continue
            if self.received >= count and not self._pending:
                future.set_result(None)
            else:
                keep.append((count, future))
        self._waiters = keep

    # -- what was sent before the recorder listened ---------------------------------------------

    def _fetch_mission(self) -> asyncio.Task | None:
        """Ask for the mission (`qswarm/<s>/coordinator/mission`) unless it is stored or
        being asked for; the task stores it as the `mission` metadata record."""
        if self.mission is not None or self._closed or self._error is not None:
            return None
        if self._mission_task is None or self._mission_task.done():
            self._mission_task = self._loop.create_task(self._store_mission())
        return self._mission_task

    async def _store_mission(self) -> None:
        try:
            replies = await self._session.get(keys.mission_key(self._session.swarm),
                                              timeout=QUERY_TIMEOUT_S)
        except TransportError:  # the session closed meanwhile
            return
        for payload in replies:
            entries = mission_entries(payload)
            if entries is None or self.mission is not None:
                continue
            if self._closed or self._error is not None or self._file.closed:
                return
            try:
                self._file.add_metadata(MISSION_METADATA_NAME, entries)
            except RecordingError as err:
                self._fail(err)
                return
            self.mission = entries
            return

    async def catch_up(self) -> int:
        """Fetch from the swarm's coordinator what it sent before this recorder listened:
        its MissionStart frame, byte for byte (`qswarm/<s>/coordinator/start`), written on
        the `global` key as if received now unless it was heard live, and the mission it
        announced (the `mission` metadata record). Call it once subscribed, so that a
        MissionStart sent meanwhile is heard live; returns the frames fetched (0 before the
        mission has started: it then comes live)."""
        import zenoh

        swarm = self._session.swarm
        key = keys.global_key(swarm)
        fetched = 0
        if zenoh.KeyExpr(self.keys).intersects(zenoh.KeyExpr(key)):
            for frame in await self._session.get(keys.mission_start_key(swarm),
                                                 timeout=QUERY_TIMEOUT_S):
                if not self._closed:
                    self.on_payload(key, frame, None)
                    fetched += 1
        task = self._fetch_mission()
        if task is not None:
            await asyncio.shield(task)
        return fetched

    async def _stop_fetching(self) -> None:
        task = self._mission_task
        if task is not None and not task.done():
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)

    # -- public -------------------------------------------------------------------------------

    @property
    def error(self) -> RecordingError | None:
        """The write error that stopped the recording, if any."""
        return self._error

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def bridge_dropped(self) -> int:
        """Samples the session dropped while recording (its loop fell too far behind);
        frozen when the recording stops."""
        if self._bridge_final is not None:
            return self._bridge_final
        return self._session.bridge_dropped - self._bridge_start

    async def wait_received(self, count: int, *, timeout: float) -> None:
        """Wait until `count` frames were received and everything received is written.

        Raises TimeoutError after `timeout` seconds, RecordingError if writing failed.
        """
        if self._error is not None:
            raise self._error
        future = self._loop.create_future()
        self._waiters.append((count, future))
        self._wake()
        async with asyncio.timeout(timeout):
            await future

    def add_metadata(self, name: str, entries: dict[str, str]) -> None:
        """Write the metadata record `name` (entries as strings) when the file is finished
        (a later call with the same name replaces it)."""
        self._extra[name] = dict(entries)

    async def wait_failure(self) -> RecordingError:
        """Return the RecordingError once writing fails (never returns otherwise)."""
        return await asyncio.shield(self._failure)

    def stats(self) -> dict[str, str]:
        """The counters as strings (the `qswarm.recorder` metadata record)."""
        return {
            "received": str(self.received),
            "written": str(self.written),
            "rejected": str(self.rejected),
            "refused": str(sum(self.refused.values())),
            "refused_by_cause": json.dumps(dict(sorted(self.refused.items()))),
            "fragments": str(self.fragments),
            "incomplete": str(self.incomplete + len(self._reassembler)),
            "bridge_dropped": str(self.bridge_dropped),
            "start_time_ns": str(self.started_ns),
            "stop_time_ns": str(time.time_ns()),
        }

    async def aclose(self) -> Path:
        """Stop, write what is buffered, finish the file and rename it to its final name.

        Idempotent; returns the final path. Raises RecordingError if writing failed (now or
        earlier); nothing is then left under the final name.
        """
        if self._result is not None:
            return self._result
        if self._error is not None:
            raise self._error
        if not self._closed:
            self._closed = True
            await asyncio.sleep(0)  # samples already handed to the loop reach us first
            self._session.remove_receiver(self.keys, self)
            self._timer.cancel()
            self._bridge_final = self.bridge_dropped
            await self._stop_fetching()
        try:
            self._write(None)
            self._result = self._file.finish(self.stats(), extra=self._extra)
        except RecordingError as err:
            self._fail(err)
            raise
        if self._waiters:
            self._wake()
        return self._result

    async def discard(self) -> None:
        """Stop and delete the unfinished file: nothing is left, under either name."""
        if self._result is not None or (self._closed and self._file.closed):
            return
        if not self._closed:
            self._closed = True
            self._session.remove_receiver(self.keys, self)
            self._timer.cancel()
        await self._stop_fetching()
        self._pending.clear()
        self._file.abort()
        self._file.part.unlink(missing_ok=True)

    async def __aenter__(self) -> Recorder:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()


def _run_metadata(session: SwarmSession, keyexpr: str, started_ns: int) -> dict[str, str]:
    from qswarm_net import __version__
    from qswarm_net.provenance import provenance

    started = datetime.datetime.fromtimestamp(started_ns / 1e9, tz=datetime.UTC)
    return {
        **provenance(),
        "swarm": session.swarm,
        "keys": keyexpr,
        "recorder": f"qswarm-net {__version__}",
        "protocol_version": str(PROTOCOL_VERSION),
        "start_time": started.isoformat(timespec="milliseconds"),
        "recorder_pid": str(os.getpid()),
    }


async def start_recorder(
    session: SwarmSession,
    path: str | os.PathLike[str],
    *,
    keys: str | None = None,
    metadata: dict[str, str] | None = None,
    overwrite: bool = False,
    chunk_size: int = CHUNK_SIZE,
    flush_interval: float = FLUSH_INTERVAL_S,
) -> Recorder:
    """Record `session`'s traffic on `keys` (default `qswarm/<swarm>/**`) to the MCAP `path`.

    `metadata` (the run's configuration: profile, strategy, seed, version, ...) goes into the
    `qswarm` metadata record, after the recorder's own entries (swarm, keys, start_time, ...).
    The file is `.NAME.part` until `aclose()`. chunk_size: bytes, flush_interval: seconds;
    together they bound what a crash can lose. Raises RecordingError if the file cannot be
    created (missing folder, no permission, an existing file without `overwrite`),
    ConfigError for a bad key expression or option.
    """
    keyexpr = check_keys(keys) if keys is not None else keys_pattern(session)
    if chunk_size < 1024:
        raise ConfigError("chunk_size", f"{chunk_size!r} must be at least 1024 bytes")
    if not flush_interval > 0:
        raise ConfigError("flush_interval", f"{flush_interval!r} must be > 0 seconds")
    started_ns = time.time_ns()
    entries = _run_metadata(session, keyexpr, started_ns)
    for name, value in (metadata or {}).items():
        entries[str(name)] = str(value)
    file = McapFile(path, metadata=entries, overwrite=overwrite, chunk_size=chunk_size)
    try:
        recorder = Recorder(session, file, keyexpr, flush_interval=flush_interval)
    except BaseException:
        file.abort()
        file.part.unlink(missing_ok=True)
        raise
    recorder.started_ns = started_ns
    return recorder


def mission_entries(payload: bytes) -> dict[str, str] | None:
    """The `mission` metadata record of a mission announcement (the JSON object that
    `qswarm/<s>/coordinator/mission` answers): each entry as a string, objects as JSON;
    None for a payload that is no such object."""
    try:
        data = json.loads(payload)
    except ValueError:
        return None
    if not isinstance(data, dict) or "mission" not in data:
        return None
    return {str(name): value if isinstance(value, str) else json.dumps(value, sort_keys=True)
            for name, value in data.items()}


def keys_pattern(session: Any) -> str:
    """The default key expression of a recording: all of the session's swarm."""
    return keys.swarm_pattern(session.swarm)
