"""Waits and checks that several test files share (bench/bench_recording.py uses them too).

tests/conftest.py puts this folder on sys.path, so a test file imports them with
`from testkit import ...`.
"""

from __future__ import annotations

import asyncio
import signal
import struct
import subprocess
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.reader import make_reader

__all__ = ["McapContents", "check_png", "put_matched", "read_mcap", "stop_process",
           "wait_matching"]


def put_matched(session: Any, key: str, payload: bytes, timeout: float = 10.0) -> None:
    """Put `payload` on `key` from the raw `zenoh.Session` once it knows a subscriber of
    `key` exists: else Zenoh would not send the put at all, and a test that a router
    drops it would prove nothing. Blocking (call it off the event loop)."""
    import time

    publisher = session.declare_publisher(key)
    deadline = time.monotonic() + timeout
    while not publisher.matching_status.matching:
        assert time.monotonic() < deadline, f"no subscriber of {key} known"
        time.sleep(0.01)
    publisher.put(payload)
    publisher.undeclare()


async def wait_matching(session: Any, key: str, timeout: float = 10.0) -> None:
    """Wait until a subscriber elsewhere (another session or process) matches `key`.

    That is, until its declaration has arrived, so that what is published on `key` next
    reaches it. `session` is a SwarmSession. Raises TimeoutError after `timeout` s.
    """
    loop = asyncio.get_running_loop()
    seen = asyncio.Event()
    pub = session.zenoh.declare_publisher(key)
    listener = pub.declare_matching_listener(
        lambda status: status.matching and loop.call_soon_threadsafe(seen.set))
    try:
        if not pub.matching_status:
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
    colours = np.unique(pixels.reshape(-1, pixels.shape[-1]), axis=0)
    assert len(colours) > 20
    assert float(pixels[..., :3].var()) > 1e-3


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
