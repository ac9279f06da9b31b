"""Wall-clock message and byte rates per key over a sliding window: `qswarm hz` and `bw`."""

from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from collections.abc import Callable

from qswarm_net.cli._live import (
    JsonLines,
    Tap,
    add_live_arguments,
    check_seconds,
    live_config,
    open_zenoh,
    refused_note,
    require_coordinator,
    topic_keyexpr,
)
from qswarm_net.errors import ExitCode


class RateMeter:
    """Frames seen per key in the last `window` seconds (monotonic time)."""

    def __init__(self, window: float, start: float) -> None:
        self.window = window
        self.start = start
        self._seen: dict[str, deque[tuple[float, int, int]]] = {}

    def add(self, key: str, t: float, size: int, samples: int = 1) -> None:
        """A frame of `size` bytes on `key` at `t`, which came in `samples` Zenoh samples."""
        self._seen.setdefault(key, deque()).append((t, size, samples))

    def report(self, now: float) -> dict:
        """{"elapsed_s", "window_s", "keys": {key: stats}, "all": stats}; stats have
        messages, hz, bytes, bytes_per_s, mean_bytes and samples (Zenoh samples: more than
        messages when frames came in fragments) over the window."""
        horizon = now - self.window
        span = max(min(self.window, now - self.start), 1e-9)
        keys = {}
        totals = [0, 0, 0]
        for key in sorted(self._seen):
            seen = self._seen[key]
            while seen and seen[0][0] < horizon:
                seen.popleft()
            counts = (len(seen), sum(e[1] for e in seen), sum(e[2] for e in seen))
            totals = [a + b for a, b in zip(totals, counts, strict=True)]
            keys[key] = _stats(*counts, span)
        return {"elapsed_s": round(now - self.start, 3), "window_s": round(span, 3),
                "keys": keys, "all": _stats(*totals, span)}


def _stats(n: int, size: int, samples: int, span: float) -> dict:
    return {"messages": n, "hz": n / span, "bytes": size, "bytes_per_s": size / span,
            "mean_bytes": size / n if n else 0.0, "samples": samples}


def add_rate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", metavar="FAMILY|KEYEXPR",
                        help="a family (status, localization, task, motion, info, roles, "
                             "global, quantum, update) or a key expression")
    parser.add_argument("--window", type=float, default=10.0, metavar="S",
                        help="rates over the last S seconds (default 10)")
    parser.add_argument("--interval", type=float, default=1.0, metavar="S",
                        help="print a report every S seconds (default 1)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds (default: on Ctrl-C)")
    add_live_arguments(parser)


def run_rates(args: argparse.Namespace, text_row: Callable[[str, dict], str]) -> int:
    """Measure and print reports until --duration or Ctrl-C; `text_row(key, stats)` is one
    line of a text report."""
    for name in ("window", "interval", "duration"):
        check_seconds(name, getattr(args, name))
    config = live_config(args)
    keyexpr = topic_keyexpr(config.swarm, args.topic)
    out = JsonLines(args.json)
    zsession = open_zenoh(config, args.connect_timeout)
    try:
        require_coordinator(zsession, config, args.connect_timeout)
        tap = Tap(zsession, keyexpr, auth=config.auth)
        print(f"measuring {keyexpr} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        start = time.monotonic()
        end = None if args.duration is None else start + args.duration
        meter = RateMeter(args.window, start)
        next_report = start + args.interval
        while True:
            until = next_report if end is None else min(next_report, end)
            for frame in tap.frames(until):
                meter.add(frame.key, frame.t, len(frame.data), frame.samples)
            now = time.monotonic()
            _print_report(out, meter.report(now), text_row)
            if end is not None and now >= end:
                break
            next_report += args.interval
        tap.close()
    finally:
        zsession.close()
        out.close()
    note = refused_note(tap.refused)
    if note is not None:
        print(note, file=sys.stderr, flush=True)
    return ExitCode.OK


def _print_report(out: JsonLines, report: dict, text_row) -> None:
    def text() -> str:
        lines = [f"-- {report['elapsed_s']:.1f} s (window {report['window_s']:.1f} s)"]
        lines += [text_row(key, stats) for key, stats in report["keys"].items()]
        lines.append(text_row("all", report["all"]))
        return "\n".join(lines)

    out.emit(report, text)
