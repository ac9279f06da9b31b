"""What the live verbs (`nodes`, `echo`, `hz`, `bw`, `state`, `pub`) share.

A session opened from zenoh's own flags and retried until `--connect-timeout`; a tap that
copies samples off Zenoh's threads and reassembles link fragments; and the JSON form of
decoded messages (vectors as lists, complex numbers as [re, im]).

In a secure swarm (`--secure`) the tap and the queries check every frame's tag with the
keys of the node they act as (the observer: every signature, MACs taken unchecked), and
drop those whose tag does not hold, counted by cause (`Tap.refused`, `refused_note`).
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import re
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from typing import Any

from qswarm_net.errors import ConfigError, ExitCode, ProtocolError, TransportError

DEFAULT_CONNECT_TIMEOUT_S = 10.0
RETRY_INTERVAL_S = 0.1
QUEUE_CAPACITY = 65_536
"""Most samples a Tap holds for its reader; more are dropped and counted."""
FRAGMENT_TIMEOUT_S = 30.0
"""Wall seconds after which an incomplete fragmented message is given up."""

_RUST_LOCATION = re.compile(r"\s*\bat /\S+?\.rs:\d+\.?")


class UnreachableError(TransportError):
    """No Zenoh session could be opened, or nothing answered, within the time allowed."""

    exit_code = ExitCode.UNREACHABLE


def zenoh_reason(err: BaseException) -> str:
    """Zenoh's error text without the Rust source locations it carries, on one line."""
    text = _RUST_LOCATION.sub("", str(err))
    return " ".join(text.split())


# -- flags and sessions -------------------------------------------------------------------


def add_connect_timeout(parser: argparse.ArgumentParser) -> None:
    """`--connect-timeout S`: how long to retry a connection that is refused."""
    parser.add_argument("--connect-timeout", type=float, default=DEFAULT_CONNECT_TIMEOUT_S,
                        metavar="S",
                        help="retry the connection for S seconds before giving up "
                             f"(default {DEFAULT_CONNECT_TIMEOUT_S:g})")


def add_live_arguments(parser: argparse.ArgumentParser, *, json_flag: bool = True) -> None:
    """Zenoh's flags, `--secure`/`--as`, `--connect-timeout` and (by default) `--json`."""
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    add_zenoh_arguments(parser)
    add_secure_flags(parser, node="observer")
    add_connect_timeout(parser)
    if json_flag:
        from qswarm_net.cli._flags import add_json_flag

        add_json_flag(parser, "what it shows", lines=True)


def check_seconds(name: str, value: float | None, *, zero: bool = False) -> None:
    """Raise ConfigError(--name) unless `value` is None or a finite number of seconds > 0
    (>= 0 with `zero`)."""
    from qswarm_net.checks import check_number

    if value is not None:
        check_number(name.replace("_", "-"), value, lo=0.0, lo_open=not zero,
                     what="number of seconds")


def live_config(args: argparse.Namespace) -> Any:  # -> SessionConfig
    """The SessionConfig of a live verb (and of `record`): a client of `QSWARM_CONNECT`, else
    of `qswarm run`'s default endpoint, unless the flags say otherwise; the swarm of
    `--swarm`, else `QSWARM_SWARM`, else `default`."""
    from qswarm_net.cli._secure import session_from_args

    check_seconds("connect_timeout", args.connect_timeout, zero=True)
    return session_from_args(args, embedded=False)


def fail_fast(config: Any) -> Any:
    """The same config, with Zenoh told to give up at once on a refused connection (the
    caller retries), instead of retrying on its own threads or waiting forever."""
    extra = (("connect/exit_on_failure", "true"), ("connect/timeout_ms", "0"))
    return replace(config, extra=(*config.extra, *extra))


def _unreachable(config: Any, timeout: float, reason: str) -> UnreachableError:
    if "Unable to connect" in reason or "Connection refused" in reason:
        reason = "nothing accepts connections there; is `qswarm run` listening on it?"
    if config.connect:
        what = f"reach {', '.join(config.connect)}"
    elif config.listen:
        what = f"listen on {', '.join(config.listen)}"
    else:
        what = f"open the Zenoh session of {config.config_file}"
    return UnreachableError(f"cannot {what} within {timeout:g} s: {reason}")


def open_zenoh(config: Any, timeout: float) -> Any:  # -> zenoh.Session
    """A `zenoh.Session` for `config`, retried every 0.1 s for `timeout` seconds.

    Raises UnreachableError (one line, no Rust source path) when it never opens.
    """
    import zenoh

    deadline = time.monotonic() + timeout
    fast = fail_fast(config)
    while True:
        try:
            return zenoh.open(fast.to_zenoh())
        except zenoh.ZError as err:
            reason = zenoh_reason(err)
        if time.monotonic() >= deadline:
            raise _unreachable(config, timeout, reason)
        time.sleep(RETRY_INTERVAL_S)


def no_coordinator(config: Any, timeout: float, seen: list[str]) -> UnreachableError:
    """The error of an observer that found no coordinator of its swarm: it names the swarms
    that it did see there."""
    from qswarm_net.transport import SWARM_ENV

    where = ", ".join(config.connect or config.listen) or str(config.config_file)
    others = [name for name in seen if name != config.swarm]
    if others:
        tail = (f"; swarms seen there: {', '.join(others)} (name one with --swarm or "
                f"{SWARM_ENV})")
    else:
        tail = "; no swarm seen there (is `qswarm run` running?)"
    return UnreachableError(f"no coordinator of swarm {config.swarm!r} at {where} within "
                            f"{timeout:g} s{tail}")


def require_coordinator(zsession: Any, config: Any, timeout: float) -> set[str]:
    """Return once the coordinator of `config.swarm` is alive (its liveliness token, existing
    or declared within `timeout` s); else raise `no_coordinator`'s UnreachableError.

    Returns the swarm's liveliness keys alive now, as a set that a subscriber keeps up to
    date (a query of this client session can miss a token its own subscriber heard)."""
    import threading

    import zenoh

    from protocol import keys
    from qswarm_net.transport import query_live_swarms, query_live_tokens

    key = keys.alive_coordinator_key(config.swarm)
    alive = threading.Event()
    live: set[str] = set()

    def on_token(sample: Any) -> None:
        token = str(sample.key_expr)
        if sample.kind == zenoh.SampleKind.PUT:
            live.add(token)
            if token == key:
                alive.set()
        else:
            live.discard(token)

    # Not undeclared: undeclaring it here hid the token from a later liveliness query of
    # this client session (zenoh 1.10); a callback subscriber goes with the session.
    zsession.liveliness().declare_subscriber(
        keys.alive_pattern(config.swarm), zenoh.handlers.Callback(on_token, indirect=False),
        history=True)
    if alive.wait(timeout) or query_live_tokens(zsession, key):
        return live
    raise no_coordinator(config, timeout, query_live_swarms(zsession))


def query(zsession: Any, selector: str, *, timeout: float, auth: Any = None,
          refused: Any = None) -> list[bytes]:
    """The payloads of the replies to a query on `selector`. With `auth` (a secure swarm's
    `FrameAuth`) the query carries a fresh nonce and only replies tagged over it by the
    node their key names are kept, the others counted by cause in the Counter `refused`."""
    import secrets

    if auth is None:
        return [r.ok.payload.to_bytes() for r in zsession.get(selector, timeout=timeout)
                if r.ok is not None]
    import zenoh

    from qswarm_net.transport import NONCE_BYTES

    nonce = secrets.token_bytes(NONCE_BYTES)
    out = []
    for reply in zsession.get(selector, timeout=timeout, attachment=nonce,
                              consolidation=zenoh.ConsolidationMode.NONE):
        ok = reply.ok
        if ok is None:
            continue
        payload, attachment = ok.payload.to_bytes(), ok.attachment
        verdict = auth.check_reply(str(ok.key_expr), payload,
                                   None if attachment is None else attachment.to_bytes(), nonce)
        if type(verdict) is str:
            if refused is not None:
                refused[verdict] += 1
            continue
        out.append(payload)
    return out


def refused_note(refused: Any) -> str | None:
    """One line naming the frames refused for their tags, by cause (None if none)."""
    if not refused:
        return None
    causes = ", ".join(f"{cause} {n}" for cause, n in sorted(refused.items()))
    return f"{sum(refused.values())} frames refused for their tags ({causes})"


def mission_start_frames(zsession: Any, swarm: str, *, timeout: float = 2.0,
                         auth: Any = None, refused: Any = None) -> list[bytes]:
    """The MissionStart frame(s) the swarm's coordinator sent, as it keeps them for those
    who come later (`qswarm/<s>/coordinator/start`); empty before the mission starts."""
    from protocol import keys

    return query(zsession, keys.mission_start_key(swarm), timeout=timeout, auth=auth,
                 refused=refused)


def open_session_retrying(config: Any, timeout: float) -> Any:
    """`async with open_session_retrying(config, timeout) as session:` — `open_session`,
    retried every 0.1 s for `timeout` seconds; UnreachableError when it never opens."""
    import asyncio
    from contextlib import AsyncExitStack, asynccontextmanager

    from qswarm_net.transport import open_session

    @asynccontextmanager
    async def opened():
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        fast = fail_fast(config)
        async with AsyncExitStack() as stack:
            while True:
                try:
                    session = await stack.enter_async_context(open_session(fast))
                    break
                except TransportError as err:
                    if loop.time() >= deadline:
                        raise _unreachable(config, timeout, zenoh_reason(err)) from None
                await asyncio.sleep(RETRY_INTERVAL_S)
            yield session

    return opened()


# -- what to listen to --------------------------------------------------------------------


def topic_keyexpr(swarm: str, topic: str) -> str:
    """The key expression of a FAMILY name (`status`, `update`, `global`, ...) or of a key
    expression given as is; ConfigError("topic", ...) for neither."""
    import zenoh

    from protocol import Family, keys

    if topic in {f.value for f in Family}:
        return keys.family_pattern(swarm, topic)
    try:
        return str(zenoh.KeyExpr(topic))
    except (zenoh.ZError, TypeError, ValueError) as err:
        families = ", ".join(f.value for f in Family)
        raise ConfigError("topic", f"{topic!r} is neither a family ({families}) nor a Zenoh key "
                                   f"expression ({zenoh_reason(err)})") from None


_INJECTED: Any = object()
"""The attachment of an injected frame (checked already, as a query's reply)."""


@dataclass(frozen=True, slots=True)
class Frame:
    """One whole frame off the wire: received at `t` (monotonic s), `samples` Zenoh samples
    (more than one when it came in fragments), `wire_bytes` their payload bytes."""

    t: float
    key: str
    data: bytes
    samples: int
    wire_bytes: int


class Tap:
    """A Zenoh subscriber whose samples are copied into a queue on Zenoh's thread and
    read back, reassembled, on the caller's thread (`frames`). With `auth` (a secure
    swarm's `FrameAuth`), each sample's tag is checked first (a replay window of its own,
    taking the short MACs of small-frame links too); refused samples are counted by cause
    in `refused` and dropped."""

    def __init__(self, zsession: Any, keyexpr: str, *, auth: Any = None) -> None:
        from collections import Counter

        import zenoh

        from qswarm_net.links import Reassembler, unpack_header

        self._unpack_header = unpack_header
        self._reassembler = Reassembler()
        self._fragments: dict[Any, tuple[int, int]] = {}  # key -> (samples, bytes) so far
        self._queue: queue.SimpleQueue[tuple[float, str, bytes, bytes | None]] = (
            queue.SimpleQueue())
        self.fragments = 0
        self.incomplete = 0
        self.dropped = 0  # samples dropped because the reader fell QUEUE_CAPACITY behind
        self.auth = auth
        self.refused: Counter = Counter()
        self._window = None if auth is None else auth.window(short=True)
        samples = self._queue

        def on_sample(sample: Any) -> None:
            if samples.qsize() >= QUEUE_CAPACITY:  # never block Zenoh, never grow unbounded
                self.dropped += 1
                return
            attachment = sample.attachment
            samples.put((time.monotonic(), str(sample.key_expr), sample.payload.to_bytes(),
                         None if attachment is None else attachment.to_bytes()))

        self._subscriber = zsession.declare_subscriber(
            keyexpr, zenoh.handlers.Callback(on_sample, indirect=False))

    def close(self) -> None:
        self._subscriber.undeclare()

    def inject(self, key: str, payload: bytes) -> None:
        """Read `payload` as if it had come on `key` now (a frame fetched by a query, whose
        reply was checked already)."""
        self._queue.put((time.monotonic(), key, payload, _INJECTED))

    def frames(self, deadline: float | None = None) -> Iterator[Frame]:
        """Frames as they come, until the monotonic `deadline` (forever without)."""
        while True:
            wait = None if deadline is None else deadline - time.monotonic()
            if wait is not None and wait <= 0:
                return
            try:
                # A bounded wait keeps Ctrl-C responsive.
                t, key, payload, attachment = self._queue.get(
                    timeout=0.2 if wait is None else min(wait, 0.2))
            except queue.Empty:
                continue
            frame = self._whole(t, key, payload, attachment)
            if frame is not None:
                yield frame

    def _whole(self, t: float, key: str, payload: bytes, attachment: bytes | None
               ) -> Frame | None:
        if self._window is not None and attachment is not _INJECTED:
            verdict = self._window.admit(key, payload, attachment)
            if type(verdict) is str:
                self.refused[verdict] += 1
                return None
            attachment = verdict[0]
        if attachment is None or attachment is _INJECTED:
            return Frame(t, key, payload, 1, len(payload))
        try:
            message_id, index, count = self._unpack_header(attachment)
        except ProtocolError:
            return Frame(t, key, payload, 1, len(payload))  # someone else's attachment
        self.fragments += 1
        self._expire(t)
        ident = (key, message_id)
        samples, size = self._fragments.get(ident, (0, 0))
        self._fragments[ident] = (samples + 1, size + len(payload))
        data = self._reassembler.add(ident, index, count, payload)
        if data is None:
            partial = self._reassembler.get(ident)
            if partial is not None:
                partial.last = t
            return None
        samples, size = self._fragments.pop(ident)
        return Frame(t, key, data, samples, size)

    def _expire(self, now: float) -> None:
        horizon = now - FRAGMENT_TIMEOUT_S
        for ident in self._reassembler.keys():  # noqa: SIM118 (a list: safe to pop from)
            partial = self._reassembler.get(ident)
            if partial is not None and partial.last < horizon:
                self._reassembler.pop(ident)
                self._fragments.pop(ident, None)
                self.incomplete += 1


# -- messages as JSON ---------------------------------------------------------------------


def json_value(value: Any) -> Any:
    """A field value as JSON: enums as their code, vectors as lists, complex as [re, im],
    bytes (map cells) as a list of int8."""
    import enum

    import numpy as np

    if isinstance(value, enum.Enum):
        return int(value.value) if isinstance(value.value, int) else value.value
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "c":
            return np.stack([value.real, value.imag], axis=-1).tolist()
        return value.tolist()
    if isinstance(value, bytes):
        return np.frombuffer(value, dtype=np.int8).tolist()
    if isinstance(value, complex):
        return [value.real, value.imag]
    return value


def message_fields(message: Any) -> dict[str, Any]:
    """The message's fields in wire order, as JSON values."""
    from qswarm_net.cli._interface import field_names

    return {name: json_value(getattr(message, name)) for name in field_names(type(message))}


def envelope_json(key: str, env: Any) -> dict[str, Any]:
    """The JSON object `echo --json` prints for one decoded frame."""
    return {
        "key": key,
        "kind": type(env.message).__name__,
        "kind_code": env.kind,
        "sender": env.sender,
        "seq": env.seq,
        "stamp_ns": env.stamp_ns,
        "message": message_fields(env.message),
    }


def print_json(obj: Any) -> None:
    """One JSON object on one line of standard output, flushed (for pipes)."""
    print_line(json.dumps(obj, separators=(",", ":")))


def print_line(text: str) -> None:
    """A line on standard output, flushed; exits quietly when the reader has gone (`| head`)."""
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the flush at exit does not fail again
        raise SystemExit(ExitCode.OK) from None


class JsonLines:
    """Where a live verb's output goes: with `--json`, JSON lines on standard output in
    place of the text; with `--json FILE`, JSON lines to FILE (overwritten) and the text
    on standard output; without, the text alone. `close()` when done."""

    def __init__(self, target: str | None) -> None:
        self.target = target
        self._file = None
        if target is not None and target != "-":
            try:
                self._file = open(target, "w", encoding="utf-8")  # noqa: SIM115
            except OSError as err:
                raise ConfigError("json", f"cannot write {target}: {err.strerror}") from None

    @property
    def text(self) -> bool:
        """Whether the text form is shown (standard output is not the JSON's)."""
        return self.target != "-"

    def emit(self, obj: Any, text: str | Callable[[], str] | None = None) -> None:
        """`obj` as a JSON line where `--json` says, and `text` (or `text()`) on standard
        output unless the JSON has it."""
        if self.target == "-":
            print_json(obj)
        elif self._file is not None:
            self._file.write(json.dumps(obj, separators=(",", ":")) + "\n")
            self._file.flush()
        if self.text and text is not None:
            print_line(text() if callable(text) else text)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
