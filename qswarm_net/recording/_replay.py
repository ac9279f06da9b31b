"""Replay: a recording's frames put back on Zenoh, raw, with the recorded timing."""

from __future__ import annotations

import asyncio
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from qswarm_net.checks import check_number
from qswarm_net.recording._reader import Frame, iter_frames

if TYPE_CHECKING:
    from qswarm_net.transport import SwarmSession

_YIELD_EVERY = 256  # frames put back to back before the loop gets a turn


@dataclass(slots=True)
class ReplayStats:
    """What a replay did: frames published, passes over the file, the largest lateness
    behind the recorded timing (s), and the wall time it took (s)."""

    published: int = 0
    passes: int = 0
    max_late_s: float = 0.0
    duration_s: float = 0.0


def check_replay_options(rate: float, delay: float) -> tuple[float, float]:
    """(rate, delay) as floats if `rate` is a finite number > 0 (1 = the recorded speed)
    and `delay` a number of seconds >= 0; raises ConfigError("rate" or "delay", ...)."""
    return (check_number("rate", rate, lo=0.0, lo_open=True, what="finite playback rate"),
            check_number("delay", delay, lo=0.0, what="number of seconds"))


async def replay(
    session: SwarmSession,
    path: str | os.PathLike[str],
    *,
    rate: float = 1.0,
    loop: bool = False,
    keys: str | None = None,
    delay: float = 0.0,
    on_publish: Callable[[Frame], None] | None = None,
    stats: ReplayStats | None = None,
) -> ReplayStats:
    """Put every frame of the recording `path` on `session` (`put_raw`: bytes verbatim, on
    the recorded key), spaced by the recorded log_time deltas divided by `rate`. In a
    secure swarm (the session's `FrameAuth`) each frame is tagged anew by the node its key
    names, which this session must hold the key of (KeyError otherwise).

    keys: only topics matching this key expression. loop: start again after the last frame
    until cancelled. delay: seconds to wait before each pass (lets subscribers connect).
    on_publish(frame) is called after each put. stats: a ReplayStats to update as it goes
    (still readable when the replay is cancelled); returned. Raises ConfigError for a bad
    rate or delay, RecordingError for a file that cannot be read, TransportError if the
    session closes.
    """
    rate, delay = check_replay_options(rate, delay)
    clock = asyncio.get_running_loop().time
    stats = stats if stats is not None else ReplayStats()
    began = clock()
    try:
        while True:
            frames = iter_frames(path, keys=keys)  # opened (and checked) before the delay
            if delay:
                await asyncio.sleep(delay)
            await _one_pass(session, frames, rate, clock, stats, on_publish)
            stats.passes += 1
            if not loop:
                return stats
    finally:
        stats.duration_s = clock() - began


async def _one_pass(session, frames, rate, clock, stats, on_publish) -> None:
    auth = session.commons.auth
    if auth is None:
        put = session.put_raw
    else:
        def put(key: str, data: bytes) -> None:
            session.put_raw(key, data, attachment=auth.seal_named(key, data))
    scale = 1e-9 / rate
    first = None
    start = clock()
    burst = 0
    for frame in frames:
        if first is None:
            first = frame.log_time
        due = start + (frame.log_time - first) * scale
        wait = due - clock()
        if wait > 0:
            await asyncio.sleep(wait)
            burst = 0
        else:
            if -wait > stats.max_late_s:
                stats.max_late_s = -wait
            burst += 1
            if burst >= _YIELD_EVERY:
                burst = 0
                await asyncio.sleep(0)
        put(frame.topic, frame.data)
        stats.published += 1
        if on_publish is not None:
            on_publish(frame)
