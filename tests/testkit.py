"""What several test files share: waits and checks, the `qswarm` command as a subprocess,
a message collector, a virtual-clock runner, seeded random states, free ports. The benches
under bench/ use it too (they put this folder on sys.path).

pyproject.toml puts this folder on the pytest pythonpath, so a test file imports them with
`from testkit import ...`. tests/unit/test_test_helpers.py fails when a test file defines
one of these again.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import socket
import struct
import subprocess
import threading
from collections.abc import AsyncIterator, Callable, Coroutine, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.reader import make_reader

from qswarm_net.swarm import qswarm_command

__all__ = ["Collector", "McapContents", "check_png", "collect", "free_port", "process",
           "put_matched", "qswarm_process", "qswarm_process_async", "random_rho",
           "random_states", "read_mcap", "run_qswarm", "run_virtual", "stop_process",
           "validate_schema", "wait_matching"]

TIMEOUT = 90.0
"""Seconds a `qswarm` subprocess may take unless a test says otherwise."""


def put_matched(session: Any, key: str, payload: bytes, timeout: float = 10.0, *,
                attachment: bytes | None = None) -> None:
    """Put `payload` on `key` from the raw `zenoh.Session` once it knows a subscriber of
    `key` exists: else Zenoh would not send the put at all, and a test that a router
    drops it would prove nothing. Blocking (call it off the event loop)."""
    import time

    publisher = session.declare_publisher(key)
    deadline = time.monotonic() + timeout
    while not publisher.matching_status.matching:
        assert time.monotonic() < deadline, f"no subscriber of {key} known"
        time.sleep(0.01)
    publisher.put(payload, attachment=attachment)
    publisher.undeclare()


async def wait_matching(session: Any, key: str, timeout: float = 10.0, *,
                        queryable: bool = False) -> None:
    """Wait until a subscriber elsewhere (another session or process) matches `key`
    (`queryable`: a queryable, for a query on `key`).

    That is, until its declaration has arrived, so that what is published on `key` next
    reaches it (or a query on `key` reaches it). `session` is a SwarmSession. Raises
    TimeoutError after `timeout` s.
    """
    loop = asyncio.get_running_loop()
    seen = asyncio.Event()
    z = session.zenoh
    pub = z.declare_querier(key) if queryable else z.declare_publisher(key)
    listener = pub.declare_matching_listener(
        lambda status: status.matching and loop.call_soon_threadsafe(seen.set))
    try:
        if not pub.matching_status.matching:
            await asyncio.wait_for(seen.wait(), timeout)
    finally:
        listener.undeclare()
        pub.undeclare()


class McapContents(NamedTuple):
    """An MCAP file as the mcap library reads it."""

    records: list[tuple[Any, Any, Any]]
    """(schema, channel, message) in file order."""
    metadata: dict[str, dict[str, str]]
    """The metadata records, by name."""
    summary: Any
    """The summary section (statistics, chunk indexes)."""


def read_mcap(path: str | Path) -> McapContents:
    """Read `path` with the mcap library's own reader, every CRC checked."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        records = list(reader.iter_messages(log_time_order=False))
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return McapContents(records, metadata, summary)


def check_png(path: Path) -> None:
    """A PNG file (signature, IHDR over 100 x 100) whose pixels are not one colour."""
    from matplotlib.image import imread

    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 100 and height > 100
    pixels = imread(path)
    assert pixels.shape[:2] == (height, width)
    # each pixel's channels as bytes packed into one integer: a 1-D unique, far cheaper
    # than unique rows of floats
    channels = np.round(pixels.reshape(-1, pixels.shape[-1]) * 255).astype(np.uint64)
    packed = channels @ (np.uint64(256) ** np.arange(channels.shape[1], dtype=np.uint64))
    assert len(np.unique(packed)) > 20
    assert float(pixels[..., :3].var()) > 1e-3


SCHEMAS = Path(__file__).resolve().parents[1] / "docs" / "schemas"


def validate_schema(data: Any, name: str) -> None:
    """Check `data` against the published JSON Schema docs/schemas/`name` (itself checked
    as a Draft 2020-12 schema); raises jsonschema's ValidationError."""
    import json

    import jsonschema

    schema = json.loads((SCHEMAS / name).read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(data)


def stop_process(proc: subprocess.Popen, *, grace: float = 30.0) -> None:
    """Stop a child as a user would (SIGINT), by its pid; SIGKILL after `grace` seconds."""
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def run_qswarm(*args: str, timeout: float = TIMEOUT,
               **options: Any) -> subprocess.CompletedProcess[str]:
    """`qswarm <args>` with this interpreter, as a user runs it: its output captured as text,
    its exit code not checked. `options` go to `subprocess.run` (cwd, env, ...).

    Raises subprocess.TimeoutExpired (the child killed) after `timeout` seconds.
    """
    return subprocess.run(qswarm_command(*args), capture_output=True, text=True,
                          timeout=timeout, check=False, **options)


async def clean_run(folder: Path, *mission: str, robots: int = 3) -> dict:
    """`qswarm run --robots N <mission> --json` in one process without security: the
    result a secured or attacked swarm of the same mission is matched against."""
    import json

    out = folder / "clean.json"
    proc = await asyncio.to_thread(run_qswarm, "run", "--robots", str(robots), *mission,
                                   "--quiet", "--json", str(out), timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(out.read_text())


@contextlib.contextmanager
def process(argv: Sequence[str], *, grace: float = 30.0,
            **options: Any) -> Iterator[subprocess.Popen]:
    """A child running `argv` (text streams) for the block; `options` go to `Popen`
    (stdin, stdout, stderr, env, ...). At the end it is stopped by its pid if it still runs
    (`stop_process`: SIGINT, SIGKILL after `grace` seconds) and its pipes are closed."""
    proc = subprocess.Popen(list(argv), text=True, **options)
    try:
        yield proc
    finally:
        stop_process(proc, grace=grace)
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


def qswarm_process(*args: str, grace: float = 30.0,
                   **options: Any) -> contextlib.AbstractContextManager[subprocess.Popen]:
    """`qswarm <args>` running for a `with` block: `process` of the `qswarm` command."""
    return process(qswarm_command(*args), grace=grace, **options)


@contextlib.asynccontextmanager
async def qswarm_process_async(*args: str, grace: float = 30.0,
                               **options: Any) -> AsyncIterator[asyncio.subprocess.Process]:
    """`qswarm <args>` as an asyncio subprocess for an `async with` block, its stderr piped
    unless `options` say otherwise (they go to `create_subprocess_exec`). At the end it is
    stopped by its pid if it still runs: SIGINT, SIGKILL after `grace` seconds."""
    options.setdefault("stderr", asyncio.subprocess.PIPE)
    proc = await asyncio.create_subprocess_exec(*qswarm_command(*args), **options)
    try:
        yield proc
    finally:
        if proc.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGINT)
            try:
                await asyncio.wait_for(proc.wait(), grace)
            except TimeoutError:
                proc.kill()
                await proc.wait()


class Collector:
    """A handler that keeps what it is called with, from any thread, and lets a test wait
    until enough has come: on the event loop (`wait`, `wait_for`, `wait_until`) or, in a
    test without one, blocking (`block_until`).

    Hand it where a callback goes: a subscription's `(env, key)`, a bridge's `(item)`, a
    raw Zenoh subscriber's `(sample)`, or as a session receiver (`on_payload(key, payload,
    attachment)`). `items` holds `keep(*args)` of each call (default: its first argument),
    `calls` all its arguments, `threads` the thread it ran on.
    """

    def __init__(self, keep: Callable[..., Any] | None = None) -> None:
        self.items: list = []
        self.calls: list[tuple] = []
        self.threads: list[threading.Thread] = []
        self.sub: Any = None
        """The subscription that feeds it, when `collect` made it."""
        self._keep = keep if keep is not None else (lambda *args: args[0])
        try:
            self._loop: asyncio.AbstractEventLoop | None = asyncio.get_running_loop()
        except RuntimeError:
            self._loop = None
        self._loop_thread = threading.get_ident()
        self._cond = threading.Condition()
        self._more = asyncio.Event()

    def __call__(self, *args: Any) -> None:
        with self._cond:
            self.calls.append(args)
            self.items.append(self._keep(*args))
            self.threads.append(threading.current_thread())
            self._cond.notify_all()
        if self._loop is None:
            return
        if threading.get_ident() == self._loop_thread:
            self._more.set()
        else:
            with contextlib.suppress(RuntimeError):  # the loop closed: nobody waits any more
                self._loop.call_soon_threadsafe(self._more.set)

    def on_payload(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        self(key, payload, attachment)

    def matching(self, pred: Callable[[Any], bool]) -> list:
        """The items for which `pred` is true, in arrival order."""
        return [item for item in self.items if pred(item)]

    async def wait_until(self, condition: Callable[[list], Any], timeout: float = 5.0) -> list:
        """Wait until `condition(items)` is true; the items. TimeoutError after `timeout` s.
        Only for a collector made on the running event loop."""
        assert self._loop is asyncio.get_running_loop(), "made outside this event loop"
        async with asyncio.timeout(timeout):
            while not condition(self.items):
                self._more.clear()
                await self._more.wait()
        return self.items

    async def wait(self, count: int = 1, timeout: float = 5.0) -> list:
        """Wait until `count` items have come; all the items (TimeoutError after `timeout`)."""
        return await self.wait_until(lambda items: len(items) >= count, timeout)

    async def wait_for(self, pred: Callable[[Any], bool], count: int = 1,
                       timeout: float = 5.0) -> list:
        """Wait until `count` items match `pred`; the matching ones (TimeoutError after
        `timeout`)."""
        await self.wait_until(lambda items: len(self.matching(pred)) >= count, timeout)
        return self.matching(pred)

    def block_until(self, condition: Callable[[list], Any], timeout: float = 5.0) -> list:
        """Block this thread until `condition(items)` is true; the items. TimeoutError
        after `timeout` s. Never on the event loop: it would stall it."""
        with self._cond:
            if not self._cond.wait_for(lambda: condition(self.items), timeout):
                raise TimeoutError(f"not within {timeout:g} s; got {self.items!r}")
            return self.items


def collect(bus: Any, keyexpr: str, kinds: Any = None, *,
            keep: Callable[..., Any] | None = None, **options: Any) -> Collector:
    """A `Collector` (`keep`: what it keeps of a call) subscribed on `bus` to `keyexpr`
    (`kinds`, `options`: as `bus.subscribe`); the subscription is its `sub`. Call it on the
    event loop."""
    collector = Collector(keep)
    collector.sub = bus.subscribe(keyexpr, collector, kinds=kinds, **options)
    return collector


def run_virtual(coro: Coroutine[Any, Any, Any]) -> Any:
    """Run `coro` on a loop whose clock jumps to the next timer (modelled time); its result."""
    from qswarm_net.links import VirtualClockLoop

    with asyncio.Runner(loop_factory=VirtualClockLoop) as runner:
        return runner.run(coro)


def _rng(rng: np.random.Generator | int) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def random_rho(rng: np.random.Generator | int, d: int, rank: int | None = None, *,
               uneven: bool = False) -> np.ndarray:
    """A random d x d density matrix X X^dag / Tr of rank `rank` (default d), built without
    the code under test; `uneven` scales X's columns by u^2 (u uniform) for uneven spectra.
    `rng` is a generator, or a seed for a fresh one."""
    rng = _rng(rng)
    k = rank or d
    x = rng.normal(size=(d, k)) + 1j * rng.normal(size=(d, k))
    if uneven:
        x *= rng.random(k) ** 2
    rho = x @ x.conj().T
    return rho / np.trace(rho).real


def random_states(rng: np.random.Generator | int, n: int, d: int, *,
                  normalised: bool = True) -> np.ndarray:
    """n random complex states of dimension d, shape (n, d): each of norm 1 unless not
    `normalised` (then Gaussian amplitudes as drawn). `rng` is a generator, or a seed."""
    rng = _rng(rng)
    psi = rng.normal(size=(n, d)) + 1j * rng.normal(size=(n, d))
    return psi / np.linalg.norm(psi, axis=1, keepdims=True) if normalised else psi


_handed_out: set[int] = set()
_ports_lock = threading.Lock()


def free_port() -> int:
    """A loopback TCP port free now, the kernel's pick (bind to port 0): parallel test
    processes do not race for one hand-picked range, and this process never gets the same
    port twice. Another process may still take it before it is bound."""
    with _ports_lock:
        while True:
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
                sock.bind(("127.0.0.1", 0))
                port = sock.getsockname()[1]
            if port not in _handed_out:
                _handed_out.add(port)
                return port
