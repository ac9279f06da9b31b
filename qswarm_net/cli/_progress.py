"""Progress of a run, per round: the trace distance, reports and missing robots.

On a terminal, a progress bar; otherwise (a log file, a pipe, CI) a plain line about every
10 s, and one for the last round, so that a long run is never silent.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

LINE_INTERVAL_S = 10.0
"""Seconds between two progress lines when the console is not a terminal."""


class RoundProgress:
    """Feeds a progress bar (or plain lines) from the coordinator's per-round callback.

    `limit` is the run's round limit: rounds are numbered 0..limit, and round k shows as
    k/limit.
    """

    def __init__(self, console: Console, limit: int, *,
                 line_interval: float = LINE_INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._console = console
        self._limit = limit
        self._bar = console.is_terminal
        self._line_interval = line_interval
        self._clock = clock
        self._started = clock()
        self._next_line = self._started + line_interval
        self._last: str | None = None  # the newest status not printed as a line yet
        if self._bar:
            self._progress = Progress(
                TextColumn("round"),
                MofNCompleteColumn(),
                BarColumn(),
                TextColumn("{task.fields[status]}"),
                TimeElapsedColumn(),
                console=console,
                transient=False,
            )
            self._task = self._progress.add_task("rounds", total=limit, status="waiting for robots")

    def start(self) -> None:
        self._started = self._clock()
        self._next_line = self._started + self._line_interval
        if self._bar:
            self._progress.start()

    def stop(self) -> None:
        if self._bar:
            self._progress.stop()
        elif self._last is not None:
            self._print(self._last)

    def update(self, record: Any) -> None:
        """Called once per finished round with its record (dict or dataclass)."""
        get = record.get if isinstance(record, dict) else lambda k, d=None: getattr(record, k, d)
        distance = get("trace_distance")
        status = (f"D = {distance:.3e}  reports {get('reports')}  missing {get('missing')}")
        if self._bar:
            self._progress.update(self._task, completed=get("round"), status=status)
            return
        self._last = f"round {get('round')}/{self._limit}  {status}"
        now = self._clock()
        if now >= self._next_line:
            self._print(self._last)
            self._next_line = now + self._line_interval

    def _print(self, line: str) -> None:
        elapsed = self._clock() - self._started
        self._console.print(f"{line}  ({elapsed:.0f} s)", markup=False, highlight=False)
        self._last = None
